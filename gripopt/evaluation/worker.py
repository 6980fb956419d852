"""What the evaluator's workers run: a chunk of trials with the Ferrari–Canny ε of its
held ones, and bootstrap intervals of f.

Kept apart from ``evaluator``, which builds the fingers, the part models and the trial
specs (trimesh, manifold3d): a worker unpickles its task by importing the module the
function lives in, and this one needs only the simulator and the quality indices. A
worker then starts in two thirds of the evaluator's import time, and both workers wait
for those imports before a run's first trials (docs/performance.md, "A worker's imports
and the coordinator's scoring").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gripopt.evaluation import quality
from gripopt.sim import TrialResult, TrialSpec, run_trials


def simulate_and_score(
    specs: list[TrialSpec],
    max_radius: float,
    wrench_torsion: float = 0.0,
    engine: str = "pybullet",
) -> list[tuple[TrialResult, float]]:
    """Run a chunk of trials and the Ferrari–Canny ε of each held one (a worker's task).

    ε is computed here, next to the simulation, rather than by the coordinating process:
    its 6-D convex hull is the costliest part of scoring a trial, and serial work after
    the parallel map caps the speed-up (docs/performance.md, "Figures behind the code's
    limits").
    ``max_radius`` (m) divides the torques; ``wrench_torsion`` (m) is the soft-finger
    torsional friction of W, 0 for point contacts. ``engine`` names the physics engine
    ("pybullet" | "mujoco").
    """
    scored = []
    for spec, result in zip(specs, run_trials(specs, engine)):
        epsilon = 0.0
        if result.status == "held":
            epsilon = quality.ferrari_canny_epsilon(
                result.contact_points,
                result.contact_normals,
                spec.friction,
                max_radius,
                torsional_friction=wrench_torsion,
            )
        scored.append((result, epsilon))
    return scored


@dataclass(frozen=True)
class BootstrapInputs:
    """One evaluation's perturbed trials as the bootstrap of f resamples them
    (``Evaluator.bootstrap_inputs``): per trial its variant, approach pose (position
    and rotation vector), status, final pose in the nominal object frame (NaN unless
    held) and ε; the indices kept fixed and the objective's weights (those > 0 only)."""

    objective: float
    seed: int
    variants: np.ndarray
    n_parts: int
    approach: np.ndarray
    statuses: tuple[str, ...]
    is_held: np.ndarray
    final_poses: np.ndarray
    epsilons: tuple[float, ...]
    fixed: dict[str, float]
    weights: dict[str, float]
    coverage_radii: tuple[float, float]
    axes_perturbed: np.ndarray
    expected_sigma: np.ndarray


def bootstrap_intervals(
    inputs: list[BootstrapInputs], n_resamples: int, level: float
) -> list[tuple[float, float]]:
    """:func:`bootstrap_interval` of each of ``inputs`` (a worker's task)."""
    return [bootstrap_interval(b, n_resamples, level) for b in inputs]


def bootstrap_interval(b: BootstrapInputs, n_resamples: int, level: float) -> tuple[float, float]:
    """Central ``level`` interval of f over ``n_resamples`` resamples of ``b``'s trials,
    each variant's resampled with replacement (``Evaluator.objective_interval``)."""
    if not len(b.statuses):
        return (b.objective, b.objective)
    tail = 50.0 * (1.0 - level)
    low, high = np.percentile(bootstrap_objectives(b, n_resamples), [tail, 100.0 - tail])
    return float(low), float(high)


def bootstrap_samples(inputs: list[BootstrapInputs], n_resamples: int) -> list[np.ndarray]:
    """:func:`bootstrap_objectives` of each of ``inputs`` (a worker's task)."""
    return [bootstrap_objectives(b, n_resamples) for b in inputs]


def bootstrap_objectives(b: BootstrapInputs, n_resamples: int) -> np.ndarray:
    """(n_resamples,) f recomputed on resamples of ``b``'s trials, each variant's
    resampled with replacement.

    The resamples come from a generator seeded by the trial set's seed, and pick trial
    positions within each variant: two evaluations on the same trial set get the same
    resamples, so the difference of their arrays is the paired bootstrap of the
    difference of their f (the auto search's race and ties)."""
    if not len(b.statuses):
        return np.full(n_resamples, b.objective)
    rng = np.random.default_rng(np.random.SeedSequence([b.seed, 0xB007]))
    by_variant = [np.flatnonzero(b.variants == v) for v in range(b.n_parts)]
    is_success = np.array([s == "success" for s in b.statuses])
    position_radius, angle_radius = b.coverage_radii
    # f reads only the indices of weight > 0 (quality.objective), the ones b.weights
    # holds: the others are not resampled, C above all (a kd-tree merge per resample).
    objectives = np.empty(n_resamples)
    for r in range(n_resamples):
        picked = np.concatenate(
            [rng.choice(group, len(group)) for group in by_variant if len(group)]
        )
        held = picked[b.is_held[picked]]
        indices = {}  # in the order S, C, A, W, then the fixed ones: f's sum runs in it
        if "S" in b.weights:
            indices["S"] = quality.success_index([b.statuses[i] for i in picked]).S
        if "C" in b.weights:
            indices["C"] = quality.coverage_index(
                b.approach[picked], is_success[picked], position_radius, angle_radius
            )
        if "A" in b.weights:
            indices["A"] = alignment_of(b, picked)
        if "W" in b.weights:
            indices["W"] = quality.wrench_index([b.epsilons[i] for i in held])
        indices.update(b.fixed)
        usable = {k: v for k, v in indices.items() if k in b.weights and not math.isnan(v)}
        objectives[r] = quality.objective(usable, {k: b.weights[k] for k in usable})
    return objectives


def alignment_of(b: BootstrapInputs, picked: np.ndarray) -> float:
    """A of the trials at positions ``picked`` of ``b`` (a resample, or every trial): the
    mean over the variants of each one's held trials' alignment."""
    held = picked[b.is_held[picked]]
    return float(
        np.mean(
            [
                poses_alignment(
                    b.final_poses[held[b.variants[held] == v]], b.axes_perturbed, b.expected_sigma
                )
                for v in range(b.n_parts)
            ]
        )
    )


def poses_alignment(
    final_poses: np.ndarray, axes_perturbed: np.ndarray, expected_sigma: np.ndarray
) -> float:
    """A of one variant's held trials from their (n, 7) final poses in the nominal object
    frame."""
    if not axes_perturbed.any():
        return 1.0 if len(final_poses) else 0.0
    return quality.alignment_index(final_poses, axes_perturbed, expected_sigma)
