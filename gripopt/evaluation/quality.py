"""Quality indices of a finger design and the weighted objective (docs/concepts.md).

Every index is a pure function of arrays produced by the trials or by the geometry, and
lies in [0, 1] with higher better:

- S success, C coverage, A alignment, W wrench (Ferrari–Canny ε), R robustness —
  from the simulated trials (cutout paper §3.1; docs/concepts.md);
- T stress, V volume, K compactness — from the finger geometry (docs/concepts.md, SMS paper);
- the objective f, the weighted geometric mean of the indices (cutout paper eq. 2).

Trial statuses are the strings of docs/concepts.md: ``"success"``, ``"misaligned"``,
``"failure"``, ``"interference"`` and ``"invalid"``.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull, QhullError, cKDTree
from scipy.spatial.transform import Rotation

from gripopt.common.friction import contact_wrenches

INDEX_NAMES: tuple[str, ...] = ("S", "C", "A", "W", "R", "T", "V", "K")

#: What each index is called in tables and reports. S counts every held grasp, success
#: and misaligned alike, so it is the held fraction, not the success rate.
INDEX_LABELS: dict[str, str] = {
    "S": "held fraction",
    "C": "coverage",
    "A": "alignment",
    "W": "wrench",
    "R": "robustness",
    "T": "stress",
    "V": "volume",
    "K": "compactness",
}

#: Fewer distinct approach poses than this make C coarse (each one moves C by > 10 %).
MIN_APPROACH_POSES = 10
"""The quality indices, in the order of the cutout paper (§3.1) plus K of the SMS paper."""

DEFAULT_WEIGHTS: dict[str, float] = {
    "S": 0.1,
    "C": 0.0,
    "A": 1.0,
    "W": 0.1,
    "R": 0.0,
    "T": 0.01,
    "V": 0.01,
    "K": 0.0,
}
"""Objective weights of the cutout paper, Table 2 (K, not in the paper, weighs 0).

A plain dict so it serialises to JSON and pickles; copy it (``dict(DEFAULT_WEIGHTS)``)
before changing a weight.
"""

TRIAL_STATUSES: tuple[str, ...] = ("success", "misaligned", "failure", "interference", "invalid")
"""Outcome of one grasp trial (docs/concepts.md, plus the interference check of step 3)."""

HELD_STATUSES: frozenset[str] = frozenset({"success", "misaligned"})
"""Statuses in which the object is held at the end of the trial (the set H of docs/concepts.md)."""

Z_95 = 1.959963984540054
"""Standard normal quantile for a two-sided 95 % interval."""

# A hull facet closer to the origin than this counts as passing through it: Qhull's own
# round-off on unit-scale wrenches is ~1e-15, and no grasp worth keeping has ε this small.
_EPSILON_TOLERANCE = 1e-12


# --------------------------------------------------------------------------------------
# Success S and robustness R: counts of trial outcomes
# --------------------------------------------------------------------------------------


def wilson_interval(n_success: int, n_total: int, z: float = Z_95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    n_success : int
        Number of successes, 0 ≤ n_success ≤ n_total.
    n_total : int
        Number of Bernoulli trials.
    z : float
        Standard normal quantile; the default gives a two-sided 95 % interval.

    Returns
    -------
    low, high : float
        Bounds of the interval, within [0, 1]. With no trials nothing is known and the
        interval is (0, 1).

    Notes
    -----
    Wilson (1927): centre (p̂ + z²/2n)/(1 + z²/n), half-width
    z/(1 + z²/n)·√(p̂(1 − p̂)/n + z²/4n²). Unlike the normal approximation it stays inside
    [0, 1] and is not degenerate at p̂ = 0 or 1, which is where good designs live.
    """
    if n_total < 0 or not 0 <= n_success <= n_total:
        raise ValueError(
            "wilson_interval needs 0 <= n_success <= n_total. "
            f"Got n_success={n_success}, n_total={n_total} instead."
        )
    if n_total == 0:
        return (0.0, 1.0)
    p_hat = n_success / n_total
    z2_over_n = z * z / n_total
    denominator = 1.0 + z2_over_n
    centre = (p_hat + z2_over_n / 2.0) / denominator
    half_width = (z / denominator) * math.sqrt(
        p_hat * (1.0 - p_hat) / n_total + z2_over_n / (4.0 * n_total)
    )
    # At p̂ = 0 or 1 one bound is exactly 0 or 1; set it rather than keep the round-off.
    low = 0.0 if n_success == 0 else centre - half_width
    high = 1.0 if n_success == n_total else centre + half_width
    return (low, high)


