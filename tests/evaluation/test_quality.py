"""Tests of gripopt.evaluation.quality against hand-worked values (docs/concepts.md)."""

import math

import numpy as np
import pytest
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

from gripopt.common.friction import contact_wrenches
from gripopt.evaluation.quality import (
    DEFAULT_WEIGHTS,
    INDEX_NAMES,
    alignment_index,
    cantilever_max_stress,
    compactness_index,
    count_distinct_poses,
    coverage_index,
    expected_sigma,
    ferrari_canny_epsilon,
    objective,
    robustness_index,
    stress_index,
    success_index,
    volume_index,
    wilson_interval,
    wrench_index,
)

# --------------------------------------------------------------------------------------
# S, R
# --------------------------------------------------------------------------------------


def test_wilson_interval_8_of_10():
    # p̂ = 0.8, z² = 3.8415: centre = (0.8 + 0.19207)/1.38415 = 0.71674,
    # half = 1.95996/1.38415·√(0.016 + 0.0096037) = 0.22658.
    low, high = wilson_interval(8, 10)
    assert low == pytest.approx(0.4902, abs=5e-5)
    assert high == pytest.approx(0.9433, abs=5e-5)


def test_wilson_interval_edges():
    assert wilson_interval(0, 0) == (0.0, 1.0)
    low, high = wilson_interval(0, 10)
    assert low == 0.0
    # At p̂ = 0 the upper bound is z²/(n + z²).
    assert high == pytest.approx(3.841459 / 13.841459, rel=1e-6)
    low, high = wilson_interval(10, 10)
    assert high == 1.0
    assert low == pytest.approx(10 / 13.841459, rel=1e-6)
    with pytest.raises(ValueError, match="n_success"):
        wilson_interval(11, 10)


def test_success_index_counts_and_fractions():
    statuses = (
        ["success"] * 5 + ["misaligned"] * 3 + ["failure"] + ["interference"] + ["invalid"] * 2
    )
    summary = success_index(statuses)
    # V = 12 − 2 invalid = 10, H = 5 + 3 = 8.
    assert (summary.n_valid, summary.n_held, summary.n_invalid) == (10, 8, 2)
    fractions = (
        summary.S,
        summary.success_fraction,
        summary.misaligned_fraction,
        summary.failure_fraction,
        summary.interference_fraction,
    )
    assert fractions == pytest.approx((0.8, 0.5, 0.3, 0.1, 0.1))
    assert summary.S_interval == pytest.approx((0.4902, 0.9433), abs=5e-5)


def test_success_index_without_valid_trials():
    summary = success_index(["invalid", "invalid"])
    assert (summary.S, summary.success_fraction) == (0.0, 0.0)
    assert summary.S_interval == (0.0, 1.0)
    assert success_index([]).n_valid == 0


def test_success_index_rejects_unknown_status():
    with pytest.raises(ValueError, match="'sucess'"):
        success_index(["success", "sucess"])


def test_robustness_index_is_held_fraction_of_valid():
    assert robustness_index(["success", "failure", "misaligned", "invalid"]) == pytest.approx(2 / 3)


# --------------------------------------------------------------------------------------
# C
# --------------------------------------------------------------------------------------


def _pose(position_mm, rotvec_deg):
    return np.r_[np.asarray(position_mm) * 1e-3, np.radians(rotvec_deg)]


def test_coverage_with_known_duplicates():
    poses = np.array(
        [
            # cluster 1: within 0.3 mm and 5° of each other
            _pose([0, 0, 0], [0, 0, 0]),
            _pose([0.3, 0, 0], [0, 0, 5]),
            _pose([0, 0.2, 0], [3, 0, 0]),
            # cluster 2: same place as cluster 1, turned 30° — distinct by angle only
            _pose([0, 0, 0], [0, 0, 30]),
            _pose([0.1, 0, 0], [0, 0, 32]),
            # cluster 3: 5 mm away — distinct by position only
            _pose([5, 0, 0], [0, 0, 0]),
        ]
    )
    assert count_distinct_poses(poses, 1e-3, math.radians(15)) == 3
    is_success = np.array([False, True, False, False, False, True])
    assert coverage_index(poses, is_success) == pytest.approx(2 / 3)
    # Order of the trials does not matter.
    order = np.random.default_rng(0).permutation(len(poses))
    assert coverage_index(poses[order], is_success[order]) == pytest.approx(2 / 3)
    # Tighter radii split cluster 1 (0.3 mm and 5° apart) into 3 poses.
    assert count_distinct_poses(poses, 0.1e-3, math.radians(1)) == 6


