"""Finger families (docs/concepts.md) and their validation (docs/concepts.md, geometry)."""

from __future__ import annotations

import itertools
import math

import manifold3d
import numpy as np
import pytest
import trimesh

from gripopt.geometry.exchange import load_mesh, write_stl_atomic
from gripopt.geometry.finger import (
    TOLERANCE,
    FingerGeometry,
    cutout_finger,
    cutout_section,
    flat_finger,
    slot_opening,
)
from gripopt.geometry.mesh import to_manifold
from gripopt.geometry.urdf import gripper_urdf

MM = 1e-3
DEG = math.pi / 180.0
LENGTH, WIDTH, THICKNESS, TCP_OFFSET = 0.1, 0.025, 0.02, 0.075
Z_BASE, Z_TIP = -TCP_OFFSET, LENGTH - TCP_OFFSET

DEPTHS = [0.0, 1 * MM, 5 * MM, 10 * MM]
WIDTHS = [0.0, 2.4 * MM, 10 * MM]
ANGLES = [0.0, 90 * DEG, 110 * DEG, 179.9 * DEG, 180 * DEG]
GRID = [
    (d, w, a1, a2)
    for d, w in itertools.product(DEPTHS, WIDTHS)
    for a1, a2 in itertools.product(ANGLES, ANGLES)
]