@dataclass(frozen=True)
class SuccessSummary:
    """Outcome counts of a trial set and the success index S (docs/concepts.md).

    Attributes
    ----------
    n_success, n_misaligned, n_failure, n_interference, n_invalid : int
        Number of trials with each status.
    n_held : int
        |H| = n_success + n_misaligned.
    n_valid : int
        |V| = all trials − invalid ones (interference is valid: the grasp was attempted).
    S : float
        |H| / |V|; 0 when no trial is valid.
    success_fraction, misaligned_fraction, failure_fraction, interference_fraction : float
        Fractions of |V| with each status; they sum to 1 (0 each when |V| = 0).
    S_interval : tuple of float
        Wilson 95 % interval of S, (0, 1) when |V| = 0.
    """

    n_success: int
    n_misaligned: int
    n_failure: int
    n_interference: int
    n_invalid: int
    n_held: int
    n_valid: int
    S: float
    success_fraction: float
    misaligned_fraction: float
    failure_fraction: float
    interference_fraction: float
    S_interval: tuple[float, float]


def success_index(statuses: Sequence[str]) -> SuccessSummary:
    """Success index S = |H| / |V| with the outcome fractions (docs/concepts.md).

    Parameters
    ----------
    statuses : sequence of str
        One status per trial, each one of `TRIAL_STATUSES`.

    Returns
    -------
    SuccessSummary
        Counts, S, the fractions of success, misaligned, failure and interference over
        the valid trials, and the Wilson 95 % interval of S.
    """
    counts = Counter(statuses)
    unknown = sorted(set(counts) - set(TRIAL_STATUSES))
    if unknown:
        raise ValueError(
            f"The 'statuses' of success_index must each be one of {list(TRIAL_STATUSES)}. "
            f"Got {unknown} instead."
        )
    n_held = counts["success"] + counts["misaligned"]
    n_valid = sum(counts.values()) - counts["invalid"]

    def fraction(n: int) -> float:
        return n / n_valid if n_valid else 0.0

    return SuccessSummary(
        n_success=counts["success"],
        n_misaligned=counts["misaligned"],
        n_failure=counts["failure"],
        n_interference=counts["interference"],
        n_invalid=counts["invalid"],
        n_held=n_held,
        n_valid=n_valid,
        S=fraction(n_held),
        success_fraction=fraction(counts["success"]),
        misaligned_fraction=fraction(counts["misaligned"]),
        failure_fraction=fraction(counts["failure"]),
        interference_fraction=fraction(counts["interference"]),
        S_interval=wilson_interval(n_held, n_valid),
    )


def robustness_index(statuses: Sequence[str]) -> float:
    """Robustness index R: held fraction of the valid trials of the scaled trial set.

    Parameters
    ----------
    statuses : sequence of str
        Statuses of the trials drawn with the perturbation scaled by `robustness_scale`
        (docs/concepts.md), each one of `TRIAL_STATUSES`.

    Returns
    -------
    float
        |H| / |V| of that set, in [0, 1]; 0 when no trial is valid.
    """
    return success_index(statuses).S


# --------------------------------------------------------------------------------------
# Coverage C of approach poses
# --------------------------------------------------------------------------------------