def test_coverage_merges_across_the_rotation_vector_seam():
    # ±179° about z are 2° apart, though their rotation vectors are 358° apart.
    poses = np.array([_pose([0, 0, 0], [0, 0, 179]), _pose([0, 0, 0], [0, 0, -179])])
    assert count_distinct_poses(poses, 1e-3, math.radians(15)) == 1


def test_coverage_edge_cases():
    assert coverage_index(np.zeros((0, 6)), np.zeros(0, dtype=bool)) == 0.0
    poses = np.array([_pose([0, 0, 0], [0, 0, 0]), _pose([3, 0, 0], [0, 0, 0])])
    assert coverage_index(poses, np.array([True, True])) == 1.0
    assert coverage_index(poses, np.array([False, False])) == 0.0
    with pytest.raises(ValueError, match="is_success"):
        coverage_index(poses, np.array([True]))


# --------------------------------------------------------------------------------------
# A
# --------------------------------------------------------------------------------------

ALL_AXES = np.ones(6, dtype=bool)


def test_expected_sigma():
    bounds = np.array([1e-3, 2e-3, 0, 0.1, 0, 0])
    assert expected_sigma(bounds, "uniform") == pytest.approx(bounds / math.sqrt(3))
    assert expected_sigma(bounds, "gaussian") == pytest.approx(bounds)
    with pytest.raises(ValueError, match="'distribution'"):
        expected_sigma(bounds, "sobol")


def test_alignment_is_one_when_every_final_pose_is_equal():
    final_poses = np.tile([0.001, -0.002, 0.0, *Rotation.from_euler("z", 0.3).as_quat()], (20, 1))
    sigmas = expected_sigma(np.array([1e-3] * 3 + [0.05] * 3), "uniform")
    assert alignment_index(final_poses, ALL_AXES, sigmas) == pytest.approx(1.0)


def test_alignment_is_near_zero_when_output_spread_equals_input():
    rng = np.random.default_rng(42)
    bounds = np.array([1e-3, 2e-3, 1e-3, 0.05, 0.05, 0.08])
    perturbations = rng.uniform(-bounds, bounds, size=(400, 6))
    # The final pose is the perturbed pose itself: the fingers corrected nothing.
    final_poses = np.hstack(
        [perturbations[:, :3], Rotation.from_rotvec(perturbations[:, 3:]).as_quat()]
    )
    A = alignment_index(final_poses, ALL_AXES, expected_sigma(bounds, "uniform"))
    assert A < 0.1


def test_alignment_hand_worked_half():
    # Only y perturbed, uniform ±a: σexp = a/√3. Final y = {−a/4, −a/4, a/4, a/4}:
    # sample std (ddof 1) = √(4·a²/16 / 3) = a/(2√3), so σp/σexp = ½ and A = ½.
    a = 2e-3
    final_poses = np.zeros((4, 7))
    final_poses[:, 6] = 1.0
    final_poses[:, 1] = [-a / 4, -a / 4, a / 4, a / 4]
    is_perturbed = np.array([False, True, False, False, False, False])
    sigmas = expected_sigma(np.array([0, a, 0, 0, 0, 0]), "uniform")
    assert alignment_index(final_poses, is_perturbed, sigmas) == pytest.approx(0.5)


