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
    difference of their f (the auto search's race and ties).

    S, A and W are computed for all resamples at once (numpy over the resamples): one
    resample at a time, with scipy's rotations, took 0.2 s for the magnet's 500, and the
    auto search's race asks for them at every fidelity step. C keeps its kd-tree merge
    per resample."""
    if not len(b.statuses):
        return np.full(n_resamples, b.objective)
    picks = bootstrap_picks(b, n_resamples)
    # f reads only the indices of weight > 0 (quality.objective), the ones b.weights
    # holds: the others are not resampled, C above all (a kd-tree merge per resample).
    columns = {}  # in the order S, C, A, W, then the fixed ones: f's sum runs in it
    if "S" in b.weights:
        statuses = np.asarray(b.statuses)
        n_held = np.isin(statuses, list(quality.HELD_STATUSES))[picks].sum(axis=1)
        n_valid = (statuses != "invalid")[picks].sum(axis=1)
        columns["S"] = np.divide(n_held, n_valid, out=np.zeros(n_resamples), where=n_valid > 0)
    if "C" in b.weights:
        is_success = np.array([s == "success" for s in b.statuses])
        columns["C"] = np.array(
            [
                quality.coverage_index(b.approach[row], is_success[row], *b.coverage_radii)
                for row in picks
            ]
        )
    if "A" in b.weights:
        columns["A"] = alignments(b, picks)
    if "W" in b.weights:
        held = b.is_held[picks]
        epsilons = np.where(held, np.asarray(b.epsilons, dtype=float)[picks], 0.0)
        n_held = held.sum(axis=1)
        mean = np.divide(epsilons.sum(axis=1), n_held, out=np.zeros(n_resamples), where=n_held > 0)
        columns["W"] = np.minimum(1.0, mean)
    for name, value in b.fixed.items():
        columns[name] = np.full(n_resamples, float(value))
    return _objectives(columns, b.weights)


def bootstrap_picks(b: BootstrapInputs, n_resamples: int) -> np.ndarray:
    """(n_resamples, n) trial positions of each resample: each variant's positions drawn
    with replacement, variant after variant, from the trial set's generator."""
    rng = np.random.default_rng(np.random.SeedSequence([b.seed, 0xB007]))
    groups = [g for g in (np.flatnonzero(b.variants == v) for v in range(b.n_parts)) if len(g)]
    return np.array(
        [np.concatenate([rng.choice(g, len(g)) for g in groups]) for _ in range(n_resamples)]
    )


def _objectives(columns: dict[str, np.ndarray], weights: dict[str, float]) -> np.ndarray:
    """:func:`quality.objective` of each row of the index ``columns``, each row over the
    indices that are not NaN there (an index a resample cannot estimate decides nothing)."""
    names = [name for name in columns if name in weights]
    values = np.column_stack([columns[name] for name in names])
    weight = np.array([weights[name] for name in names])
    usable = ~np.isnan(values)
    positive = usable & (values > 0)
    logs = np.log(np.where(positive, values, 1.0))
    objectives = np.exp((logs * weight).sum(axis=1) / (usable * weight).sum(axis=1))
    objectives[(usable & (values == 0)).any(axis=1)] = 0.0
    return objectives


def alignments(b: BootstrapInputs, picks: np.ndarray) -> np.ndarray:
    """A of each row of ``picks`` (trial positions of ``b``: a resample, or every trial):
    the mean over the variants of each one's held trials' alignment, as
    :func:`quality.alignment_index` computes it, for all rows at once."""
    held = b.is_held[picks]
    # A trial that was not held has no final pose (NaN): it weighs 0, and the identity
    # stands in for its pose so that no NaN enters a sum.
    poses = np.where(held[..., None], b.final_poses[picks], [0, 0, 0, 0, 0, 0, 1.0])
    variants = b.variants[picks]
    return np.mean(
        [
            _weighted_alignment(poses, held & (variants == v), b.axes_perturbed, b.expected_sigma)
            for v in range(b.n_parts)
        ],
        axis=0,
    )


def _weighted_alignment(
    poses: np.ndarray, chosen: np.ndarray, axes_perturbed: np.ndarray, expected_sigma: np.ndarray
) -> np.ndarray:
    """A of the poses ``chosen`` in each row of ``poses`` (rows, n, 7): the sample
    standard deviations (ddof = 1) of the positions and of the rotation vectors about
    each row's mean orientation (the quaternions' weighted eigen-mean, as
    ``Rotation.mean``); 0 where fewer than 2 poses are chosen."""
    weight = chosen.astype(float)
    count = weight.sum(axis=1)
    if not axes_perturbed.any():
        return (count > 0).astype(float)
    terms = []
    with np.errstate(divide="ignore", invalid="ignore"):
        translation = axes_perturbed[:3]
        if translation.any():
            sigma = _weighted_std(poses[..., :3], weight, count)[:, translation].mean(axis=1)
            terms.append(np.maximum(0.0, 1.0 - sigma / expected_sigma[:3][translation].mean()))
        rotation = axes_perturbed[3:]
        if rotation.any():
            quats = poses[..., 3:] / np.linalg.norm(poses[..., 3:], axis=-1, keepdims=True)
            _, vectors = np.linalg.eigh(np.einsum("rn,rni,rnj->rij", weight, quats, quats))
            mean = vectors[..., -1]  # the eigenvector of the largest eigenvalue
            inverse = mean * [-1.0, -1.0, -1.0, 1.0]
            rotvecs = _rotvec(_quat_product(inverse[:, None, :], quats))
            sigma = _weighted_std(rotvecs, weight, count)[:, rotation].mean(axis=1)
            terms.append(np.maximum(0.0, 1.0 - sigma / expected_sigma[3:][rotation].mean()))
    alignment = np.mean(terms, axis=0)
    alignment[count < 2] = 0.0
    return alignment


def _weighted_std(values: np.ndarray, weight: np.ndarray, count: np.ndarray) -> np.ndarray:
    """(rows, k) sample standard deviation (ddof = 1) of ``values`` (rows, n, k) over the
    entries of weight 1 in each row."""
    mean = np.einsum("rn,rnk->rk", weight, values) / count[:, None]
    squares = np.einsum("rn,rnk->rk", weight, (values - mean[:, None, :]) ** 2)
    return np.sqrt(squares / (count[:, None] - 1.0))


def _quat_product(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Hamilton product p q of quaternions (x, y, z, w), broadcast: the rotation q, then p."""
    px, py, pz, pw = np.moveaxis(p, -1, 0)
    qx, qy, qz, qw = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
            pw * qw - px * qx - py * qy - pz * qz,
        ],
        axis=-1,
    )


def _rotvec(quats: np.ndarray) -> np.ndarray:
    """Rotation vectors of unit quaternions (x, y, z, w), as ``Rotation.as_rotvec``: the
    quaternion with w >= 0, its angle 2 atan2(|xyz|, w), a series near 0."""
    quats = np.where(quats[..., 3:] < 0, -quats, quats)
    norm = np.linalg.norm(quats[..., :3], axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(norm, quats[..., 3:])
    small = angle <= 1e-3
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(
            small, 2.0 + angle**2 / 12.0 + 7.0 * angle**4 / 2880.0, angle / np.sin(angle / 2.0)
        )
    return scale * quats[..., :3]


def poses_alignment(
    final_poses: np.ndarray, axes_perturbed: np.ndarray, expected_sigma: np.ndarray
) -> float:
    """A of one variant's held trials from their (n, 7) final poses in the nominal object
    frame."""
    if not axes_perturbed.any():
        return 1.0 if len(final_poses) else 0.0
    return quality.alignment_index(final_poses, axes_perturbed, expected_sigma)