def slot_depth(z, d, w, alpha1, alpha2, c=0.0):
    """Depth of the slot at z, written from the convention, independent of the module."""
    z = np.asarray(z, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        cot1 = 1.0 / np.tan(alpha1 / 2)
        cot2 = 1.0 / np.tan(alpha2 / 2)
        below = np.maximum(c - w / 2 - z, 0.0)
        above = np.maximum(z - c - w / 2, 0.0)
        depth = d - np.where(below > 0, below * cot1, 0.0) - np.where(above > 0, above * cot2, 0.0)
    return np.clip(depth, 0.0, d)


def analytic_volume(d, w, alpha1, alpha2, c=0.0, z_base=Z_BASE, z_tip=Z_TIP, width=WIDTH):
    """Block minus the clipped trapezoidal prism; the depth is linear between the
    slot corners, so the midpoint rule on those intervals integrates it exactly."""
    if d == 0:
        return (z_tip - z_base) * width * THICKNESS
    with np.errstate(over="ignore"):
        corners = [
            c - w / 2 - d * np.tan(alpha1 / 2),
            c - w / 2,
            c + w / 2,
            c + w / 2 + d * np.tan(alpha2 / 2),
        ]
    breaks = np.unique(np.clip([z_base, z_tip, *corners], z_base, z_tip))
    mids = 0.5 * (breaks[1:] + breaks[:-1])
    removed_area = float(np.sum(np.diff(breaks) * slot_depth(mids, d, w, alpha1, alpha2, c)))
    return ((z_tip - z_base) * THICKNESS - removed_area) * width


def assert_solid(mesh: trimesh.Trimesh) -> None:
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.is_volume
    assert mesh.volume > 0
    # Clean: no duplicate vertices, no zero-area triangles.
    assert len(np.unique(mesh.vertices, axis=0)) == len(mesh.vertices)
    assert mesh.area_faces.min() > 0


def piece_own_volume(piece: np.ndarray, width: float) -> float:
    """Volume of a piece from its own prism structure: the first half of its vertices
    is the x–z polygon on y = -B/2 (shoelace area × B)."""
    polygon = piece[: len(piece) // 2][:, [0, 2]]
    x, z = polygon.T
    area = 0.5 * (np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))
    return abs(area) * width


def assert_pieces_fill(geometry: FingerGeometry, width: float = WIDTH) -> None:
    """Pieces are convex, interiors disjoint, and their union is the finger."""
    hulls = [trimesh.convex.convex_hull(piece) for piece in geometry.pieces]
    hull_volumes = np.array([hull.volume for hull in hulls])
    for piece, hull, volume in zip(geometry.pieces, hulls, hull_volumes, strict=True):
        assert piece.shape[1] == 3
        # Convex: the hull adds nothing, and every listed vertex is a hull corner.
        assert volume == pytest.approx(piece_own_volume(piece, width), rel=1e-9)
        assert len(np.unique(piece, axis=0)) == len(hull.vertices)
    assert hull_volumes.sum() == pytest.approx(geometry.volume, rel=1e-9)
    union = manifold3d.Manifold.batch_boolean(
        [to_manifold(hull) for hull in hulls], manifold3d.OpType.Add
    )
    # Disjoint interiors: the union is as large as the sum of the parts ...
    assert union.volume() == pytest.approx(hull_volumes.sum(), rel=1e-9)
    # ... and it is the finger: nothing of either is outside the other.
    finger = to_manifold(geometry.left)
    scale = geometry.volume
    assert (union - finger).volume() <= 1e-9 * scale
    assert (finger - union).volume() <= 1e-9 * scale


@pytest.mark.parametrize(("d", "w", "alpha1", "alpha2"), GRID)
def test_cutout_grid_is_exact_solid(d, w, alpha1, alpha2):
    geometry = cutout_finger(d, w, alpha1, alpha2)
    expected = analytic_volume(d, w, alpha1, alpha2)
    for mesh in (geometry.left, geometry.right):
        assert_solid(mesh)
        assert mesh.volume == pytest.approx(expected, rel=1e-9)
    assert geometry.volume == pytest.approx(expected, rel=1e-9)
    assert_pieces_fill(geometry)
    # Coplanar faces carry no extra vertices: the mesh has exactly the section's corners.
    assert len(geometry.left.vertices) == 2 * len(cutout_section(d, w, alpha1, alpha2))
    # Right = left rotated by 180° about z, a proper rotation (winding kept).
    np.testing.assert_array_equal(geometry.right.vertices, geometry.left.vertices * [-1, -1, 1])
    np.testing.assert_array_equal(geometry.right.faces, geometry.left.faces)
    # The left finger fills exactly the frame's block [-H, 0] × [-B/2, B/2] × [base, tip].
    np.testing.assert_allclose(
        geometry.left.bounds[:, [1, 2]], [[-WIDTH / 2, Z_BASE], [WIDTH / 2, Z_TIP]], atol=1e-15
    )
    assert geometry.left.bounds[0, 0] == pytest.approx(-THICKNESS, abs=1e-15)


@pytest.mark.parametrize(("d", "w", "alpha1", "alpha2"), GRID)
def test_section_thickness(d, w, alpha1, alpha2):
    geometry = cutout_finger(d, w, alpha1, alpha2)
    z, thickness = geometry.section_z, geometry.section_thickness
    assert z.shape == thickness.shape
    assert np.all(np.diff(z) > 0)
    assert (z[0], z[-1]) == (Z_BASE, Z_TIP)
    if w > 0 or alpha1 > 0 or alpha2 > 0:
        np.testing.assert_allclose(thickness, THICKNESS - slot_depth(z, d, w, alpha1, alpha2))
        assert thickness.min() == pytest.approx(THICKNESS - d, abs=1e-15)
    else:
        # A zero-width slit with vertical walls removes nothing: full thickness, as the mesh.
        np.testing.assert_array_equal(thickness, THICKNESS)


def test_paper_optimum_opening():
    """Cutout paper's magnet optimum: d = 1 mm, w = 2.4 mm, α1 = 90°, α2 = 110°."""
    d, w, alpha1, alpha2 = 1 * MM, 2.4 * MM, 90 * DEG, 110 * DEG
    expected = (2.4 + 1 * math.tan(45 * DEG) + 1 * math.tan(55 * DEG)) * MM
    assert slot_opening(d, w, alpha1, alpha2) == pytest.approx(expected, rel=1e-12)

    geometry = cutout_finger(d, w, alpha1, alpha2)
    mesh = geometry.left
    # The contact face: triangles facing +x on the plane x = 0; the slot is its gap.
    is_face = (mesh.face_normals[:, 0] > 1 - 1e-12) & np.all(
        np.abs(mesh.vertices[mesh.faces][:, :, 0]) < 1e-15, axis=1
    )
    face_z = mesh.vertices[mesh.faces[is_face]][:, :, 2].ravel()
    measured = face_z[face_z > 0].min() - face_z[face_z < 0].max()
    assert measured == pytest.approx(expected, rel=1e-12)

    # The section is the hand-built polygon of the convention.
    z_a, z_b = -w / 2 - d * math.tan(alpha1 / 2), w / 2 + d * math.tan(alpha2 / 2)
    hand_built = [
        [-THICKNESS, Z_BASE],
        [0, Z_BASE],
        [0, z_a],
        [-d, -w / 2],
        [-d, w / 2],
        [0, z_b],
        [0, Z_TIP],
        [-THICKNESS, Z_TIP],
    ]
    np.testing.assert_allclose(cutout_section(d, w, alpha1, alpha2), hand_built, atol=1e-15)
    unclipped_slot = d * w + 0.5 * d**2 * (math.tan(alpha1 / 2) + math.tan(alpha2 / 2))
    assert geometry.volume == pytest.approx(
        (LENGTH * THICKNESS - unclipped_slot) * WIDTH, rel=1e-12
    )
    assert geometry.section_thickness.min() == pytest.approx(THICKNESS - d, abs=1e-15)
    assert len(geometry.pieces) == 3


def test_section_is_counter_clockwise_and_simple():
    polygon = cutout_section(5 * MM, 2.4 * MM, 110 * DEG, 0.0)
    x, z = polygon.T
    area = 0.5 * (np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))
    assert area > 0
    assert len(np.unique(polygon, axis=0)) == len(polygon)