def test_alignment_rotation_only_ignores_position_spread():
    rng = np.random.default_rng(1)
    final_poses = np.zeros((10, 7))
    final_poses[:, :3] = rng.normal(0, 0.01, size=(10, 3))  # large, but x, y, z unperturbed
    final_poses[:, 3:] = Rotation.from_euler("x", 0.2).as_quat()
    is_perturbed = np.array([False, False, False, True, True, True])
    sigmas = np.array([0, 0, 0, 0.05, 0.05, 0.05])
    assert alignment_index(final_poses, is_perturbed, sigmas) == pytest.approx(1.0)
    # Rotations ±β about z, 5 each: relative to the (identity) mean the rotation vectors
    # are ±β ẑ, std (ddof 1) β√(10/9) along z, 0 along x, y; σa = β√(10/9)/3 = 0.010541
    # for β = 0.03, and with σexp = 0.05: A = 1 − 0.21082 = 0.78918.
    beta = 0.03
    final_poses[:, 3:] = Rotation.from_euler("z", np.array([beta, -beta] * 5)[:, None]).as_quat()
    assert alignment_index(final_poses, is_perturbed, sigmas) == pytest.approx(0.78918, abs=1e-5)


def test_alignment_needs_two_held_trials_and_a_perturbed_axis():
    sigmas = np.full(6, 1e-3)
    one_pose = np.array([[0, 0, 0, 0, 0, 0, 1.0]])
    assert alignment_index(one_pose, ALL_AXES, sigmas) == 0.0
    assert alignment_index(np.zeros((0, 7)), ALL_AXES, sigmas) == 0.0
    with pytest.raises(ValueError, match="perturbed axis"):
        alignment_index(np.tile(one_pose, (3, 1)), np.zeros(6, dtype=bool), sigmas)


# --------------------------------------------------------------------------------------
# W
# --------------------------------------------------------------------------------------


def _cube_face_contacts(a, c):
    """4 contacts per face of a cube of half-size a, offset ±c along the in-face axes."""
    points, normals = [], []
    for axis in range(3):
        for side in (-1, 1):
            for other in (i for i in range(3) if i != axis):
                for offset in (-c, c):
                    point = np.zeros(3)
                    point[axis] = side * a
                    point[other] = offset
                    normal = np.zeros(3)
                    normal[axis] = -side
                    points.append(point)
                    normals.append(normal)
    return np.array(points), np.array(normals)


def _pinch_contacts(a, c):
    """Two square finger patches on the ±x faces of a box: corners at (∓a, ±c, ±c)."""
    corners = [(y, z) for y in (-c, c) for z in (-c, c)]
    points = np.array([[-a, y, z] for y, z in corners] + [[a, y, z] for y, z in corners])
    normals = np.array([[1.0, 0, 0]] * 4 + [[-1.0, 0, 0]] * 4)
    return points, normals


def test_epsilon_frictionless_cube_hand_worked():
    # The 24 wrenches are {±e_fi ± k e_τj : i ≠ j}, k = c/r. Their support function is
    # h(u) = max_{i≠j} |u_fi| + k|u_τj|, smallest (k ≤ 1) along u = (0, 0, 0, 1, 1, 1)/√3:
    # ε = k/√3.
    a, c, r = 0.01, 0.004, 0.02
    points, normals = _cube_face_contacts(a, c)
    assert ferrari_canny_epsilon(points, normals, 0.0, r) == pytest.approx((c / r) / math.sqrt(3))


def test_epsilon_pinch_with_friction_hand_worked():
    # Weakest direction: torsion about the grip axis x, resisted only by friction at the
    # patch corners. Torque_x of an edge at (∓a, ±c, ±c) is c·μ(±cos θ ± sin θ), largest
    # √2·μ·c at the 45° edge, so ε = √2 μ c / r.
    a, c, mu = 0.01, 0.004, 0.5
    r = math.sqrt(3) * a
    points, normals = _pinch_contacts(a, c)
    epsilon = ferrari_canny_epsilon(points, normals, mu, r)
    assert epsilon == pytest.approx(math.sqrt(2) * mu * c / r)
    # Same grasp, scaled ×10 with its object: ε is scale-free.
    assert ferrari_canny_epsilon(10 * points, normals, mu, 10 * r) == pytest.approx(epsilon)
    # Contact order does not matter.
    assert ferrari_canny_epsilon(points[::-1], normals[::-1], mu, r) == pytest.approx(epsilon)
    # Frictionless, the same pinch cannot resist any tangential force.
    assert ferrari_canny_epsilon(points, normals, 0.0, r) == 0.0


