"""Design → Evaluation: geometry → trial specs → parallel map → indices.

An :class:`Evaluator` is prepared once per task and run: it builds the part models and
the trial set (common random numbers for every design), then evaluates designs, many at
a time when the optimizer hands it a whole slice, so all their trials share one
parallel map.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property, partial

import numpy as np
from scipy.spatial.transform import Rotation

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import AXES, TrialSet, trial_set
from gripopt.common.poses import (
    matrices_from_vectors,
    matrix_from_delta,
    matrix_from_vector,
    matrix_from_xyz_angles,
    rotation_angles_between,
    vector_from_matrix,
    vectors_from_matrices,
)
from gripopt.common.stages import long_step
from gripopt.common.units import format_si
from gripopt.evaluation import quality
from gripopt.evaluation.contact import ContactModel, contact_model, curvature_radius
from gripopt.evaluation.fingerprint import current_code_fingerprint
from gripopt.evaluation.fingers import FingerBuilder, Fingers, canonical_design, finger_pieces
from gripopt.evaluation.parallel import Executor, WorkerDeath
from gripopt.evaluation.worker import (
    BootstrapInputs,
    bootstrap_interval,
    bootstrap_intervals,
    poses_alignment,
    simulate_and_score,
)
from gripopt.geometry.finger import EXACT_PIECES
from gripopt.geometry.part import DecompositionError, PartModel, part_model
from gripopt.sim import Shape, TrialResult, TrialSpec, engine_version
from gripopt.task import COMPACTNESS_FAMILIES, Design, Task

STATUSES = quality.TRIAL_STATUSES
#: The collision model of an evaluation stored before evaluations named theirs.
NOT_RECORDED = "not recorded"
# Bump when a change alters what an evaluation key means beyond the code the key's
# fingerprint covers (evaluation.fingerprint: sim, geometry, part_shaped, evaluation,
# common), e.g. a task field's meaning. 3: friction anchors and the
# rigid end stop; 4: exact convex pieces of part-shaped fingers (their CoACD pieces stood
# up to 0.6 mm proud) and MuJoCo's rigid-contact impedance, both of which change trials;
# 5: MuJoCo skips cruises as pybullet does (one protocol for both engines), and a part
# rocking in a steady cycle has whole cycles skipped; 6: MuJoCo's stick state (static
# friction on rigid fingers); 7: MuJoCo's impratio 10 (its friction creeps less in the
# close); 8: pybullet leaves contact points far apart out of its solver (the same trials
# bit for bit on every scene measured, but not by construction), and a part jittering in
# place has the rest of a cruise skipped.
SCHEMA = 8


@dataclass(frozen=True)
class TrialRecord:
    """One classified trial, with the object's pose in the user's (mesh) frame."""

    index: int
    variant: int
    is_reference: bool
    delta: tuple[float, ...]  # (6,) m, rad
    status: str
    pose_after_close: tuple[float, ...]  # (7,) object (mesh frame) in the TCP frame
    pose_after_motion: tuple[float, ...]
    rotation_error_close: float  # rad, vs the task's grasp orientation
    rotation_error_motion: float
    max_penetration: float  # m
    n_contacts: int
    sim_time: float  # s
    wall_time: float  # s
    epsilon: float = 0.0  # Ferrari–Canny ε of the final contacts (held trials), for W

    def as_dict(self) -> dict:
        return {
            "index": self.index,
            "variant": self.variant,
            "is_reference": self.is_reference,
            "delta": dict(zip(AXES, self.delta)),
            "status": self.status,
            "pose_after_close": list(self.pose_after_close),
            "pose_after_motion": list(self.pose_after_motion),
            "rotation_error_close": self.rotation_error_close,
            "rotation_error_motion": self.rotation_error_motion,
            "max_penetration": self.max_penetration,
            "n_contacts": self.n_contacts,
            "sim_time": self.sim_time,
            "wall_time": self.wall_time,
            "epsilon": self.epsilon,
        }

    @classmethod
    def from_dict(cls, document: dict) -> TrialRecord:
        """Rebuild a record from :meth:`as_dict` output (e.g. read back from the store)."""
        return cls(
            index=document["index"],
            variant=document["variant"],
            is_reference=document["is_reference"],
            delta=tuple(document["delta"][axis] for axis in AXES),
            status=document["status"],
            pose_after_close=tuple(document["pose_after_close"]),
            pose_after_motion=tuple(document["pose_after_motion"]),
            rotation_error_close=document["rotation_error_close"],
            rotation_error_motion=document["rotation_error_motion"],
            max_penetration=document["max_penetration"],
            n_contacts=document["n_contacts"],
            sim_time=document["sim_time"],
            wall_time=document["wall_time"],
            epsilon=document.get("epsilon", 0.0),
        )


class SimulationCrashError(GripoptError, RuntimeError):
    """A trial crashed the simulator: its worker process died in native code.

    The other designs' trials ran and are kept (asked again, they cost nothing); a
    search scores the crashed designs 0 with the reason.

    Attributes
    ----------
    crashes : dict
        Evaluation key → (design, how its worker died).
    """

    def __init__(self, crashes: dict[str, tuple[Design, str]]):
        self.crashes = dict(crashes)
        lines = [
            f"{design.describe()}: a trial crashed the simulator ({reason})"
            for design, reason in self.crashes.values()
        ]
        super().__init__("; ".join(lines))


@dataclass(frozen=True)
class Evaluation:
    """Everything an engineer decides by for one design on one trial set."""

    design: Design
    indices: dict[str, float]  # S C A W R T V K, each in [0, 1] (R is NaN when not computed)
    objective: float
    counts: dict[str, int]  # perturbed trials per status
    fractions: dict[str, float]
    intervals: dict[str, tuple[float, float]]  # 95 % intervals (S)
    n_trials: int  # perturbed trials (references excluded)
    seed: int
    trial_set_hash: str
    key: str  # content hash of (physics, object, design, trial set)
    finger_volume: float  # m^3 of one finger
    zero_reasons: tuple[str, ...] = ()  # why f = 0: one sentence per zero weighted index
    n_approach_poses: int = 0  # distinct approach poses sampled (C's denominator)
    records: tuple[TrialRecord, ...] = field(repr=False, default=())
    #: How the fingers became collision shapes: ``exact`` or the fallbacks taken
    #: (geometry.finger.collision_model_name); ``not recorded`` in results stored before
    #: the name was kept.
    collision_model: str = EXACT_PIECES

    def document(self, with_trials: bool = True) -> dict:
        """The JSON document of ``gripopt evaluate --json``."""
        doc = {
            "design": {"family": self.design.family, **self.design.values()},
            "counts": self.counts,
            "fractions": self.fractions,
            "n_trials": self.n_trials,
            "seed": self.seed,
            "trial_set": self.trial_set_hash,
            "key": self.key,
            "indices": {k: (None if math.isnan(v) else v) for k, v in self.indices.items()},
            "intervals": {k: list(v) for k, v in self.intervals.items()},
            "objective": self.objective,
            "finger_volume": self.finger_volume,
            "zero_reasons": list(self.zero_reasons),
            "n_approach_poses": self.n_approach_poses,
            "collision_model": self.collision_model,
        }
        if with_trials:
            doc["trials"] = [r.as_dict() for r in self.records]
        return doc

    @classmethod
    def from_document(
        cls, document: dict, design: Design, records: tuple[TrialRecord, ...] = ()
    ) -> Evaluation:
        """Rebuild an evaluation from :meth:`document` output and its stored trials."""
        return cls(
            design=design,
            indices={k: math.nan if v is None else v for k, v in document["indices"].items()},
            objective=document["objective"],
            counts=document["counts"],
            fractions=document["fractions"],
            intervals={k: tuple(v) for k, v in document["intervals"].items()},
            n_trials=document["n_trials"],
            seed=document["seed"],
            trial_set_hash=document["trial_set"],
            key=document["key"],
            finger_volume=document["finger_volume"],
            zero_reasons=tuple(document.get("zero_reasons", ())),
            n_approach_poses=document.get("n_approach_poses", 0),
            records=records,
            collision_model=document.get("collision_model", NOT_RECORDED),
        )


def _part_model_of(mesh, task: Task) -> PartModel:
    """The simulated model of one of the task's part meshes; a decomposition that dies
    names the mesh's file."""
    what = (
        f"the part {mesh.path.name!r} ({len(mesh.faces):,} faces): convex pieces for the simulator"
    )
    try:
        with long_step(what):
            return part_model(mesh.vertices, mesh.faces, task.object.mass, task.object.primitive)
    except DecompositionError as error:
        raise DecompositionError(
            f"{mesh.path}: the part could not be decomposed into convex pieces: {error}"
        ) from None


