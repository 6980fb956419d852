"""Printability checks: watertight, thinnest wall, print orientation, overhangs, mass."""

from __future__ import annotations

import json
import math

import manifold3d
import numpy as np
import pytest
import trimesh
import yaml

from gripopt.geometry import printability
from gripopt.geometry.mesh import from_manifold
from gripopt.geometry.printability import (
    _ORIENTATIONS,
    PrintCheck,
    _overhang_area,
    check_printability,
    print_orientation,
    thinnest_wall,
)

PLA = 1010.0  # kg/m³, a printed part's effective density (infill included)


def block(low, high) -> manifold3d.Manifold:
    """An axis-aligned box from corner ``low`` to corner ``high``, m."""
    size = tuple(h - lo for lo, h in zip(low, high))
    return manifold3d.Manifold.cube(size).translate(tuple(low))


def box() -> trimesh.Trimesh:
    """20 × 25 × 100 mm, centred on the origin."""
    return trimesh.creation.box(extents=(0.020, 0.025, 0.100))


def slotted() -> trimesh.Trimesh:
    """A 20 × 25 × 100 mm block (x ≤ 0) with a slot 19 mm deep cut from its x = -20 mm
    face, 10 mm wide (|y| ≤ 5 mm) and 80 mm long (10 ≤ z ≤ 90 mm): 1 mm of wall is left
    between the slot's bottom (x = -1 mm) and the face x = 0."""
    body = block((-0.020, -0.0125, 0.0), (0.0, 0.0125, 0.100))
    slot = block((-0.021, -0.005, 0.010), (-0.001, 0.005, 0.090))
    return from_manifold(body - slot)


def tee() -> trimesh.Trimesh:
    """A 40 × 40 × 5 mm plate on a 10 × 10 × 30 mm stem standing on z = 0."""
    stem = block((-0.005, -0.005, 0.0), (0.005, 0.005, 0.030))
    plate = block((-0.020, -0.020, 0.030), (0.020, 0.020, 0.035))
    return from_manifold(stem + plate)


def drilled() -> trimesh.Trimesh:
    """A 40 × 30 × 30 mm block with a 10 mm hole through it along y."""
    body = block((-0.020, -0.015, -0.015), (0.020, 0.015, 0.015))
    # manifold3d's cylinder runs along z; -90° about x turns it onto +y.
    hole = manifold3d.Manifold.cylinder(0.040, 0.005, circular_segments=32, center=True).rotate(
        (-90.0, 0.0, 0.0)
    )
    return from_manifold(body - hole)


def open_box() -> trimesh.Trimesh:
    """The 20 × 25 × 100 mm box with its +z face (two triangles) removed."""
    closed = box()
    keep = closed.face_normals[:, 2] < 0.5
    assert keep.sum() == len(closed.faces) - 2
    return trimesh.Trimesh(closed.vertices, closed.faces[keep], process=False)


def test_box_is_watertight_with_its_thinnest_side_as_wall_and_exact_volume_and_mass():
    check = check_printability(box(), PLA)
    assert check.watertight
    assert check.thinnest_wall == pytest.approx(0.020, abs=1e-9)
    # The thinnest wall is measured across x: from a point on one of the x faces.
    assert abs(check.thinnest_wall_at[0]) == pytest.approx(0.010, abs=1e-12)
    assert check.volume == pytest.approx(0.020 * 0.025 * 0.100, rel=1e-12)
    assert check.mass == check.volume * PLA
    assert check.problems(1.5e-3) == []


def test_box_has_no_overhang_so_the_thinnest_axis_lies_up_first_in_tie_order():
    mesh = box()
    # Every axis-aligned orientation: sides vertical, top facing up, bottom on the bed.
    for _, up in _ORIENTATIONS:
        assert _overhang_area(mesh, np.array(up)) == 0.0
    name, up, area = print_orientation(mesh)
    # Ties on area go to the smaller build height (x, 20 mm), then "+x up" before "-x up".
    assert name == "-x down"
    np.testing.assert_array_equal(up, [1.0, 0.0, 0.0])
    assert area == 0.0
    check = check_printability(mesh, PLA)
    assert (check.orientation, check.up) == ("-x down", (1.0, 0.0, 0.0))
    assert check.build_height == pytest.approx(0.020, abs=1e-15)
    assert check.overhang_area == 0.0
    assert check.overhang_fraction == 0.0


