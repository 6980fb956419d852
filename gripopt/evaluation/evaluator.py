"""Design → Evaluation: geometry → trial specs → parallel map → indices.

An :class:`Evaluator` is prepared once per task and run: it builds the part models and
the trial set (common random numbers for every design), then evaluates designs, many at
a time when the optimizer hands it a whole slice, so all their trials share one
parallel map. The evaluator prepares and simulates the trials (their specs, the key
of an evaluation in the store); scoring them into an
:class:`~gripopt.evaluation.records.Evaluation` is the half it inherits from
:class:`~gripopt.evaluation.scoring.TrialScoring`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import TrialSet, trial_set
from gripopt.common.poses import (
    matrix_from_delta,
    matrix_from_xyz_angles,
    vector_from_matrix,
)
from gripopt.common.stages import long_step
from gripopt.evaluation.contact import ContactModel, contact_model, curvature_radius
from gripopt.evaluation.fingerprint import current_code_fingerprint
from gripopt.evaluation.fingers import FingerBuilder, Fingers, canonical_design, finger_pieces
from gripopt.evaluation.parallel import Executor, WorkerDeath
from gripopt.evaluation.records import Evaluation
from gripopt.evaluation.scoring import TrialScoring
from gripopt.evaluation.worker import (
    BootstrapInputs,
    bootstrap_intervals,
    simulate_and_score,
)
from gripopt.geometry.part import DecompositionError, PartModel, part_model
from gripopt.sim import Shape, TrialResult, TrialSpec, engine_version
from gripopt.task import COMPACTNESS_FAMILIES, Design, Task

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


#: The physics settings a trial's spec takes as they are, by the name of the spec's field
#: (the other keys of ``Evaluator.physics`` only key the evaluation: schema, code, engine,
#: support).
SPEC_SETTINGS = (
    "friction",
    "support_friction",
    "grip_force",
    "closing_speed",
    "opening",
    "lift_distance",
    "lift_speed",
    "acceleration",
    "motion_distance",
    "motion_speed",
    "motion_acceleration",
    "hold_time",
    "timestep",
    "solver_iterations",
    "drop_distance",
    "spinning_friction",
    "skip_cruise",
    "rest_time",
    "carry_timestep",
    "approach_gap",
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


class Evaluator(TrialScoring):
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
            "rest_time": e.rest_time,
            "carry_timestep": e.carry_timestep,
            "approach_gap": e.approach_gap,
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
        return TrialSpec(
            finger_hulls=hulls,
            object_shape=Shape(kind=part.kind, dimensions=part.dimensions, hulls=part.hulls),
            object_mass=part.mass,
            object_inertia=part.inertia,
            object_pose=vector_from_matrix(tcp_from_body),
            support_z=support_z,
            insert_stiffness=insert_stiffness,
            insert_damping=insert_damping,
            right_finger_hulls=right_hulls,
            **{name: self.physics[name] for name in SPEC_SETTINGS},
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
