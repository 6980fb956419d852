"""From a design's simulated trials to its :class:`~gripopt.evaluation.records.Evaluation`:
each trial classified against its variant's reference, every index (S C A W R T V K) and
f computed, the inputs of f's bootstrap interval, and why a design scores f = 0.

:class:`TrialScoring` holds this half of :class:`~gripopt.evaluation.evaluator.Evaluator`
(which inherits it): the evaluator prepares and simulates the trials, these methods score
them. They read the evaluator's ``task``, ``parts``, ``grasp``, ``trials``,
``robustness_trials``, ``weights``, ``seed``, ``fingers``, ``n_approach_poses``,
``geometry()`` and ``key()``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from functools import cached_property

import numpy as np
from scipy.spatial.transform import Rotation

from gripopt.common.perturb import TrialSet
from gripopt.common.poses import (
    matrices_from_vectors,
    matrix_from_vector,
    rotation_angles_between,
    vector_from_matrix,
    vectors_from_matrices,
)
from gripopt.common.units import format_si
from gripopt.evaluation import quality
from gripopt.evaluation.records import Evaluation, TrialRecord
from gripopt.evaluation.worker import BootstrapInputs, bootstrap_interval, poses_alignment
from gripopt.sim import TrialResult
from gripopt.task import COMPACTNESS_FAMILIES, Design

STATUSES = quality.TRIAL_STATUSES


class TrialScoring:
    """The scoring half of :class:`~gripopt.evaluation.evaluator.Evaluator` (module
    docstring): trial records, indices, f and its bootstrap inputs."""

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