def count_distinct_poses(poses: np.ndarray, position_radius: float, angle_radius: float) -> int:
    """Number of distinct poses after a greedy kd-tree merge (docs/concepts.md).

    Parameters
    ----------
    poses : (n, 6) float
        Poses as position (x, y, z) in m and rotation vector (rx, ry, rz) in rad.
    position_radius : float, m
        Poses within this distance of a kept pose (and within `angle_radius`) merge into it.
    angle_radius : float, rad
        Geodesic rotation angle between two orientations below which they count as equal.

    Returns
    -------
    int
        Number of kept poses.

    Notes
    -----
    Two stages rather than one scaled metric, so that each radius means exactly what it
    says: a kd-tree (``scipy.spatial.cKDTree``) finds the poses within `position_radius`
    (≤, the kd-tree's convention) and of those, the ones whose relative rotation angle
    2·arccos|q_i·q_j| is ≤ `angle_radius` are merged. A rotation-vector distance would
    be wrong near 180° and anisotropic elsewhere.

    The filter is greedy: walk the poses in lexicographic order of their coordinates,
    keep a pose unless an earlier kept pose has merged it, and merge every pose within
    both radii of each kept one. The sort makes the count a function of the set of
    poses, not of the order in which the trials were generated.
    """
    poses = np.asarray(poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6:
        raise ValueError(f"poses must be an (n, 6) array. Got shape {poses.shape} instead.")
    if len(poses) == 0:
        return 0
    poses = poses[np.lexsort(poses.T[::-1])]
    positions = poses[:, :3]
    quaternions = Rotation.from_rotvec(poses[:, 3:]).as_quat()
    neighbours = cKDTree(positions).query_ball_point(positions, r=position_radius)
    # cos(θ/2) of the angle radius: |q_i·q_j| ≥ this ⇔ angle ≤ angle_radius, no arccos.
    min_abs_dot = math.cos(min(angle_radius, math.pi) / 2.0)
    is_merged = np.zeros(len(poses), dtype=bool)
    n_distinct = 0
    for i in range(len(poses)):
        if is_merged[i]:
            continue
        n_distinct += 1
        candidates = np.asarray(neighbours[i], dtype=int)
        abs_dots = np.abs(quaternions[candidates] @ quaternions[i])
        is_merged[candidates[abs_dots >= min_abs_dot - 1e-12]] = True
    return n_distinct


def coverage_index(
    approach_poses: np.ndarray,
    is_success: np.ndarray,
    position_radius: float = 1e-3,
    angle_radius: float = math.radians(15.0),
) -> float:
    """Coverage index C = distinct successful / distinct sampled approach poses.

    Parameters
    ----------
    approach_poses : (n, 6) float
        Sampled approach poses, position in m and rotation vector in rad.
    is_success : (n,) bool
        Whether each approach ended in a successful grasp (what counts as one — held, or
        held and aligned — is the caller's choice).
    position_radius : float, m
        Merge radius in position (task field; default 1 mm, docs/concepts.md).
    angle_radius : float, rad
        Merge radius in orientation (task field; default 15°, docs/concepts.md).

    Returns
    -------
    float
        C in [0, 1]; 0 when no pose was sampled.

    Notes
    -----
    Numerator and denominator are each filtered on their own with
    `count_distinct_poses` (cutout paper §3.1; Wolniakowski et al. 2013). A greedy
    filter of a subset can, in rare chains of poses just under the radius apart, keep
    more representatives than the filter of the full set; C is capped at 1 for that case.
    """
    approach_poses = np.asarray(approach_poses, dtype=float)
    is_success = np.asarray(is_success, dtype=bool)
    if approach_poses.ndim != 2 or approach_poses.shape[1] != 6:
        raise ValueError(
            f"approach_poses must be an (n, 6) array. Got shape {approach_poses.shape} instead."
        )
    if is_success.shape != (len(approach_poses),):
        raise ValueError(
            f"is_success must have shape ({len(approach_poses)},) to match approach_poses. "
            f"Got shape {is_success.shape} instead."
        )
    if position_radius < 0 or angle_radius < 0:
        raise ValueError(
            "position_radius and angle_radius must be >= 0. "
            f"Got {position_radius} and {angle_radius} instead."
        )
    n_sampled = count_distinct_poses(approach_poses, position_radius, angle_radius)
    if n_sampled == 0:
        return 0.0
    n_successful = count_distinct_poses(approach_poses[is_success], position_radius, angle_radius)
    return min(1.0, n_successful / n_sampled)


# --------------------------------------------------------------------------------------
# Alignment A
# --------------------------------------------------------------------------------------


def expected_sigma(bounds: np.ndarray, distribution: str) -> np.ndarray:
    """Standard deviation of the input perturbation per axis (docs/concepts.md).

    Parameters
    ----------
    bounds : (6,) float, m for x, y, z and rad for Rx, Ry, Rz
        Half-width a of a uniform ±a perturbation, or σ of a Gaussian one.
    distribution : {"uniform", "gaussian"}
        How the perturbation is drawn.

    Returns
    -------
    (6,) float
        a/√3 for uniform, σ for Gaussian (the truncation of the Gaussian generator is
        ignored: at ±3σ it lowers the standard deviation by about 1 %).
    """
    bounds = np.asarray(bounds, dtype=float)
    if distribution == "uniform":
        return bounds / math.sqrt(3.0)
    if distribution == "gaussian":
        return bounds.copy()
    raise ValueError(
        "The 'distribution' parameter of expected_sigma must be one of "
        f"['uniform', 'gaussian']. Got {distribution!r} instead."
    )


def alignment_index(
    final_poses: np.ndarray, is_axis_perturbed: np.ndarray, expected_sigmas: np.ndarray
) -> float:
    """Alignment index A: how much tighter the final poses are than the input noise.

    A = ½[max(0, 1 − σp/σp,exp) + max(0, 1 − σa/σa,exp)] (docs/concepts.md).

    Parameters
    ----------
    final_poses : (m, 7) float
        Final object pose in the TCP frame of each held trial: position x, y, z in m and
        unit quaternion qx, qy, qz, qw (scalar last, as scipy).
    is_axis_perturbed : (6,) bool
        Which of x, y, z, Rx, Ry, Rz the perturbation acts on.
    expected_sigmas : (6,) float, m for x, y, z and rad for Rx, Ry, Rz
        Standard deviation of the perturbation per axis (see `expected_sigma`).

    Returns
    -------
    float
        A in [0, 1]: 1 when every grasp ends in the same pose, 0 when the final spread is
        no smaller than the input one, and 0 when fewer than 2 trials were held (a spread
        cannot be estimated, and too few held grasps should not look aligned).

    Notes
    -----
    σp is the mean over the perturbed translation axes of the sample standard deviation
    (ddof = 1, unbiased variance for the small sets of held trials) of the final
    position along that axis. σa is the same mean for the perturbed rotation axes, of the
    final orientation as a rotation vector relative to the mean orientation
    (``Rotation.mean``), δR_i = R̄ᵀR_i, i.e. in the axes of the mean object frame — the
    frame in which Rx, Ry, Rz perturb the object (docs/concepts.md). σp,exp and σa,exp are
    the means of `expected_sigmas` over the same axes. When only translation (or only
    rotation) axes are perturbed, A is that one term alone, so that an unperturbed half
    neither caps A at ½ nor divides by zero.
    """
    final_poses = np.asarray(final_poses, dtype=float)
    is_axis_perturbed = np.asarray(is_axis_perturbed, dtype=bool)
    expected_sigmas = np.asarray(expected_sigmas, dtype=float)
    if final_poses.ndim != 2 or final_poses.shape[1] != 7:
        raise ValueError(
            f"final_poses must be an (m, 7) array. Got shape {final_poses.shape} instead."
        )
    if is_axis_perturbed.shape != (6,) or expected_sigmas.shape != (6,):
        raise ValueError(
            "is_axis_perturbed and expected_sigmas must have shape (6,). "
            f"Got {is_axis_perturbed.shape} and {expected_sigmas.shape} instead."
        )
    if not is_axis_perturbed.any():
        raise ValueError(
            "alignment_index needs at least one perturbed axis in 'is_axis_perturbed'. "
            "Got none; A is undefined without input noise."
        )
    if np.any(expected_sigmas[is_axis_perturbed] <= 0):
        raise ValueError(
            "The 'expected_sigmas' of alignment_index must be > 0 on every perturbed axis. "
            f"Got {expected_sigmas.tolist()} for perturbed axes "
            f"{is_axis_perturbed.tolist()} instead."
        )
    if len(final_poses) < 2:
        return 0.0

    terms = []
    is_translation_perturbed = is_axis_perturbed[:3]
    if is_translation_perturbed.any():
        position_sigmas = np.std(final_poses[:, :3], axis=0, ddof=1)
        sigma_p = position_sigmas[is_translation_perturbed].mean()
        sigma_p_expected = expected_sigmas[:3][is_translation_perturbed].mean()
        terms.append(max(0.0, 1.0 - sigma_p / sigma_p_expected))
    is_rotation_perturbed = is_axis_perturbed[3:]
    if is_rotation_perturbed.any():
        rotations = Rotation.from_quat(final_poses[:, 3:])
        relative_rotvecs = (rotations.mean().inv() * rotations).as_rotvec()
        angle_sigmas = np.std(relative_rotvecs, axis=0, ddof=1)
        sigma_a = angle_sigmas[is_rotation_perturbed].mean()
        sigma_a_expected = expected_sigmas[3:][is_rotation_perturbed].mean()
        terms.append(max(0.0, 1.0 - sigma_a / sigma_a_expected))
    return float(np.mean(terms))


# --------------------------------------------------------------------------------------
# Wrench W: Ferrari–Canny wrench-space quality
# --------------------------------------------------------------------------------------


def ferrari_canny_epsilon(
    points: np.ndarray,
    normals: np.ndarray,
    mu: float,
    max_radius: float,
    n_edges: int = 8,
    torsional_friction: float = 0.0,
) -> float:
    """Ferrari–Canny ε: radius of the largest origin-centred ball in the wrench hull.

    Parameters
    ----------
    points, normals, mu, max_radius, n_edges, torsional_friction
        The contacts and their friction models, as
        :func:`gripopt.common.friction.contact_wrenches` takes them (torques are divided
        by ``max_radius``; ``torsional_friction`` > 0 makes them soft-finger contacts, the
        default model of W).

    Returns
    -------
    float
        ε ≥ 0 (Ferrari & Canny 1992, the L1 metric: unit normal force per contact summed
        over contacts, as the convex hull of the edge wrenches). 0 when the grasp is not
        in force closure: the origin is outside or on the hull, or the wrenches do not
        span 6-D (fewer than 7 of them, all in a hyperplane, or a Qhull failure).

    Notes
    -----
    Point (hard-finger) contacts alone can never resist a torque about the line
    through two of them, so two antipodal points give ε = 0; a finger face in contact
    shows up as several contact points, which do. Soft-finger contacts resist that
    torque through their patch's torsional friction, so a two-contact rim grasp gets
    an ε that grows with the patch.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    if points.shape != normals.shape:
        raise ValueError(
            "points and normals must both be (k, 3) arrays. "
            f"Got shapes {points.shape} and {normals.shape} instead."
        )
    if mu < 0:
        raise ValueError(f"The 'mu' parameter must be >= 0. Got {mu} instead.")
    if max_radius <= 0:
        raise ValueError(f"The 'max_radius' parameter must be > 0 m. Got {max_radius} instead.")
    if n_edges < 3:
        raise ValueError(f"The 'n_edges' parameter must be >= 3. Got {n_edges} instead.")
    if torsional_friction < 0:
        raise ValueError(
            f"The 'torsional_friction' parameter must be >= 0 m. Got {torsional_friction} instead."
        )
    if len(points) == 0:
        return 0.0
    wrenches = contact_wrenches(points, normals, mu, max_radius, n_edges, torsional_friction)
    if len(wrenches) < 7:
        return 0.0
    # Qhull does not always reject a flat 6-D set; test the affine rank first so that a
    # grasp missing one wrench direction scores 0 rather than a round-off sliver.
    singular_values = np.linalg.svd(wrenches - wrenches.mean(axis=0), compute_uv=False)
    if singular_values[-1] <= 1e-9 * singular_values[0]:
        return 0.0
    try:
        hull = ConvexHull(wrenches)
    except QhullError:
        return 0.0
    # Facet equations are n·x + b ≤ 0 inside, |n| = 1, so −b is the origin's distance to
    # each facet plane; all positive ⇔ origin strictly inside.
    distances = -hull.equations[:, -1]
    epsilon = float(distances.min())
    return epsilon if epsilon > _EPSILON_TOLERANCE else 0.0


def wrench_index(epsilons: Sequence[float]) -> float:
    """Wrench index W: mean Ferrari–Canny ε over the held trials (docs/concepts.md).

    Parameters
    ----------
    epsilons : sequence of float
        :func:`ferrari_canny_epsilon` of each held trial's final contacts (0 for a trial
        without contacts). The evaluator computes them in the workers, next to the
        simulation, because the 6-D hull is the costliest part of scoring a trial.

    Returns
    -------
    float
        W in [0, 1]; no held trials gives 0. ε can exceed 1 only with very large μ; W is
        capped at 1 to stay an index.
    """
    if len(epsilons) == 0:
        return 0.0
    return min(1.0, float(np.mean(epsilons)))


# --------------------------------------------------------------------------------------
# Stress T, volume V, compactness K: geometry indices
# --------------------------------------------------------------------------------------


def cantilever_max_stress(
    z: np.ndarray,
    thicknesses: np.ndarray,
    width: float,
    force: float,
    z_load: float,
    z_root: float,
) -> float:
    """Largest bending stress of a finger as an Euler–Bernoulli cantilever (docs/concepts.md).

    Parameters
    ----------
    z : (n,) float, m
        Positions of the sampled cross-sections along the finger length.
    thicknesses : (n,) float, m
        Bending depth h of the finger along x (closing direction) at each section, the
        slot's depth already subtracted.
    width : float, m
        Finger width B along y (the slot runs across all of it).
    force : float, N
        Grip force, applied along x at `z_load` (its sign does not matter).
    z_root : float, m
        Where the finger is clamped to the gripper jaw.
    z_load : float, m
        Where the grip force acts (the contact).

    Returns
    -------
    float, Pa
        max over the sections between root and load (inclusive) of
        σ = M c / I = 6 F |z_load − z| / (B h²), with M = F |z_load − z|, I = B h³/12 and
        c = h/2. Sections beyond the load carry no moment and are ignored; a section of
        zero thickness within the span means the finger is cut through: inf.

    Notes
    -----
    The maximum is taken over the given sections only, so sample the profile where it
    changes: at the root and at both edges of every slot wall.
    """
    z = np.asarray(z, dtype=float)
    thicknesses = np.asarray(thicknesses, dtype=float)
    if z.ndim != 1 or thicknesses.shape != z.shape:
        raise ValueError(
            "z and thicknesses must be (n,) arrays of the same length. "
            f"Got shapes {z.shape} and {thicknesses.shape} instead."
        )
    if width <= 0:
        raise ValueError(f"The 'width' parameter must be > 0 m. Got {width} instead.")
    if np.any(thicknesses < 0):
        raise ValueError(f"thicknesses must be >= 0 m. Got minimum {thicknesses.min()} instead.")
    low, high = sorted((z_root, z_load))
    is_in_span = (z >= low) & (z <= high)
    if not is_in_span.any():
        raise ValueError(
            f"cantilever_max_stress needs at least one section between z_root={z_root} m "
            f"and z_load={z_load} m. Got sections in [{z.min()}, {z.max()}] m instead."
        )
    arms = np.abs(z_load - z[is_in_span])
    depths = thicknesses[is_in_span]
    if np.any(depths == 0):
        return math.inf
    return float(np.max(6.0 * abs(force) * arms / (width * depths**2)))


def stress_index(sigma_max: float, sigma_limit: float = 25e6) -> float:
    """Stress index T = max(0, 1 − σmax/σlimit) (docs/concepts.md).

    Parameters
    ----------
    sigma_max : float, Pa
        Largest bending stress in the fingers (see `cantilever_max_stress`); may be inf.
    sigma_limit : float, Pa
        Allowed stress of the finger material (default 25 MPa).

    Returns
    -------
    float
        T in [0, 1].
    """
    if sigma_limit <= 0:
        raise ValueError(f"The 'sigma_limit' parameter must be > 0 Pa. Got {sigma_limit} instead.")
    if sigma_max < 0:
        raise ValueError(f"The 'sigma_max' parameter must be >= 0 Pa. Got {sigma_max} instead.")
    return max(0.0, 1.0 - sigma_max / sigma_limit)


def volume_index(volume: float, volume_limit: float = 200e-6) -> float:
    """Volume index V = max(0, 1 − V/Vlimit) (docs/concepts.md).

    Parameters
    ----------
    volume : float, m³
        Volume of both fingers (all printed parts) together.
    volume_limit : float, m³
        Volume at which the index reaches 0 (default 200 cm³).

    Returns
    -------
    float
        V in [0, 1].
    """
    if volume_limit <= 0:
        raise ValueError(
            f"The 'volume_limit' parameter must be > 0 m^3. Got {volume_limit} instead."
        )
    if volume < 0:
        raise ValueError(f"The 'volume' parameter must be >= 0 m^3. Got {volume} instead.")
    return max(0.0, 1.0 - volume / volume_limit)


def compactness_index(B: float, t: float, B_star: float, t_star: float) -> float:
    """Compactness index K = (B*² + t*²)/(B² + t²), clipped to [0, 1] (SMS paper §3.3).

    Relative to stage 1's most compact feasible design (B*, t*): 1 there (and for any
    design at least as compact), smaller for bulkier fingers, and independent of the
    bounds of the design space.

    Parameters
    ----------
    B : float, m
        Finger width.
    t : float, m
        Immersion depth of the part in the finger.
    B_star, t_star : float, m
        Stage 1's selection.

    Returns
    -------
    float
        K in [0, 1].
    """
    reference = B_star**2 + t_star**2
    if reference <= 0:
        raise ValueError(
            f"compactness_index needs B_star**2 + t_star**2 > 0. Got B_star={B_star} m, "
            f"t_star={t_star} m instead."
        )
    size = B**2 + t**2
    return 1.0 if size <= reference else reference / size


# --------------------------------------------------------------------------------------
# Objective f
# --------------------------------------------------------------------------------------


def objective(indices: Mapping[str, float], weights: Mapping[str, float]) -> float:
    """Weighted geometric mean f = (∏ qi^wi)^(1/Σwi) of the quality indices.

    Cutout paper eq. 2 (the paper prints "qi wi"; the exponent is meant, docs/concepts.md).

    Parameters
    ----------
    indices : mapping of str to float
        Index values by name (e.g. `INDEX_NAMES`), each in [0, 1]. Indices whose weight
        is 0 or absent may be missing.
    weights : mapping of str to float
        Weight of each index, ≥ 0 and not all 0 (e.g. `DEFAULT_WEIGHTS`).

    Returns
    -------
    float
        f in [0, 1]. Any index with weight > 0 that is 0 makes f = 0 — intended: a design
        that breaks (T) or fails every grasp is infeasible, however good the rest.
    """
    bad_weights = {name: w for name, w in weights.items() if not w >= 0}  # catches NaN
    if bad_weights:
        raise ValueError(f"The weights of objective must all be >= 0. Got {bad_weights} instead.")
    active = {name: float(w) for name, w in weights.items() if w > 0}
    if not active:
        raise ValueError(
            f"The weights of objective must not all be 0. Got {dict(weights)} instead."
        )
    missing = sorted(set(active) - set(indices))
    if missing:
        raise ValueError(
            f"objective has weights > 0 for indices {missing} that are not in 'indices' "
            f"(got {sorted(indices)})."
        )
    out_of_range = {
        name: q
        for name, q in indices.items()
        if not 0.0 <= q <= 1.0  # catches NaN
    }
    if out_of_range:
        raise ValueError(
            f"The indices of objective must each be in [0, 1]. Got {out_of_range} instead."
        )
    if any(indices[name] == 0.0 for name in active):
        return 0.0
    # Sum of logs rather than a product of powers: no underflow with many small indices.
    log_sum = sum(w * math.log(indices[name]) for name, w in active.items())
    return math.exp(log_sum / sum(active.values()))


# --------------------------------------------------------------------------------------
# Why f = 0
# --------------------------------------------------------------------------------------

#: What a zero index means and what an engineer can change, by index. ``{...}`` fields
#: are filled from the raw quantities of :func:`zero_index_reasons`.
ZERO_REASONS: dict[str, str] = {
    "S": "no perturbed trial was held ({outcomes}); raise gripper.max_force, check the "
    "grasp pose, or watch a trial: gripopt replay TASK --trial 1",
    "C": "no sampled approach pose ended in success; check the grasp pose and the "
    "alignment tolerances (evaluation.position_tolerance, angle_tolerance)",
    "A": "the held grasps end no better aligned than the perturbation they started from "
    "(or fewer than two were held); a slot or cutout that guides the part raises it",
    "W": "no held trial's contacts are in force closure (ε = 0 for every one); more "
    "contacts (a slot) or objective.wrench_model: soft_finger raise it",
    "R": "no trial of the robustness set (perturbation × uncertainty.robustness_scale) was held",
    "T": "bending stress {stress} ≥ finger.material.stress_limit {stress_limit}; thicken "
    "the fingers (gripper.finger_thickness), shorten them or lower gripper.max_force",
    "V": "finger volume {volume} (both fingers) ≥ objective.volume_limit {volume_limit}; "
    "raise the limit or shorten or narrow the fingers",
    "K": "the design is far bulkier than stage 1's most compact feasible one",
}


def zero_index_reasons(
    indices: Mapping[str, float], weights: Mapping[str, float], quantities: Mapping[str, str]
) -> tuple[str, ...]:
    """One sentence for each weighted index that is 0 (and so makes f = 0).

    Parameters
    ----------
    indices : mapping of str to float
        Index values by name.
    weights : mapping of str to float
        Their weights; indices of weight 0 never zero f and are not explained.
    quantities : mapping of str to str
        The raw quantities the sentences quote, already formatted with units:
        ``outcomes``, ``stress``, ``stress_limit``, ``volume``, ``volume_limit``.

    Returns
    -------
    tuple of str
        ``"V = 0: finger volume 246 cm³ (both fingers) ≥ objective.volume_limit
        200 cm³; ..."``, in the order S C A W R T V K; empty when f > 0.
    """
    return tuple(
        f"{name} = 0: " + ZERO_REASONS[name].format_map(dict(quantities))
        for name in INDEX_NAMES
        if weights.get(name, 0) > 0 and indices.get(name) == 0
    )