def test_flat_finger_is_box():
    geometry = flat_finger()
    assert geometry.volume == pytest.approx(LENGTH * WIDTH * THICKNESS, rel=1e-12)
    assert geometry.left.volume == pytest.approx(LENGTH * WIDTH * THICKNESS, rel=1e-12)
    assert_solid(geometry.left)
    assert_solid(geometry.right)
    assert len(geometry.pieces) == 1
    assert len(geometry.left.vertices) == 8
    np.testing.assert_array_equal(geometry.section_thickness, THICKNESS)
    assert_pieces_fill(geometry)


def test_flat_finger_other_dimensions():
    geometry = flat_finger(length=0.06, width=0.01, thickness=0.008, tcp_offset=0.05)
    assert geometry.volume == pytest.approx(0.06 * 0.01 * 0.008, rel=1e-12)
    np.testing.assert_allclose(geometry.left.bounds, [[-0.008, -0.005, -0.05], [0, 0.005, 0.01]])


@pytest.mark.parametrize(
    "alpha", [math.pi - 1e-4, math.pi - 1e-6, math.pi - 1e-8, math.pi - 1e-12, math.pi]
)
def test_near_flat_walls_have_no_nan(alpha):
    geometry = cutout_finger(5 * MM, 2 * MM, alpha, alpha)
    assert_solid(geometry.left)
    assert np.isfinite(geometry.left.vertices).all()
    assert np.isfinite(geometry.section_thickness).all()
    # A wall within ~1e-6 rad of flat leaves a sliver thinner than TOLERANCE along the
    # finger, which is dropped: the volume is exact up to those two slivers.
    expected = analytic_volume(5 * MM, 2 * MM, alpha, alpha)
    assert abs(geometry.volume - expected) <= TOLERANCE * LENGTH * WIDTH
    assert geometry.left.volume == pytest.approx(geometry.volume, rel=1e-12)
    assert_pieces_fill(geometry)


@pytest.mark.parametrize("d", [1e-9, 5e-8, 2e-7, 1e-6])
def test_very_shallow_slots_are_valid(d):
    geometry = cutout_finger(d, 1 * MM, 1.0, 1.0)
    assert_solid(geometry.left)
    expected = analytic_volume(d, 1 * MM, 1.0, 1.0)
    assert abs(geometry.volume - expected) <= TOLERANCE * 2 * MM * WIDTH
    assert geometry.left.volume == pytest.approx(geometry.volume, rel=1e-12)
    assert_pieces_fill(geometry)


@pytest.mark.parametrize("cut_position", [Z_BASE, Z_BASE + 2 * MM, 0.02, Z_TIP])
def test_slot_clipped_at_finger_ends(cut_position):
    args = (4 * MM, 3 * MM, 120 * DEG, 60 * DEG)
    geometry = cutout_finger(*args, cut_position=cut_position)
    assert_solid(geometry.left)
    expected = analytic_volume(*args, c=cut_position)
    assert geometry.volume == pytest.approx(expected, rel=1e-9)
    assert geometry.left.volume == pytest.approx(expected, rel=1e-9)
    assert_pieces_fill(geometry)


def test_other_finger_dimensions():
    geometry = cutout_finger(
        2 * MM,
        1 * MM,
        60 * DEG,
        60 * DEG,
        length=0.05,
        width=0.01,
        thickness=0.005,
        tcp_offset=0.03,
        cut_position=0.01,
    )
    assert_solid(geometry.left)
    slot = 2 * MM * 1 * MM + 0.5 * (2 * MM) ** 2 * 2 * math.tan(30 * DEG)
    assert geometry.volume == pytest.approx((0.05 * 0.005 - slot) * 0.01, rel=1e-12)
    assert_pieces_fill(geometry, width=0.01)