def test_epsilon_ball_lies_inside_the_wrench_hull():
    # Independent check by linear programming: ε·u is a convex combination of the edge
    # wrenches for any unit direction u.
    points = np.array([[0.01, 0, 0], [-0.005, 0.0087, 0], [-0.005, -0.0087, 0.002]])
    normals = -points / np.linalg.norm(points, axis=1, keepdims=True)
    mu, r = 0.6, 0.012
    epsilon = ferrari_canny_epsilon(points, normals, mu, r)
    assert epsilon > 0
    wrenches = contact_wrenches(points, normals, mu, r)
    rng = np.random.default_rng(3)
    for u in rng.normal(size=(20, 6)):
        target = (1 - 1e-6) * epsilon * u / np.linalg.norm(u)
        result = linprog(
            np.zeros(len(wrenches)),
            A_eq=np.vstack([wrenches.T, np.ones(len(wrenches))]),
            b_eq=np.r_[target, 1.0],
            bounds=(0, None),
        )
        assert result.status == 0


def test_epsilon_frictionless_is_rotation_invariant():
    points, normals = _cube_face_contacts(0.01, 0.003)
    rotation = Rotation.from_rotvec([0.3, -0.7, 1.1])
    epsilon = ferrari_canny_epsilon(points, normals, 0.0, 0.02)
    rotated = ferrari_canny_epsilon(rotation.apply(points), rotation.apply(normals), 0.0, 0.02)
    assert rotated == pytest.approx(epsilon)


def test_epsilon_zero_without_force_closure():
    r, mu = 0.01, 0.5
    # One contact.
    assert ferrari_canny_epsilon([[-r, 0, 0]], [[1, 0, 0]], mu, r) == 0.0
    # Two antipodal point contacts: no torque about the x axis through them (hard
    # fingers), the wrenches span only 5-D.
    antipodal = ferrari_canny_epsilon([[-r, 0, 0], [r, 0, 0]], [[1, 0, 0], [-1, 0, 0]], mu, r)
    assert antipodal == 0.0
    # Two contacts on the same side: every force pushes +x, origin outside the hull.
    same_side = ferrari_canny_epsilon(
        [[-r, 0.003, 0], [-r, -0.003, 0.002]], [[1, 0, 0], [1, 0, 0]], mu, r
    )
    assert same_side == 0.0
    # No contacts.
    assert ferrari_canny_epsilon(np.zeros((0, 3)), np.zeros((0, 3)), mu, r) == 0.0


def test_soft_finger_epsilon_of_two_antipodal_contacts_on_a_sphere_hand_worked():
    # Contacts at ±r x, normals into the ball, torsional friction γ about each normal.
    # The generators are the 8 cone edges and the two pure torsions ±γ n per contact.
    # For a unit direction u with no x-force component the support function is
    # h(u) = max(μ' s, |u_τx| γ/r), s = |(u_fy, u_fz, u_τy, u_τz)|, where μ' = μ cos(π/8)
    # is the 8-edge cone's inscribed friction (the edges miss the directions between
    # them); an x-force component only adds |u_fx|. The minimum over s² + u_τx² = 1 is
    # where μ' s = u_τx γ/r:  ε = μ' g / √(μ'² + g²),  g = γ/r.
    r, mu, patch = 0.01, 0.5, 1e-3
    gamma = 2 / 3 * mu * patch
    points, normals = [[r, 0, 0], [-r, 0, 0]], [[-1, 0, 0], [1, 0, 0]]
    mu_inscribed, g = mu * math.cos(math.pi / 8), gamma / r
    expected = mu_inscribed * g / math.sqrt(mu_inscribed**2 + g**2)
    soft = ferrari_canny_epsilon(points, normals, mu, r, torsional_friction=gamma)
    assert soft == pytest.approx(expected, rel=1e-9)
    assert soft == pytest.approx(0.033247, rel=1e-4)
    # The point-contact model keeps its ε = 0 for the same grasp.
    assert ferrari_canny_epsilon(points, normals, mu, r) == 0.0
    # A larger patch resists more: ε grows towards μ' as γ/r grows.
    larger = ferrari_canny_epsilon(points, normals, mu, r, torsional_friction=10 * gamma)
    assert soft < larger < mu_inscribed