def test_tie_order_follows_the_axis_of_least_build_height():
    # The same box turned so that its 20 mm side runs along z: "+z up" wins.
    mesh = trimesh.creation.box(extents=(0.100, 0.025, 0.020))
    name, up, _ = print_orientation(mesh)
    assert name == "-z down"
    np.testing.assert_array_equal(up, [0.0, 0.0, 1.0])


def test_slot_leaves_a_1_mm_wall_that_problems_names_below_the_minimum():
    mesh = slotted()
    wall, at = thinnest_wall(mesh)
    assert wall == pytest.approx(1e-3, abs=1e-6)
    # Measured across the wall: from the slot's bottom or the face behind it.
    assert -1e-3 - 1e-12 <= at[0] <= 1e-12
    assert abs(at[1]) <= 0.005 + 1e-12
    assert 0.010 - 1e-12 <= at[2] <= 0.090 + 1e-12

    check = check_printability(mesh, PLA)
    assert check.watertight
    assert check.thinnest_wall == wall
    assert check.thinnest_wall_at == tuple(at)
    # Only the x = 0 face on the bed puts no ceiling over the slot.
    assert check.orientation == "+x down"
    assert check.overhang_area == 0.0
    thin = check.problems(1.5e-3)
    assert len(thin) == 1
    assert thin[0].startswith("thinnest wall 1.00 mm, below the 1.5 mm minimum, at (")
    assert thin[0].endswith(") mm")
    assert check.problems(0.5e-3) == []


def test_hole_is_printed_upright_where_it_needs_no_support():
    mesh = drilled()
    across = _overhang_area(mesh, np.array([0.0, 0.0, 1.0]))
    along = _overhang_area(mesh, np.array([0.0, 1.0, 0.0]))
    # Lying down, the ceiling of the hole hangs: a part of its half circumference, no more.
    assert 0.0 < across < 0.5 * (2 * math.pi * 0.005) * 0.030
    assert along == 0.0
    name, up, area = print_orientation(mesh)
    assert abs(up[1]) == 1.0  # the hole axis (y) vertical
    assert area == 0.0
    assert name == "-y down"  # "+y up" comes before "-y up" in the tie order


def test_tee_overhangs_by_the_ledge_underside_and_is_printed_plate_down():
    mesh = tee()
    ledge = 0.040 * 0.040 - 0.010 * 0.010  # plate underside minus the stem's section, m²
    # Stem on the bed ("-z down"): the ledge hangs; nothing else does.
    assert _overhang_area(mesh, np.array([0.0, 0.0, 1.0])) == pytest.approx(ledge, abs=1e-9)
    name, up, area = print_orientation(mesh)
    assert area < ledge
    assert name == "+z down"  # the plate's top on the bed: no overhang at all
    np.testing.assert_array_equal(up, [0.0, 0.0, -1.0])
    assert area == 0.0


def test_overhang_counts_faces_beyond_the_angle_from_vertical():
    def slab(tilt: float) -> trimesh.Trimesh:
        # 20 mm wide (x), 10 mm deep (y); the underside rises by tan(tilt) along x.
        rise = 0.020 * math.tan(tilt)
        corners = [
            (x, y, z)
            for x in (0.0, 0.020)
            for y in (0.0, 0.010)
            for z in ((rise if x else 0.0), 0.030)
        ]
        return trimesh.convex.convex_hull(np.array(corners))

    up = np.array([0.0, 0.0, 1.0])
    # An underside 30° from horizontal is 60° from vertical: an overhang past 45°...
    underside = 0.020 / math.cos(math.radians(30.0)) * 0.010
    shallow = slab(math.radians(30.0))
    assert _overhang_area(shallow, up) == pytest.approx(underside, rel=1e-12)
    # ...but not past 70°; and one 60° from horizontal (30° from vertical) never is.
    assert _overhang_area(shallow, up, math.radians(70.0)) == 0.0
    assert _overhang_area(slab(math.radians(60.0)), up) == 0.0


def test_open_mesh_is_reported_not_watertight():
    check = check_printability(open_box(), PLA)
    assert not check.watertight
    problems = check.problems(1.5e-3)
    assert any("not watertight" in sentence for sentence in problems)
    assert "NOT watertight" in check.summary("open.stl")
    assert not check_printability(box(), PLA).problems(1.5e-3)


