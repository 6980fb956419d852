"""Tests of SMS stage 1 (gripopt.part_shaped: envelope, patches, sizing, stage1)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import manifold3d
import numpy as np
import pytest
import trimesh

from gripopt.geometry.exchange import load_mesh
from gripopt.geometry.mesh import from_manifold, to_manifold
from gripopt.geometry.repair import check_volume
from gripopt.part_shaped.envelope import (
    check_variants_overlap,
    pose_transforms,
    sms_envelope,
    worst_case_mesh,
)
from gripopt.part_shaped.patches import contact_patches
from gripopt.part_shaped.sizing import finger_thickness, minimum_area
from gripopt.part_shaped.stage1 import CONSTRAINTS, SMSError, feasibility_grid, select_fingers

MESHES = Path(__file__).parents[2] / "tasks" / "meshes"
TRAPEZOIDS = ("trapezoid", "trapezoid_broken_corner", "trapezoid_buildup", "trapezoid_bent_flank")
GEARS = ("bevel_gear", "bevel_gear_damaged_tooth")
#: The SMS paper's pose bounds (§4.2): y ±1 mm, Rx/Ry/Rz ±2°.
PAPER_BOUNDS = np.array([0.0, 1e-3, 0.0, *np.radians([2.0, 2.0, 2.0])])

#: Constraint inputs that every test cell satisfies unless a test says otherwise.
LOOSE = dict(
    F_H=0.0,
    mu=0.5,
    p_allow=1e5,
    stroke=1.0,
    support_z=None,
    safety_offset=0.002,
    finger_z_range=(-1.0, 1.0),
    alignment_tolerance=0.001,
)
SIZING = dict(E_insert=1e6, insert_thickness=2e-3, E_finger=5e9, finger_length=0.1)


def box(size_mm, centre_mm=(0.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """A box in metres, from a size and centre in mm."""
    solid = manifold3d.Manifold.cube(tuple(np.asarray(size_mm) * 1e-3), center=True)
    return from_manifold(solid.translate(tuple(np.asarray(centre_mm) * 1e-3)))


def prism_xz(polygon_mm, length_mm) -> trimesh.Trimesh:
    """A prism along y (centred) of a counter-clockwise x–z polygon, metres."""
    # In mm: cross-sections round coordinates to a fixed number of decimals.
    solid = manifold3d.CrossSection([np.asarray(polygon_mm, float)]).extrude(length_mm)
    # (X, Y, Z) mm of the extrusion -> x = X, y = L/2 - Z, z = Y in m (a proper rotation).
    matrix = 1e-3 * np.array([[1.0, 0, 0, 0], [0, 0, -1.0, length_mm / 2], [0, 1.0, 0, 0]])
    return from_manifold(solid.transform(matrix))


@pytest.fixture(scope="module")
def trapezoids() -> list[trimesh.Trimesh]:
    return [load_mesh(MESHES / f"{name}.stl", 1e-3) for name in TRAPEZOIDS]


# --------------------------------------------------------------------------------------
# Closed-form numbers of the paper


def test_minimum_area_of_the_paper_inputs_is_computed_by_hand():
    # eq. 2: 20 N / (2 · 0.5 · 0.1 MPa) = 2e-4 m² = 200 mm².
    assert minimum_area(20.0, 0.5, 0.1e6) == pytest.approx(2e-4, rel=1e-12)


def test_finger_thickness_matches_a_hand_worked_example():
    # k_insert = 1 MPa · 2e-4 m² / 2 mm = 1e5 N/m; α·12·k/(3·E·B) = 2.4e6 / (3 · 5 GPa ·
    # 20 mm) = 0.008, whose cube root is 0.2: H = 0.1 m · 0.2 = 20 mm (eq. 4).
    H = finger_thickness(1e6, 2e-4, 2e-3, 0.1, 5e9, 0.02, alpha=2.0)
    assert pytest.approx(0.02, rel=1e-12) == H


def test_finger_thickness_gives_the_stiffness_hierarchy():
    H = finger_thickness(3e7, 3e-4, 3e-3, 0.08, 1.7e9, 0.025, alpha=2.0)
    k_finger = 3 * 1.7e9 * (0.025 * H**3 / 12) / 0.08**3
    assert k_finger == pytest.approx(2.0 * 3e7 * 3e-4 / 3e-3, rel=1e-12)


# --------------------------------------------------------------------------------------
# Example parts


@pytest.mark.parametrize("names", [TRAPEZOIDS, GEARS])
def test_example_parts_are_solids_and_variants_differ_only_locally(names):
    nominal, *variants = (load_mesh(MESHES / f"{name}.stl", 1e-3) for name in names)
    for name, mesh in zip(names, (nominal, *variants)):
        assert check_volume(mesh) == [], name
        assert (MESHES / f"{name}.stl").stat().st_size < 200_000
    for name, variant in zip(names[1:], variants):
        assert variant.volume == pytest.approx(nominal.volume, rel=0.03), name
    # Local: the variants share at least 97 % of the smaller volume with the nominal.
    check_variants_overlap(nominal, variants, min_fraction=0.97)


def test_trapezoid_fits_a_70_mm_stroke(trapezoids):
    extents = np.max([mesh.extents for mesh in trapezoids], axis=0)
    assert extents[0] < 0.05  # grasped section along x, with room for the pose envelope


# --------------------------------------------------------------------------------------
# Envelope


def test_pose_transforms_leave_out_x_and_z_and_include_the_identity():
    bounds = PAPER_BOUNDS.copy()
    bounds[[0, 2]] = 5e-3  # ignored: the insert absorbs x, z does not change the section
    transforms = pose_transforms(bounds, "factorial")
    assert transforms.shape == (17, 4, 4)  # the paper's 2^4 poses + the identity
    np.testing.assert_array_equal(transforms[0], np.eye(4))
    np.testing.assert_array_equal(transforms[:, [0, 2], 3], 0.0)
    np.testing.assert_allclose(np.abs(transforms[1:, 1, 3]), 1e-3)
    rotations = transforms[:, :3, :3]
    np.testing.assert_allclose(
        rotations @ rotations.transpose(0, 2, 1), np.broadcast_to(np.eye(3), (17, 3, 3)), atol=1e-12
    )
    assert len(pose_transforms(bounds, "sweep", sweep_points=11)) == 4 * 10 + 1


# trimesh's closest-point search divides by the area of the envelope's needle triangles
# (exact boolean seams); those points fall back to other triangles, the result is sound.
@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:invalid value:RuntimeWarning")
def test_envelope_contains_every_variant_in_every_sampled_pose(trapezoids):
    transforms = pose_transforms(PAPER_BOUNDS, "factorial")
    envelope = sms_envelope(worst_case_mesh(trapezoids), transforms)
    assert check_volume(envelope) == []
    rng = np.random.default_rng(0)
    points = []
    for variant in trapezoids:
        surface, _ = trimesh.sample.sample_surface(variant, 100, seed=rng)
        local = np.vstack([variant.vertices, surface])
        homogeneous = np.hstack([local, np.ones((len(local), 1))])
        points.append(np.einsum("kij,nj->kni", transforms, homogeneous)[..., :3].reshape(-1, 3))
    points = np.vstack(points)
    # trimesh's signed distance is positive inside; on the surface it is ~0.
    distance = trimesh.proximity.signed_distance(envelope, points)
    assert distance.min() >= -1e-6
    # The strongest predicate as well: nothing of a posed variant sticks out.
    envelope_solid = to_manifold(envelope)
    for variant in trapezoids:
        solid = to_manifold(variant)
        for matrix in transforms:
            outside = solid.transform(np.ascontiguousarray(matrix[:3, :4])) - envelope_solid
            assert outside.volume() < 1e-12  # m³, 1 mm³ / 1000


def test_worst_case_mesh_is_the_union(trapezoids):
    worst = worst_case_mesh(trapezoids)
    volumes = [mesh.volume for mesh in trapezoids]
    assert max(volumes) <= worst.volume <= sum(volumes)
    # The build-up and the bent flank add material; the broken corner removes it only.
    added = (trapezoids[2].volume - trapezoids[0].volume) + (
        trapezoids[3].volume - trapezoids[0].volume
    )
    assert worst.volume == pytest.approx(trapezoids[0].volume + added, rel=1e-3)


def test_a_variant_in_another_frame_is_named(trapezoids):
    shifted = trapezoids[2].copy()
    shifted.apply_translation([0.1, 0.0, 0.0])
    with pytest.raises(SMSError, match=r"variant 2 .*different frame"):
        check_variants_overlap(trapezoids[0], [trapezoids[1], shifted])


def test_an_open_mesh_is_an_sms_error_naming_the_step():
    open_box = box((10, 10, 10))
    open_box = trimesh.Trimesh(open_box.vertices, open_box.faces[1:], process=False)
    with pytest.raises(SMSError, match="conversion of mesh 1"):
        worst_case_mesh([box((10, 10, 10)), open_box])
    assert issubclass(SMSError, ValueError)


# --------------------------------------------------------------------------------------
# Contact patches


def test_box_patches_have_the_analytic_area_and_centroid():
    part = box((40, 30, 20))  # x, y, z in mm
    for t in (1e-3, 5e-3, 0.05):  # 50 mm > the 40 mm extent: the whole box is immersed
        area_left, area_right, centroid_left, centroid_right = contact_patches(part, 0.02, t)
        assert area_left == pytest.approx(0.02 * 0.02, rel=1e-9)
        assert area_right == pytest.approx(0.02 * 0.02, rel=1e-9)
        np.testing.assert_allclose([centroid_left, centroid_right], 0.0, atol=1e-12)
    # A finger wider than the part touches the part's full width only.
    area_left, _, _, _ = contact_patches(part, 0.05, 1e-3)
    assert area_left == pytest.approx(0.03 * 0.02, rel=1e-9)
    # The finger's z range cuts the patch: z ∈ [-5, 10] mm of the box.
    area_left, _, centroid_left, _ = contact_patches(part, 0.02, 1e-3, (-0.005, 0.1))
    assert area_left == pytest.approx(0.02 * 0.015, rel=1e-9)
    np.testing.assert_allclose(centroid_left, [0.0, 0.0025], atol=1e-12)


def test_sloped_flank_patch_grows_with_depth(trapezoids):
    # The flanks run 7.5 mm in x over 20 mm in z: depth t touches a band 20/7.5·t high,
    # starting at the wide face z = -10 mm.
    B, t = 0.02, 0.003
    area_left, area_right, centroid_left, centroid_right = contact_patches(trapezoids[0], B, t)
    band = t * 20.0 / 7.5
    assert area_left == pytest.approx(B * band, rel=1e-9)
    assert area_right == pytest.approx(B * band, rel=1e-9)
    np.testing.assert_allclose(centroid_left, [0.0, -0.01 + band / 2], atol=1e-12)


# --------------------------------------------------------------------------------------
# The grid constraints


def reasons_of(part, grid_B, grid_t, **changes):
    grid = feasibility_grid(part, grid_B, grid_t, **{**LOOSE, **changes})
    return grid, list(grid.reasons)


def test_each_constraint_is_reported_with_its_reason():
    part = box((40, 30, 20))
    assert reasons_of(part, [0.02], [0.002])[1] == ["feasible"]
    # stroke: the 40 mm part does not fit between fingers opened 30 mm ...
    assert reasons_of(part, [0.02], [0.002], stroke=0.03)[1] == ["stroke"]
    # ... and fingers dipped 20 mm from each side would meet inside a 40 mm part.
    assert reasons_of(part, [0.02], [0.02])[1] == ["stroke"]
    # support: the patches reach z = 10 mm, the table at 11 mm minus 2 mm clearance ...
    assert reasons_of(part, [0.02], [0.002], support_z=0.011)[1] == ["support"]
    # ... which a finger ending at z = 5 mm clears.
    finger = dict(support_z=0.011, finger_z_range=(-0.1, 0.005))
    assert reasons_of(part, [0.02], [0.002], **finger)[1] == ["feasible"]
    # area: 400 mm² < Amin = 50 N / (2 · 0.5 · 0.1 MPa) = 500 mm².
    assert reasons_of(part, [0.02], [0.002], F_H=50.0)[1] == ["area"]
    assert reasons_of(part, [0.02], [0.002], F_H=40.0)[1] == ["feasible"]  # exactly Amin
    # alignment: the right flank sits 10 mm higher than the left one.
    stepped = from_manifold(
        to_manifold(box((20, 30, 20), (-10, 0, 0))) + to_manifold(box((20, 30, 20), (10, 0, 10)))
    )
    grid, reasons = reasons_of(stepped, [0.02], [0.002], alignment_tolerance=0.002)
    assert reasons == ["alignment"]
    np.testing.assert_allclose(
        grid.centroid_right[0] - grid.centroid_left[0], [0.0, 0.01], atol=1e-12
    )


def test_the_first_violated_constraint_is_the_reason_and_all_are_kept():
    grid, reasons = reasons_of(box((40, 30, 20)), [0.02], [0.002], stroke=0.03, F_H=50.0)
    assert reasons == ["stroke"]
    assert grid.violations[0].tolist() == [name in ("stroke", "area") for name in CONSTRAINTS]


def test_selection_minimises_compactness_over_the_feasible_cells():
    part = box((40, 30, 20))
    grid_B, grid_t = [0.01, 0.02, 0.03], [0.001, 0.002, 0.004]
    # Amin = 300 mm²: the 10 mm finger (200 mm²) is too narrow at any depth.
    selection = select_fingers(part, grid_B, grid_t, **{**LOOSE, "F_H": 30.0}, **SIZING)
    feasible = selection.grid.is_feasible
    assert not feasible[selection.grid.B == 0.01].any()
    compactness = selection.grid.B**2 + selection.grid.t**2
    assert selection.B**2 + selection.t**2 == compactness[feasible].min()
    assert (selection.B, selection.t) == (0.02, 0.001)
    assert pytest.approx(0.02 * 0.02, rel=1e-9) == selection.A
    assert selection.Amin == pytest.approx(3e-4, rel=1e-12)
    assert selection.k_insert == pytest.approx(1e6 * selection.A / 2e-3, rel=1e-12)
    assert (
        pytest.approx(finger_thickness(1e6, selection.A, 2e-3, 0.1, 5e9, 0.02), rel=1e-12)
        == selection.H
    )
    assert selection.total_thickness == pytest.approx(selection.H + 0.001 + 0.002, rel=1e-12)
    assert selection.counts() == {
        "feasible": 6,
        "stroke": 0,
        "support": 0,
        "area": 3,
        "alignment": 0,
    }


def test_compactness_ties_go_to_the_larger_area():
    # A flank vertical for 5 mm, then sloped 15 mm up over 7.5 mm: A = B·(5 mm + 2t).
    # (B, t) = (3, 4) mm and (4, 3) mm tie at B² + t² = 25 mm² with A = 39 and 44 mm²;
    # (3, 3) mm has 33 mm² < Amin = 36 mm² and must not win on compactness.
    section = [(-20, -10), (20, -10), (20, -5), (12.5, 10), (-12.5, 10), (-20, -5)]
    part = prism_xz(section, 60.0)
    selection = select_fingers(
        part, [0.003, 0.004], [0.003, 0.004], **{**LOOSE, "F_H": 3.6}, **SIZING
    )
    np.testing.assert_allclose(selection.grid.A * 1e6, [33, 39, 44, 52], rtol=1e-9)
    assert (selection.B, selection.t) == (0.004, 0.003)
    assert pytest.approx(44e-6, rel=1e-9) == selection.A


def test_an_empty_feasible_set_names_the_dominant_constraint():
    part = box((40, 30, 20))
    # 100 N needs 1000 mm²; the widest finger (the full 30 mm width) gives 600 mm².
    with pytest.raises(SMSError, match=r"'area' removed the most .*F_H.*p_allow") as error:
        select_fingers(
            part, [0.01, 0.02, 0.03], [0.001, 0.002], **{**LOOSE, "F_H": 100.0}, **SIZING
        )
    assert error.value.grid.counts()["area"] == 6
    with pytest.raises(SMSError, match=r"'stroke' removed the most .*larger stroke"):
        select_fingers(part, [0.01, 0.02], [0.001], **{**LOOSE, "stroke": 0.03}, **SIZING)


def test_selection_document_is_json_ready(trapezoids):
    envelope = sms_envelope(worst_case_mesh(trapezoids), pose_transforms(PAPER_BOUNDS))
    selection = select_fingers(
        envelope,
        np.linspace(0.01, 0.04, 4),
        np.linspace(0.001, 0.008, 8),
        F_H=20.0,
        mu=0.5,
        p_allow=0.1e6,
        stroke=0.07,
        support_z=0.01,
        safety_offset=0.002,
        finger_z_range=(-0.075, 0.025),
        alignment_tolerance=0.002,
        **SIZING,
    )
    document = json.loads(json.dumps(selection.to_document(), allow_nan=False))
    assert document["selected"]["B"] == selection.B
    assert len(document["cells"]["reason"]) == 32
    assert sum(document["counts"].values()) == 32
    assert selection.Amin <= selection.A
    # The table at z = 10 mm with 2 mm clearance caps the band the flank offers.
    assert np.all(selection.grid.z_reach[selection.grid.is_feasible] <= 0.008 + 1e-12)
    with pytest.raises(ValueError):
        selection.grid.A[0] = 1.0  # read-only arrays: the selection is a value
    assert math.isfinite(selection.H)