def test_soft_finger_adds_two_torsion_wrenches_per_contact():
    points, normals = _pinch_contacts(0.01, 0.004)
    point_model = contact_wrenches(points, normals, 0.5, 0.02)
    soft = contact_wrenches(points, normals, 0.5, 0.02, torsional_friction=1e-4)
    assert soft.shape == (len(point_model) + 2 * len(points), 6)
    np.testing.assert_array_equal(soft[: len(point_model)], point_model)
    torsions = soft[len(point_model) :]
    # Unit normal force; the extra moment about the normal is ±γ / r.
    np.testing.assert_allclose(torsions[:, :3], np.vstack([normals, normals]))
    extra = torsions[:, 3:] - np.vstack([np.cross(points, normals)] * 2) / 0.02
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", extra, np.vstack([normals] * 2)),
        np.r_[[1e-4 / 0.02] * 8, [-1e-4 / 0.02] * 8],
    )
    with pytest.raises(ValueError, match="torsional_friction"):
        ferrari_canny_epsilon(points, normals, 0.5, 0.02, torsional_friction=-1.0)


def test_wrench_index_averages_held_trials():
    a, c, mu = 0.01, 0.004, 0.5
    r = math.sqrt(3) * a
    pinch = _pinch_contacts(a, c)
    no_contacts = (np.zeros((0, 3)), np.zeros((0, 3)))
    expected = math.sqrt(2) * mu * c / r / 2
    epsilons = [ferrari_canny_epsilon(*contacts, mu, r) for contacts in (pinch, no_contacts)]
    assert wrench_index(epsilons) == pytest.approx(expected)
    assert wrench_index([]) == 0.0
    assert wrench_index([3.0, 1.0]) == 1.0  # capped


# --------------------------------------------------------------------------------------
# T, V, K
# --------------------------------------------------------------------------------------

L_LOAD, B, H, F = 0.075, 0.025, 0.02, 50.0


def test_stress_plain_block_matches_textbook():
    z = np.linspace(0, 0.1, 101)
    sigma = cantilever_max_stress(z, np.full_like(z, H), B, F, z_load=L_LOAD, z_root=0.0)
    # σ = 6FL/(Bh²) = 6·50·0.075/(0.025·0.02²) = 2.25 MPa at the root.
    assert sigma == pytest.approx(6 * F * L_LOAD / (B * H**2))
    assert sigma == pytest.approx(2.25e6)
    assert stress_index(sigma) == pytest.approx(1 - 2.25 / 25)


def test_stress_slotted_block_is_governed_by_the_slot():
    # A 15 mm deep slot over z ∈ [70, 74] mm leaves h = 5 mm, 5 mm from the load:
    # σ = 6·50·0.005/(0.025·0.005²) = 2.4 MPa > 2.25 MPa at the root.
    z = np.linspace(0, 0.1, 1001)
    thicknesses = np.where((z >= 0.070 - 1e-12) & (z <= 0.074 + 1e-12), H - 0.015, H)
    sigma = cantilever_max_stress(z, thicknesses, B, F, z_load=L_LOAD, z_root=0.0)
    assert sigma == pytest.approx(6 * F * (L_LOAD - 0.070) / (B * (H - 0.015) ** 2))
    assert sigma == pytest.approx(2.4e6)


def test_stress_ignores_sections_beyond_the_load():
    z = np.linspace(0, 0.1, 101)
    thicknesses = np.where(z > L_LOAD + 1e-9, 1e-4, H)  # a thin tip past the contact
    sigma = cantilever_max_stress(z, thicknesses, B, F, z_load=L_LOAD, z_root=0.0)
    assert sigma == pytest.approx(2.25e6)
    cut_through = np.where(np.isclose(z, 0.05), 0.0, H)
    assert cantilever_max_stress(z, cut_through, B, F, L_LOAD, 0.0) == math.inf
    assert stress_index(math.inf) == 0.0
    assert stress_index(30e6) == 0.0