def test_slot_opening_limits():
    assert slot_opening(1 * MM, 2 * MM, 0.0, 0.0) == pytest.approx(2 * MM)
    assert slot_opening(1 * MM, 2 * MM, math.pi, 0.0) == math.inf
    assert slot_opening(0.0, 2 * MM, math.pi, math.pi) == 2 * MM


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"d": 0.02}, "'d'"),
        ({"d": 0.03}, "'d'"),
        ({"d": -1e-3}, "'d'"),
        ({"w": -1e-3}, "'w'"),
        ({"alpha1": 3.2}, "'alpha1'"),
        ({"alpha2": float("nan")}, "'alpha2'"),
        ({"cut_position": 0.03}, "'cut_position'"),
        ({"thickness": 0.0}, "'thickness'"),
    ],
)
def test_invalid_parameters_are_named(kwargs, name):
    args = {"d": 1e-3, "w": 1e-3, "alpha1": 1.0, "alpha2": 1.0} | kwargs
    with pytest.raises(ValueError, match=name):
        cutout_finger(**args)


def test_d_equal_thickness_message():
    with pytest.raises(ValueError, match=r"\[0, 0\.02\) m"):
        cutout_finger(0.02, 0.0, 0.0, 0.0)


def test_gripper_urdf_loads_in_pybullet(tmp_path):
    import pybullet  # a core dependency: never skipped

    geometry = cutout_finger(1 * MM, 2.4 * MM, 90 * DEG, 110 * DEG)
    write_stl_atomic(geometry.left, tmp_path / "left.stl")
    write_stl_atomic(geometry.right, tmp_path / "right.stl")
    opening = 0.025
    urdf = gripper_urdf("left.stl", "right.stl", opening=opening, finger_mass=0.04)
    (tmp_path / "gripper.urdf").write_text(urdf)

    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(str(tmp_path / "gripper.urdf"), physicsClientId=client)
        assert pybullet.getNumJoints(body, physicsClientId=client) == 2
        joints = [pybullet.getJointInfo(body, j, physicsClientId=client) for j in range(2)]
        assert [info[2] for info in joints] == [pybullet.JOINT_PRISMATIC] * 2
        assert [(info[8], info[9]) for info in joints] == [(0.0, opening)] * 2
        # Opening moves the left finger to -x and the right one to +x.
        for joint in range(2):
            pybullet.resetJointState(body, joint, opening, physicsClientId=client)
        positions = [
            pybullet.getLinkState(body, j, computeForwardKinematics=1, physicsClientId=client)[4]
            for j in range(2)
        ]
        np.testing.assert_allclose(positions, [[-opening, 0, 0], [opening, 0, 0]], atol=1e-9)
        # The finger collision shape is the mesh, in metres: pybullet's box is the
        # finger's, inflated by its collision margin (a few mm by default).
        low, high = np.array(pybullet.getAABB(body, 0, physicsClientId=client))
        bounds = geometry.left.bounds + [-opening, 0, 0]
        assert np.all(low <= bounds[0]) and np.all(high >= bounds[1])
        assert np.all(bounds[0] - low < 5e-3) and np.all(high - bounds[1] < 5e-3)
    finally:
        pybullet.disconnect(client)


def test_gripper_urdf_inertia_of_right_finger_is_rotated():
    inertia = np.array([[1.0, 0.1, 0.2], [0.1, 2.0, 0.3], [0.2, 0.3, 3.0]]) * 1e-5
    urdf = gripper_urdf(
        "l.stl",
        "r.stl",
        opening=0.01,
        finger_center_of_mass=(-0.01, 0.002, 0.0),
        finger_inertia=inertia,
    )
    assert 'xyz="-0.01 0.002 0"' in urdf
    assert 'xyz="0.01 -0.002 0"' in urdf
    assert 'ixy="1e-06" ixz="-2e-06"' in urdf
    with pytest.raises(ValueError, match="'opening'"):
        gripper_urdf("l.stl", "r.stl", opening=0.0)


@pytest.mark.parametrize(
    "args",
    [(1 * MM, 2.4 * MM, 90 * DEG, 110 * DEG), (10 * MM, 0.0, 179.9 * DEG, 0.0), (5e-7, 0, 1, 1)],
)
def test_stl_export_stays_a_solid(tmp_path, args):
    """STL stores float32: every kept feature (> TOLERANCE) must survive the round trip."""
    geometry = cutout_finger(*args)
    path = write_stl_atomic(geometry.left, tmp_path / "left.stl")
    loaded = load_mesh(path, 1.0)
    assert_solid(loaded)
    assert loaded.volume == pytest.approx(geometry.volume, rel=1e-5)