def test_a_ray_never_measures_the_face_it_starts_on():
    # On tilted faces trimesh returns each ray's own face just behind its origin; a
    # sphere's walls are chords near its centre: a diameter, less the facets' sag.
    mesh = trimesh.creation.icosphere(subdivisions=2, radius=0.020)
    wall, at = thinnest_wall(mesh, n_samples=200)
    assert 0.039 < wall < 0.040
    assert 0.0195 < np.linalg.norm(at) <= 0.020  # on the surface


def test_rays_that_hit_nothing_leave_the_wall_unmeasured():
    triangle = trimesh.Trimesh(
        [[0.0, 0.0, 0.0], [0.01, 0.0, 0.0], [0.0, 0.01, 0.0]], [[0, 1, 2]], process=False
    )
    wall, at = thinnest_wall(triangle, n_samples=50)
    assert wall == math.inf
    assert np.isnan(at).all()
    check = check_printability(triangle, PLA, n_samples=50)
    assert "thinnest wall not measured" in check.summary("flat.stl")
    assert not any("thinnest wall" in sentence for sentence in check.problems(1.5e-3))


def test_same_mesh_and_seed_give_the_same_check():
    mesh = slotted()
    first = check_printability(mesh, PLA)
    assert check_printability(mesh.copy(), PLA) == first
    assert check_printability(mesh, PLA) == first
    wall, at = thinnest_wall(mesh, seed=3)
    again = thinnest_wall(mesh, seed=3)
    assert again[0] == wall
    np.testing.assert_array_equal(again[1], at)


def test_batches_of_rays_give_the_wall_of_one_call(monkeypatch):
    mesh = drilled()
    whole = thinnest_wall(mesh)
    # 144 faces: two rays per call instead of all 2144 at once.
    monkeypatch.setattr(printability, "_PAIRS_PER_CALL", 300)
    batched = thinnest_wall(mesh)
    assert batched[0] == whole[0]
    np.testing.assert_array_equal(batched[1], whole[1])


def test_as_dict_is_plain_and_round_trips_through_yaml_and_json():
    check = check_printability(tee(), PLA)
    document = check.as_dict()
    assert set(document) == set(PrintCheck.__dataclass_fields__)
    for value in document.values():
        assert type(value) in (bool, float, str, list)
    for key in ("thinnest_wall_at", "up"):
        assert [type(v) for v in document[key]] == [float, float, float]
    assert yaml.safe_load(yaml.safe_dump(document)) == document
    assert json.loads(json.dumps(document)) == document
    rebuilt = {k: tuple(v) if isinstance(v, list) else v for k, v in document.items()}
    assert PrintCheck(**rebuilt) == check


def test_problems_and_summary_sentences():
    check = PrintCheck(
        watertight=False,
        thinnest_wall=1.0e-3,
        thinnest_wall_at=(-0.001, 0.0025, 0.05),
        orientation="-z down",
        up=(0.0, 0.0, 1.0),
        overhang_area=1.5e-3,
        overhang_fraction=0.2,
        build_height=0.035,
        volume=50e-6,
        mass=50e-6 * PLA,
    )
    assert check.problems(1.5e-3) == [
        "the mesh is not watertight (open edges or inconsistent winding): a slicer may fill "
        "it wrongly, and its volume and mass are unreliable",
        "thinnest wall 1.00 mm, below the 1.5 mm minimum, at (-1.00, 2.50, 50.00) mm",
        "overhangs of 1500 mm² when printed -z down: supports are needed",
    ]
    assert check.summary("left.stl") == (
        "left.stl: NOT watertight, thinnest wall 1.00 mm, print -z down (build height "
        "35.0 mm), overhangs 1500 mm², 50.0 cm³, 50.5 g"
    )


def test_summary_of_a_box():
    check = check_printability(box(), PLA)
    assert check.summary("left.stl") == (
        "left.stl: watertight, thinnest wall 20.00 mm, print -x down (build height 20.0 mm), "
        "overhangs 0 mm², 50.0 cm³, 50.5 g"
    )


def test_bad_inputs_are_refused():
    with pytest.raises(ValueError, match="density"):
        check_printability(box(), 0.0)
    with pytest.raises(ValueError, match="no faces"):
        print_orientation(trimesh.Trimesh())
    with pytest.raises(ValueError, match="n_samples"):
        thinnest_wall(box(), n_samples=-1)