def test_volume_index_of_two_slotted_fingers():
    # Box 100 × 25 × 20 mm minus the magnet's optimal slot (d 1, w 2.4, α1 90°, α2 110°)
    # across the 25 mm width: trapezoid 1·(2.4 + 4.828148)/2 = 3.614074 mm².
    length, d, w = 0.1, 1e-3, 2.4e-3
    opening = w + d * math.tan(math.radians(45)) + d * math.tan(math.radians(55))
    finger = length * B * H - B * d * (w + opening) / 2
    assert 2 * finger == pytest.approx(1e-4 - 1.807037e-7, rel=1e-6)
    assert volume_index(2 * finger) == pytest.approx(0.5 + 9.035185e-4, rel=1e-6)
    assert volume_index(300e-6) == 0.0


def test_compactness_index_is_relative_to_stage_1s_selection():
    # K = (B*² + t*²)/(B² + t²): (0.01² + 0.004²)/(0.02² + 0.008²) = 1.16e-4/4.64e-4 = 0.25
    assert compactness_index(0.02, 0.008, 0.01, 0.004) == pytest.approx(0.25)
    # 1 at (B*, t*) and for anything at least as compact; < 1 for every bulkier design
    assert compactness_index(0.01, 0.004, 0.01, 0.004) == 1.0
    assert compactness_index(0.009, 0.004, 0.01, 0.004) == 1.0
    assert compactness_index(0.0101, 0.004, 0.01, 0.004) < 1.0
    # independent of any bound: only the selection enters
    with pytest.raises(ValueError, match="B_star"):
        compactness_index(0.02, 0.008, 0.0, 0.0)


# --------------------------------------------------------------------------------------
# f
# --------------------------------------------------------------------------------------

INDICES = {"S": 0.9, "C": 0.3, "A": 0.5, "W": 0.2, "R": 0.0, "T": 0.8, "V": 0.6, "K": 0.0}


def test_default_weights_are_table_2():
    assert tuple(DEFAULT_WEIGHTS) == INDEX_NAMES
    assert sum(DEFAULT_WEIGHTS.values()) == pytest.approx(1.22)


def test_objective_with_table_2_weights():
    # ln f = (0.1 ln 0.9 + ln 0.5 + 0.1 ln 0.2 + 0.01 ln 0.8 + 0.01 ln 0.6)/1.22
    #      = (−0.010536 − 0.693147 − 0.160944 − 0.002231 − 0.005108)/1.22 = −0.714727,
    # f = 0.48933. C, R, K weigh 0, so R = K = 0 do not zero f.
    assert objective(INDICES, DEFAULT_WEIGHTS) == pytest.approx(0.48933, abs=1e-5)


def test_objective_is_geometric_mean():
    assert objective({"A": 0.25, "S": 1.0}, {"A": 1, "S": 1}) == pytest.approx(0.5)
    assert objective(dict.fromkeys("SAW", 0.7), {"S": 0.1, "A": 1, "W": 3}) == pytest.approx(0.7)


def test_objective_is_zero_when_a_weighted_index_is_zero():
    assert objective({**INDICES, "T": 0.0}, DEFAULT_WEIGHTS) == 0.0


def test_objective_rejects_bad_weights_and_indices():
    with pytest.raises(ValueError, match="'A': -1"):
        objective(INDICES, {**DEFAULT_WEIGHTS, "A": -1})
    with pytest.raises(ValueError, match="not all be 0"):
        objective(INDICES, dict.fromkeys(INDEX_NAMES, 0.0))
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        objective({**INDICES, "A": 1.2}, DEFAULT_WEIGHTS)
    with pytest.raises(ValueError, match="'W'"):
        objective({"A": 0.5}, {"A": 1, "W": 0.1})