def task_contact_model(task: Task, part: PartModel, vertices: np.ndarray) -> ContactModel:
    """The task's finger–part contact model (one for the simulator and for W).

    Parameters
    ----------
    task : Task
    part : PartModel
        The nominal part as simulated (its shape gives the curvature of the estimate).
    vertices : (n, 3) float, m
        The nominal part's mesh vertices (their extents, for parts that are no
        sphere or cylinder).
    """
    material = task.finger.material
    return contact_model(
        friction=task.object.friction,
        grip_force=task.gripper.max_force,
        stated_patch_radius=task.object.contact_patch_radius,
        part_curvature_radius=curvature_radius(part.kind, part.dimensions, np.ptp(vertices, 0)),
        finger_modulus=material.youngs_modulus,
        finger_poisson_ratio=material.poisson_ratio,
        part_modulus=task.object.youngs_modulus,
        part_poisson_ratio=task.object.poisson_ratio,
    )


class Evaluator:
    """Evaluate finger designs of one task on one fixed trial set.

    Parameters
    ----------
    task : Task
    executor : Executor
        Where trials run.
    n_trials, seed : int or None
        Override the task's evaluation.n_trials / evaluation.seed.
    with_robustness : bool
        Also simulate the scaled robustness set (always when the weight of R > 0).
    fingers : FingerBuilder, optional
        The task's finger builder, when the caller has one already (its stage 1 is
        computed once).
    engine : str or None
        Override the task's evaluation.engine ("pybullet" | "mujoco").
    """

    def __init__(
        self,
        task: Task,
        executor: Executor,
        n_trials: int | None = None,
        seed: int | None = None,
        with_robustness: bool = False,
        fingers: FingerBuilder | None = None,
        engine: str | None = None,
    ):
        self.task = task
        self.engine = task.evaluation.engine if engine is None else engine
        self.executor = executor
        self.seed = task.evaluation.seed if seed is None else seed
        self.n_samples = task.evaluation.n_trials if n_trials is None else n_trials
        meshes = (task.part, *task.variants)
        self.parts: tuple[PartModel, ...] = tuple(_part_model_of(m, task) for m in meshes)
        self.part_meshes = meshes
        self.max_radius = max(p.max_radius for p in self.parts)  # torque scale of W
        self.contact = task_contact_model(task, self.parts[0], task.part.vertices)
        self.weights = task.objective.weights.as_dict()
        self.trials = self._trial_set(1.0)
        self.n_approach_poses = self._count_approach_poses()
        self.robustness_trials = (
            self._trial_set(task.uncertainty.robustness_scale)
            if with_robustness or self.weights["R"] > 0
            else None
        )
        self.grasp = matrix_from_xyz_angles(task.grasp.position, task.grasp.rotation)
        self.physics = self._physics_settings()
        self._object_digest = self._object_key()
        self.fingers = FingerBuilder.of(task) if fingers is None else fingers
        # Trials simulated, for tests and the benchmark; one list shared with the
        # first_trials evaluators, so their trials count here too.
        self._n_simulated = [0]
        # Every trial simulated, by (design, variant, perturbation): a trial is a pure
        # function of its spec (the determinism tests), so one that a lower fidelity step
        # of the auto search ran is taken from here, bit for bit, not simulated again.
        # Shared with the first_trials evaluators, like the counter.
        self._simulated: dict[tuple, tuple[TrialResult, float]] = {}

    @property
    def wrench_torsion(self) -> float:
        """m, torsional friction of W's contacts: the patch's (soft finger) or 0 (point)."""
        if self.task.objective.wrench_model == "point":
            return 0.0
        return self.contact.torsional_friction

    def first_trials(self, n_trials: int) -> Evaluator:
        """This evaluator on the first ``n_trials`` perturbed trials of each variant (and
        every reference): a fidelity step of the auto search.

        The trials are those of the whole set, so a design's evaluation on them is what
        the whole set's first trials give; their digest differs, so each fidelity step
        is an evaluation of its own in the store. Parts, fingers, executor and the
        robustness set are shared (the counter of trials simulated is not).
        """
        if not 1 <= n_trials <= self.n_samples:
            raise ValueError(
                f"The 'n_trials' parameter of first_trials must be an int in "
                f"the range [1, {self.n_samples}]. Got {n_trials!r} instead."
            )
        if n_trials == self.n_samples:
            return self
        per_variant = len(self.trials) // len(self.parts)
        position = np.arange(len(self.trials)) % per_variant  # 0: the variant's reference
        fewer = copy.copy(self)
        fewer.trials = self.trials.subset(position <= n_trials)
        fewer.n_samples = n_trials
        fewer.n_approach_poses = fewer._count_approach_poses()
        fewer.__dict__.pop("_expected_sigma", None)  # a sweep's spread is its trials'
        return fewer

    @property
    def n_trials_simulated(self) -> int:
        """Trials simulated by this evaluator and its :meth:`first_trials` evaluators."""
        return self._n_simulated[0]

    # -- preparation ----------------------------------------------------------------

    def _count_approach_poses(self) -> int:
        """C's denominator: the distinct approach poses of the trial set (same for every
        design), merged within the task's radii."""
        e = self.task.evaluation
        return quality.count_distinct_poses(
            np.array(
                [
                    _pose6_from_delta(d)
                    for d, is_reference in zip(self.trials.deltas, self.trials.is_reference)
                    if not is_reference
                ]
            ).reshape(-1, 6),
            e.coverage_position_radius,
            e.coverage_angle_radius,
        )

    def _trial_set(self, scale: float) -> TrialSet:
        u = self.task.uncertainty
        return trial_set(
            n_variants=len(self.parts),
            generator=u.generator,
            bounds=u.bounds.as_array(),
            distribution=u.distribution,
            n_samples=self.n_samples,
            seed=self.seed,
            sweep_points=u.sweep_points,
            scale=scale,
        )

    def _physics_settings(self) -> dict:
        t, g = self.task, self.task.gripper
        e = t.evaluation
        return {
            "schema": SCHEMA,
            "code": current_code_fingerprint(),  # a change to the code makes new keys
            "engine": engine_version(self.engine),
            "friction": t.object.friction,
            "support_friction": t.object.support_friction,
            "grip_force": g.max_force,
            "closing_speed": g.closing_speed,
            "opening": g.stroke / 2,
            "support": t.grasp.support,
            "lift_distance": e.lift_distance,
            "lift_speed": e.lift_speed,
            "acceleration": e.acceleration,
            "motion_distance": e.motion_distance,
            "motion_speed": e.motion_speed,
            "motion_acceleration": e.motion_acceleration,
            "hold_time": e.hold_time,
            "skip_cruise": e.skip_cruise,
            "timestep": e.timestep,
            "solver_iterations": e.solver_iterations,
            "drop_distance": e.drop_distance,
            "spinning_friction": self.contact.torsional_friction,
        }

    def _object_key(self) -> list:
        parts = []
        for mesh, model in zip(self.part_meshes, self.parts):
            digest = hashlib.sha256()
            digest.update(np.ascontiguousarray(mesh.vertices, np.float64).tobytes())
            digest.update(np.ascontiguousarray(mesh.faces, np.int64).tobytes())
            parts.append({"mesh": digest.hexdigest(), "mass": model.mass, "kind": model.kind})
        return parts

    def key(self, design: Design, trials: TrialSet | None = None) -> str:
        """Content hash of (physics settings, object, design, trial set, tolerances).

        ``trials`` defaults to the evaluation's trial set; a sweep passes its own. Designs
        that name the same finger (:func:`canonical_design`) have the same key.
        """
        e = self.task.evaluation
        design = canonical_design(design)
        document = {
            "physics": self.physics,
            "object": self._object_digest,
            "primitive": self.task.object.primitive,
            "grasp": self.grasp.tolist(),
            "gripper": [
                self.task.gripper.finger_length,
                self.task.gripper.finger_thickness,
                self.task.gripper.tcp_offset,
            ],
            "cut_position": self.task.finger.cut_position,
            "design": {"family": design.family, **{k: repr(v) for k, v in design.values().items()}},
            "trials": (self.trials if trials is None else trials).digest(),
            "robustness": None
            if self.robustness_trials is None
            else self.robustness_trials.digest(),
            "tolerances": [
                e.position_tolerance,
                e.angle_tolerance,
                e.coverage_position_radius,
                e.coverage_angle_radius,
            ],
            "weights": self.weights,
            "wrench_model": self.task.objective.wrench_model,
            "material": [
                self.task.finger.material.youngs_modulus,
                self.task.finger.material.stress_limit,
            ],
            "volume_limit": self.task.objective.volume_limit,
            "sms": dataclasses.asdict(self.task.sms)
            if design.family in COMPACTNESS_FAMILIES
            else None,
        }
        if self.fingers.holes:
            # The mount changes no trial, but it decides which designs are feasible: a
            # design stored as infeasible for one mount must not be served for another.
            document["mount"] = [
                repr(self.fingers.holes),
                self.task.gripper.min_wall,
                self.fingers.contact_z_range,
            ]
        text = json.dumps(document, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()

    def geometry(self, design: Design) -> Fingers:
        """Finger geometry of ``design`` (built once per design and run)."""
        return self.fingers.geometry(design)

    def specs(self, design: Design, trials: TrialSet | None = None) -> list[TrialSpec]:
        """The trial specs of ``design`` (picklable, one per trial)."""
        trials = self.trials if trials is None else trials
        left, right = finger_pieces(self.geometry(design))
        stiffness, damping = self.fingers.insert_contact(design, self.task.object.mass)
        return [
            self._spec(left, right, stiffness, damping, variant, delta)
            for variant, delta in zip(trials.variants, trials.deltas)
        ]

    def _spec(
        self, hulls, right_hulls, insert_stiffness, insert_damping, variant: int, delta: np.ndarray
    ) -> TrialSpec:
        part = self.parts[variant]
        tcp_from_mesh = self.grasp @ matrix_from_delta(delta)
        tcp_from_body = tcp_from_mesh @ part.mesh_from_body
        support_z = None
        if self.task.grasp.support == "table":
            vertices = self.part_meshes[variant].vertices
            support_z = float(
                (vertices @ tcp_from_mesh[:3, :3].T + tcp_from_mesh[:3, 3])[:, 2].max()
            )
        p = self.physics
        return TrialSpec(
            finger_hulls=hulls,
            object_shape=Shape(kind=part.kind, dimensions=part.dimensions, hulls=part.hulls),
            object_mass=part.mass,
            object_inertia=part.inertia,
            object_pose=vector_from_matrix(tcp_from_body),
            friction=p["friction"],
            support_friction=p["support_friction"],
            grip_force=p["grip_force"],
            closing_speed=p["closing_speed"],
            opening=p["opening"],
            support_z=support_z,
            lift_distance=p["lift_distance"],
            lift_speed=p["lift_speed"],
            acceleration=p["acceleration"],
            motion_distance=p["motion_distance"],
            motion_speed=p["motion_speed"],
            motion_acceleration=p["motion_acceleration"],
            hold_time=p["hold_time"],
            timestep=p["timestep"],
            solver_iterations=p["solver_iterations"],
            drop_distance=p["drop_distance"],
            spinning_friction=p["spinning_friction"],
            insert_stiffness=insert_stiffness,
            insert_damping=insert_damping,
            right_finger_hulls=right_hulls,
            skip_cruise=p["skip_cruise"],
        )

    # -- evaluation -----------------------------------------------------------------

    def evaluate(self, design: Design, progress: Callable[[int], None] | None = None) -> Evaluation:
        return self.evaluate_many([design], progress)[0]

    def evaluate_many(
        self, designs: Sequence[Design], progress: Callable[[int], None] | None = None
    ) -> list[Evaluation]:
        """Evaluate designs, all their trials in one parallel map.

        Designs with the same key (the same finger) are simulated once. ``progress(n)``
        is called with the number of trials finished by each chunk.
        """
        keys = [self.key(design) for design in designs]
        distinct: dict[str, Design] = {}
        for key, design in zip(keys, designs):
            distinct.setdefault(key, design)
        self.fingers.build_all(list(distinct.values()), self.executor)
        jobs = []  # (design, trial set) pairs: the nominal set, and the robustness set if any
        for design in distinct.values():
            jobs.append((design, self.trials))
            if self.robustness_trials is not None:
                jobs.append((design, self.robustness_trials))
        scored = iter(self.simulate(jobs, progress))
        simulated = {}
        for key in distinct:
            nominal = next(scored)
            robustness = next(scored) if self.robustness_trials is not None else None
            simulated[key] = (nominal, robustness)
        return [self.score(design, *simulated[key]) for key, design in zip(keys, designs)]

    def simulate(
        self,
        jobs: Sequence[tuple[Design, TrialSet]],
        progress: Callable[[int], None] | None = None,
    ) -> list[list[tuple[TrialResult, float]]]:
        """Simulate (design, trial set) pairs in one parallel map.

        Returns, per pair, each trial's result with the Ferrari–Canny ε of the held ones.
        A trial this evaluator (or one of its :meth:`first_trials` evaluators) ran before
        is not simulated again: the auto search's fidelity steps share their first
        trials, and a trial's result depends on its spec alone.
        """
        spec_lists = [self.specs(design, trials) for design, trials in jobs]
        key_lists = [
            [
                (finger, int(variant), delta.tobytes())
                for variant, delta in zip(trials.variants, trials.deltas)
            ]
            for finger, trials in ((self._design_identity(d), t) for d, t in jobs)
        ]
        missing: dict[tuple, TrialSpec] = {}
        for specs, keys in zip(spec_lists, key_lists):
            for spec, key in zip(specs, keys):
                if key not in self._simulated:
                    missing.setdefault(key, spec)
        if progress is not None and sum(map(len, key_lists)) > len(missing):
            progress(sum(map(len, key_lists)) - len(missing))  # reused: done already
        chunk_function = partial(
            simulate_and_score,
            max_radius=self.max_radius,
            wrench_torsion=self.wrench_torsion,
            engine=self.engine,
        )
        results: list[tuple[TrialResult, float] | WorkerDeath] = []
        # survive: a trial that crashes its worker (native code) ends its design only
        for chunk in self.executor.imap(chunk_function, list(missing.values()), survive=True):
            results.extend(chunk)
            if progress is not None:
                progress(len(chunk))
        self._simulated.update(zip(missing, results))
        self._n_simulated[0] += len(results)
        scored = [[self._simulated[key] for key in keys] for keys in key_lists]
        crashes = {}
        for (design, _), trials in zip(jobs, scored):
            death = next((r for r in trials if isinstance(r, WorkerDeath)), None)
            if death is not None:
                crashes.setdefault(self.key(design), (design, death.reason))
        if crashes:
            raise SimulationCrashError(crashes)
        return scored

    def reference_results(self, design: Design) -> list[TrialResult]:
        """The unperturbed trial of every variant with ``design`` (the grasp's pose as
        given or planned), one result per variant, in order."""
        (scored,) = self.simulate([(design, self.trials.subset(self.trials.is_reference))])
        return [result for result, _ in scored]

    def _design_identity(self, design: Design) -> tuple:
        """What a trial's spec takes from the design: the finger it names."""
        design = canonical_design(design)
        return (design.family, tuple(sorted(design.values().items())))

    def trial_count(self, n_designs: int = 1) -> int:
        """Trials simulated for ``n_designs`` designs (references and robustness included)."""
        per_design = len(self.trials) + (
            0 if self.robustness_trials is None else len(self.robustness_trials)
        )
        return n_designs * per_design

    def records(self, trials: TrialSet, results: Sequence[TrialResult]) -> list[TrialRecord]:
        """Classify trials (success vs misaligned against each variant's reference)."""
        e = self.task.evaluation
        nominal = vector_from_matrix(self.grasp)
        variants = np.asarray(trials.variants, dtype=int)
        # All trials' poses at once: per trial, scipy's rotations cost more than the rest.
        mesh_poses_close = self._mesh_poses([r.pose_after_close for r in results], variants)
        mesh_poses_motion = self._mesh_poses([r.pose_after_motion for r in results], variants)
        references = {}
        for i in np.flatnonzero(trials.is_reference):
            variant = int(variants[i])
            held = results[i].status == "held"
            # Without a held reference the intended grasp pose is the reference outcome.
            references[variant] = mesh_poses_motion[i] if held else nominal
        reference_poses = np.array([references[v] for v in variants]).reshape(-1, 7)
        angle_errors = _angles_or_nan(mesh_poses_motion, reference_poses)
        rotation_errors_close = _angles_or_nan(mesh_poses_close, nominal)
        rotation_errors_motion = _angles_or_nan(mesh_poses_motion, nominal)
        records = []
        for i, result in enumerate(results):
            status = result.status
            if status == "held":
                reference = reference_poses[i]
                position_error = float(np.linalg.norm(mesh_poses_motion[i][:3] - reference[:3]))
                aligned = (
                    position_error <= e.position_tolerance
                    and float(angle_errors[i]) <= e.angle_tolerance
                )
                status = "success" if aligned else "misaligned"
            records.append(
                TrialRecord(
                    index=i,
                    variant=int(variants[i]),
                    is_reference=bool(trials.is_reference[i]),
                    delta=tuple(float(v) for v in trials.deltas[i]),
                    status=status,
                    pose_after_close=tuple(float(v) for v in mesh_poses_close[i]),
                    pose_after_motion=tuple(float(v) for v in mesh_poses_motion[i]),
                    rotation_error_close=float(rotation_errors_close[i]),
                    rotation_error_motion=float(rotation_errors_motion[i]),
                    max_penetration=float(result.max_penetration),
                    n_contacts=len(result.contact_forces),
                    sim_time=float(result.sim_time),
                    wall_time=float(result.wall_time),
                )
            )
        return records

    def _mesh_poses(self, body_poses: Sequence[np.ndarray], variants: np.ndarray) -> np.ndarray:
        """(n, 7) poses of the parts' mesh frames in the TCP frame, from their (7,)
        body-frame poses and variants; a pose that is not finite gives a row of NaN."""
        body_poses = np.array(body_poses, dtype=float).reshape(-1, 7)
        poses = np.full(body_poses.shape, np.nan)
        finite = np.all(np.isfinite(body_poses), axis=1)
        if finite.any():
            body_from_mesh = self._body_from_mesh[variants[finite]]
            poses[finite] = vectors_from_matrices(
                matrices_from_vectors(body_poses[finite]) @ body_from_mesh
            )
        return poses

    @cached_property
    def _body_from_mesh(self) -> np.ndarray:
        """(n_parts, 4, 4) pose of each variant's mesh frame in its body frame."""
        return np.array([np.linalg.inv(part.mesh_from_body) for part in self.parts])

    def _stage1_selection(self, design: Design):
        """Stage 1's selection that K compares ``design`` with, or None where K is not
        defined: a family without stage 1, or a part-shaped baseline (``gripopt baselines``
        puts a nominal_cut finger beside a cutout task's) of a task whose stage 1 has no
        feasible (B, t). For the task's own family an infeasible stage 1 is the error."""
        from gripopt.part_shaped.stage1 import SMSError

        if design.family not in COMPACTNESS_FAMILIES:
            return None
        try:
            return self.fingers.stage.selection
        except SMSError:
            if design.family == self.task.design.family:
                raise
            return None

    def score(
        self,
        design: Design,
        scored: list[tuple[TrialResult, float]],
        robustness_scored: list[tuple[TrialResult, float]] | None = None,
    ) -> Evaluation:
        """The evaluation of ``design`` from its simulated trials: each trial classified and
        every index and f computed from them -- what :meth:`evaluate` does in this process
        once the trials are back (the workers wait meanwhile).

        Parameters
        ----------
        design : Design
        scored : list of (TrialResult, float)
            The design's trials on :attr:`trials`, as :meth:`simulate` returns them.
        robustness_scored : list of (TrialResult, float) or None
            Its trials on the robustness set: required when the evaluator has one (R),
            or R would be missing from f.

        Returns
        -------
        Evaluation
        """
        if (self.robustness_trials is None) != (robustness_scored is None):
            raise ValueError(
                "The 'robustness_scored' parameter of Evaluator.score must be given exactly "
                "when the evaluator has a robustness set (R weighted or with_robustness). "
                f"Got {'none' if robustness_scored is None else 'trials'} instead."
            )
        trials = self.trials
        results = [result for result, _ in scored]
        epsilons = [epsilon for _, epsilon in scored]
        records = [
            dataclasses.replace(record, epsilon=float(epsilon))
            for record, epsilon in zip(self.records(trials, results), epsilons)
        ]
        perturbed = [r for r in records if not r.is_reference]
        perturbed_results = [res for res, rec in zip(results, records) if not rec.is_reference]
        statuses = [r.status for r in perturbed]
        summary = quality.success_index(statuses)
        geometry = self.geometry(design)
        e = self.task.evaluation
        is_held = np.array([s in ("success", "misaligned") for s in statuses], bool)

        approach = np.array([_pose6_from_delta(r.delta) for r in perturbed]).reshape(-1, 6)
        coverage = quality.coverage_index(
            approach,
            np.array([s == "success" for s in statuses], bool),
            e.coverage_position_radius,
            e.coverage_angle_radius,
        )
        alignment = self._alignment(perturbed, is_held)
        wrench = quality.wrench_index(
            [r.epsilon for r in perturbed if r.status in quality.HELD_STATUSES]
        )
        robustness = math.nan
        if robustness_scored is not None:
            held = [r.status == "held" for r, _ in robustness_scored]
            valid = [r.status != "invalid" for r, _ in robustness_scored]
            robustness = float(np.sum(held) / max(1, np.sum(valid)))
        sigma_max = quality.cantilever_max_stress(
            geometry.section_z,
            geometry.section_thickness,
            design.B,
            self.task.gripper.max_force,
            self._load_z(perturbed_results, is_held),
            -self.task.gripper.tcp_offset,
        )
        stress = quality.stress_index(sigma_max, self.task.finger.material.stress_limit)
        volume = quality.volume_index(2 * geometry.volume, self.task.objective.volume_limit)
        compactness = math.nan  # K is defined against stage 1's selection only
        selection = self._stage1_selection(design)
        if selection is not None:
            compactness = quality.compactness_index(design.B, design.t, selection.B, selection.t)
        indices = {
            "S": summary.S,
            "C": coverage,
            "A": alignment,
            "W": wrench,
            "R": robustness,
            "T": stress,
            "V": volume,
            "K": compactness,
        }
        # K exists for part-shaped fingers only: a flat or cutout baseline of an SMS task
        # (gripopt baselines) is scored on the other weighted indices.
        weighted = {
            k: v
            for k, v in indices.items()
            if self.weights[k] > 0 and not (k == "K" and math.isnan(v))
        }
        objective = quality.objective(weighted, {k: self.weights[k] for k in weighted})
        counts = {s: statuses.count(s) for s in STATUSES}
        n_valid = max(1, len(statuses) - counts["invalid"])
        zero_reasons = quality.zero_index_reasons(
            indices,
            self.weights,
            {
                "outcomes": ", ".join(f"{n} {status}" for status, n in counts.items() if n),
                **self._limit_quantities(sigma_max, geometry.volume),
            },
        )
        return Evaluation(
            design=design,
            indices=indices,
            objective=objective,
            counts=counts,
            fractions={s: counts[s] / n_valid for s in STATUSES if s != "invalid"},
            intervals={"S": tuple(summary.S_interval)},
            n_trials=len(perturbed),
            seed=self.seed,
            trial_set_hash=trials.digest(),
            key=self.key(design),
            finger_volume=geometry.volume,
            zero_reasons=zero_reasons,
            n_approach_poses=self.n_approach_poses,
            records=tuple(records),
            collision_model=geometry.collision_model,
        )

    def objective_interval(
        self, evaluation: Evaluation, n_resamples: int = 500, level: float = 0.95
    ) -> tuple[float, float]:
        """Bootstrap interval of f over the evaluation's perturbed trials.

        The perturbed trials of each variant are resampled with replacement; S, C, A and
        W are recomputed from each resample, the geometry indices (T, V, K) and R kept;
        the interval is the central ``level`` of the resampled objectives. The resamples
        come from a generator seeded by the trial set, so the interval is reproducible.
        :func:`objective_intervals` computes several at once on the workers.
        """
        return bootstrap_interval(self.bootstrap_inputs(evaluation), n_resamples, level)

    def bootstrap_inputs(self, evaluation: Evaluation) -> BootstrapInputs:
        """What :meth:`objective_interval` resamples, free of the evaluator (picklable)."""
        records = [r for r in evaluation.records if not r.is_reference]
        statuses = [r.status for r in records]
        is_held = np.array([s in quality.HELD_STATUSES for s in statuses], dtype=bool)
        # Each trial's figures are computed once; a resample only gathers them.
        final_poses = np.full((len(records), 7), np.nan)  # only held trials' are read
        final_poses[is_held] = self._nominal_poses([r for r, h in zip(records, is_held) if h])
        e = self.task.evaluation
        return BootstrapInputs(
            objective=evaluation.objective,
            seed=evaluation.seed,
            variants=np.array([r.variant for r in records], dtype=int),
            n_parts=len(self.parts),
            approach=np.array([_pose6_from_delta(r.delta) for r in records]).reshape(-1, 6),
            statuses=tuple(statuses),
            is_held=is_held,
            final_poses=final_poses,
            epsilons=tuple(r.epsilon for r in records),
            fixed={k: evaluation.indices[k] for k in ("R", "T", "V", "K")},
            weights={k: w for k, w in self.weights.items() if w > 0},
            coverage_radii=(e.coverage_position_radius, e.coverage_angle_radius),
            axes_perturbed=self.trials.axes_perturbed,
            expected_sigma=self._expected_sigma,
        )

    def coverage_note(self) -> str:
        """How C is counted on this trial set, with a warning when it is coarse."""
        e = self.task.evaluation
        text = (
            f"C: {self.n_approach_poses} distinct approach poses sampled (merged within "
            f"{format_si(e.coverage_position_radius, 'length')} and "
            f"{format_si(e.coverage_angle_radius, 'angle')})"
        )
        if self.n_approach_poses < quality.MIN_APPROACH_POSES:
            text += f"; fewer than {quality.MIN_APPROACH_POSES}: C is coarse"
        return text

    def limit_reasons(self, design: Design) -> tuple[str, ...]:
        """Why ``design`` will score f = 0 whatever its trials do, known before any:
        its finger volume reaches ``objective.volume_limit`` (V = 0) or its bending
        stress, loaded with the grip force at the cutout's height, reaches the material's
        stress limit (T = 0). Empty when neither limit is reached (or weighted)."""
        geometry = self.geometry(design)
        material, limit = self.task.finger.material, self.task.objective.volume_limit
        sigma_max = quality.cantilever_max_stress(
            geometry.section_z,
            geometry.section_thickness,
            design.B,
            self.task.gripper.max_force,
            self.task.finger.cut_position,
            -self.task.gripper.tcp_offset,
        )
        indices = {
            "T": quality.stress_index(sigma_max, material.stress_limit),
            "V": quality.volume_index(2 * geometry.volume, limit),
        }
        return quality.zero_index_reasons(
            indices, self.weights, self._limit_quantities(sigma_max, geometry.volume)
        )

    def _limit_quantities(self, sigma_max: float, finger_volume: float) -> dict[str, str]:
        """The stress and volume and their limits, formatted for the zero-index reasons."""
        return {
            "stress": format_si(sigma_max, "pressure"),
            "stress_limit": format_si(self.task.finger.material.stress_limit, "pressure"),
            "volume": format_si(2 * finger_volume, "volume"),
            "volume_limit": format_si(self.task.objective.volume_limit, "volume"),
        }

    def _alignment(self, perturbed: list[TrialRecord], is_held: np.ndarray) -> float:
        """A per variant (each against its own spread), averaged over the variants."""
        held = [r for r, is_h in zip(perturbed, is_held) if is_h]
        return float(
            np.mean(
                [
                    self.variant_alignment([r for r in held if r.variant == variant])
                    for variant in range(len(self.parts))
                ]
            )
        )

    def variant_alignment(self, held: Sequence[TrialRecord]) -> float:
        """Alignment index A of one variant's held trials (docs/concepts.md).

        Final poses are expressed in the nominal object frame, the frame the
        perturbation axes are defined in; σexp is the generator's (a/√3 or σ) for
        random sets and the spread of the offsets actually applied for sweeps and
        factorial sets.
        """
        return self._poses_alignment(self._nominal_poses(held))

    def _nominal_poses(self, records: Sequence[TrialRecord]) -> np.ndarray:
        """(n, 7) final poses of ``records`` in the nominal object frame, the frame the
        perturbation axes are defined in."""
        if not records:
            return np.zeros((0, 7))
        motion = matrices_from_vectors([r.pose_after_motion for r in records])
        return vectors_from_matrices(np.linalg.inv(self.grasp) @ motion)

    def _poses_alignment(self, final_poses: np.ndarray) -> float:
        """A of one variant's held trials, from their :meth:`_nominal_poses`."""
        return poses_alignment(final_poses, self.trials.axes_perturbed, self._expected_sigma)

    @cached_property
    def _expected_sigma(self) -> np.ndarray:
        """σexp per axis of the trial set (once per evaluator: the bootstrap asks often)."""
        trials = self.trials
        if trials.generator in ("sobol", "random"):
            return quality.expected_sigma(trials.bounds, trials.distribution)
        return trials.deltas[~trials.is_reference].std(axis=0)

    def _load_z(self, results: list[TrialResult], is_held: np.ndarray) -> float:
        """z (TCP frame) of the contact farthest from the finger root: the worst lever arm."""
        zs = []
        for result, held in zip(results, is_held):
            if held and len(result.contact_points):
                pose = matrix_from_vector(result.pose_after_motion)
                zs.append((result.contact_points @ pose[:3, :3].T + pose[:3, 3])[:, 2].max())
        return float(max(zs)) if zs else self.task.finger.cut_position


def objective_intervals(
    executor: Executor,
    inputs: Sequence[BootstrapInputs],
    n_resamples: int = 500,
    level: float = 0.95,
) -> list[tuple[float, float]]:
    """:meth:`Evaluator.objective_interval` of several evaluations, one per worker task:
    the same intervals, computed while the workers would otherwise idle."""
    chunk_function = partial(bootstrap_intervals, n_resamples=n_resamples, level=level)
    return executor.map(chunk_function, inputs)


def _pose6_from_delta(delta: Sequence[float]) -> np.ndarray:
    """(x, y, z, rotation vector) of a perturbation, for the coverage kd-tree."""
    rotvec = Rotation.from_euler("xyz", np.asarray(delta[3:])).as_rotvec()
    return np.concatenate([np.asarray(delta[:3]), rotvec])


def _angles_or_nan(poses: np.ndarray, references: np.ndarray) -> np.ndarray:
    """(n,) rotation angles (rad) between (n, 7) poses and their references (one (7,)
    pose or (n, 7)), NaN where either is not finite."""
    references = np.broadcast_to(references, poses.shape)
    angles = np.full(len(poses), np.nan)
    finite = np.all(np.isfinite(poses), axis=1) & np.all(np.isfinite(references), axis=1)
    if finite.any():
        angles[finite] = rotation_angles_between(poses[finite], references[finite])
    return angles


TRIALS_CSV_COLUMNS = (
    "index",
    "variant",
    "is_reference",
    "status",
    "x_m",
    "y_m",
    "z_m",
    "Rx_rad",
    "Ry_rad",
    "Rz_rad",
    "rotation_error_close_rad",
    "rotation_error_motion_rad",
    "max_penetration_m",
    "collision_model",
)


def trial_rows(trials: Sequence[dict], collision_model: str) -> list[dict]:
    """One row per trial, keyed by :data:`TRIALS_CSV_COLUMNS`, from
    :meth:`TrialRecord.as_dict` dicts; ``collision_model`` is the evaluation's."""
    return [
        dict(
            zip(
                TRIALS_CSV_COLUMNS,
                (
                    t["index"],
                    t["variant"],
                    int(t["is_reference"]),
                    t["status"],
                    *(t["delta"][axis] for axis in AXES),
                    t["rotation_error_close"],
                    t["rotation_error_motion"],
                    t["max_penetration"],
                    collision_model,
                ),
            )
        )
        for t in trials
    ]


def trials_csv(trials: Sequence[dict], collision_model: str) -> str:
    """``trials.csv``: :func:`trial_rows` as CSV (SI units in the header)."""
    lines = [",".join(TRIALS_CSV_COLUMNS)]
    for row in trial_rows(trials, collision_model):
        lines.append(",".join(v if isinstance(v, str) else repr(v) for v in row.values()))
    return "\n".join(lines) + "\n"
