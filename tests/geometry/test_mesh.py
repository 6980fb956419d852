"""Mesh helpers: file I/O and atomic STL writes (geometry.exchange), solid checks
(geometry.repair), manifold3d conversions and exact pieces (geometry.mesh)."""

from __future__ import annotations

import manifold3d
import numpy as np
import pytest
import trimesh

from gripopt.geometry.exchange import load_mesh, write_stl_atomic
from gripopt.geometry.mesh import (
    GeometryError,
    check_manifold_status,
    exact_convex_pieces,
    from_manifold,
    to_manifold,
)
from gripopt.geometry.repair import check_volume


def box_mm() -> trimesh.Trimesh:
    """A 20 × 10 × 5 mm box, in mm as a CAD export would be."""
    return trimesh.creation.box(extents=(20.0, 10.0, 5.0))


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply"])
def test_load_mesh_scales_to_metres(tmp_path, suffix):
    path = tmp_path / f"part.{suffix}"
    box_mm().export(path)
    mesh = load_mesh(path, 1e-3)
    assert isinstance(mesh, trimesh.Trimesh)
    np.testing.assert_allclose(mesh.extents, [0.02, 0.01, 0.005], rtol=1e-6)
    assert mesh.volume == pytest.approx(1e-6, rel=1e-6)
    assert check_volume(mesh) == []


def test_load_mesh_flattens_a_scene(tmp_path):
    scene = trimesh.Scene([box_mm(), box_mm().apply_translation((30.0, 0, 0))])
    path = tmp_path / "two.obj"
    scene.export(path)
    mesh = load_mesh(path, 1e-3)
    assert isinstance(mesh, trimesh.Trimesh)
    assert mesh.extents[0] == pytest.approx(0.05, rel=1e-6)


def test_load_mesh_names_unit_mix_up(tmp_path):
    path = tmp_path / "part.stl"
    box_mm().export(path)
    # A 20 mm box in a file in mm, read as metres: 1000 times too large.
    with pytest.raises(ValueError, match=r"in mm but declared \(or taken by default\) as m"):
        load_mesh(path, 1.0)
    # The same box in a file in metres, read as millimetres: 1000 times too small.
    metres = tmp_path / "part_m.stl"
    trimesh.creation.box((0.02, 0.02, 0.02)).export(metres)
    with pytest.raises(ValueError, match="is the file in m but declared as mm"):
        load_mesh(metres, 1e-3)
    assert load_mesh(path, 1.0, extent_range=None).extents.max() == pytest.approx(20.0)


def test_load_mesh_errors(tmp_path):
    with pytest.raises(FileNotFoundError, match="missing.stl"):
        load_mesh(tmp_path / "missing.stl", 1e-3)
    path = tmp_path / "part.stl"
    box_mm().export(path)
    with pytest.raises(ValueError, match="'scale'"):
        load_mesh(path, 0.0)


def test_check_volume_reports_each_problem():
    box = trimesh.creation.box(extents=(0.02, 0.01, 0.005))
    assert check_volume(box) == []

    open_box = box.copy()
    open_box.update_faces(np.arange(len(box.faces)) != 0)
    assert "mesh is not watertight" in check_volume(open_box)

    flipped_one = trimesh.Trimesh(box.vertices, box.faces.copy(), process=False)
    flipped_one.faces[0] = flipped_one.faces[0, ::-1]
    assert "mesh winding is inconsistent" in check_volume(flipped_one)

    inside_out = trimesh.Trimesh(box.vertices, box.faces[:, ::-1], process=False)
    problems = check_volume(inside_out)
    assert len(problems) == 1 and "not positive" in problems[0]

    assert check_volume(trimesh.Trimesh()) == ["mesh has no faces"]


def test_manifold_round_trip_keeps_the_solid():
    box = trimesh.creation.box(extents=(0.02, 0.01, 0.005))
    solid = to_manifold(box)
    assert solid.volume() == pytest.approx(1e-6, rel=1e-12)
    back = from_manifold(solid)
    assert check_volume(back) == []
    assert back.volume == pytest.approx(box.volume, rel=1e-12)
    np.testing.assert_allclose(back.bounds, box.bounds)


def test_manifold_errors_name_the_step():
    box = trimesh.creation.box(extents=(0.02, 0.01, 0.005))
    open_box = box.copy()
    open_box.update_faces(np.arange(len(box.faces)) != 0)
    with pytest.raises(GeometryError, match="'finger cavity'.*NotManifold"):
        to_manifold(open_box, "finger cavity")
    good = to_manifold(box)
    assert check_manifold_status(good, "anything") is good


def test_write_stl_atomic(tmp_path):
    box = trimesh.creation.box(extents=(0.02, 0.01, 0.005))
    path = tmp_path / "finger.stl"
    path.write_bytes(b"old content")
    assert write_stl_atomic(box, path) == path
    assert sorted(p.name for p in tmp_path.iterdir()) == ["finger.stl"]
    loaded = load_mesh(path, 1.0)
    assert loaded.volume == pytest.approx(box.volume, rel=1e-6)


def test_write_stl_atomic_keeps_old_file_on_failure(tmp_path, monkeypatch):
    path = tmp_path / "finger.stl"
    path.write_bytes(b"old content")

    def failing_replace(source, target):
        raise OSError("disk full")

    monkeypatch.setattr("gripopt.geometry.exchange.os.replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        write_stl_atomic(trimesh.creation.box(), path)
    # Readers still see the complete old file, and no temporary file is left behind.
    assert path.read_bytes() == b"old content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["finger.stl"]


def _blank_minus_groove() -> manifold3d.Manifold:
    """A 30 × 16 × 40 mm blank with a trapezoidal groove across its face and a notch in
    the groove's flank: the dents of a part-shaped finger, in m."""
    blank = manifold3d.Manifold.cube((0.030, 0.016, 0.040)).translate((-0.030, -0.008, -0.020))
    # The groove runs along y; its section in x–z narrows from 16 mm at the face to 6 mm.
    section = [(0.001, -0.008), (0.001, 0.008), (-0.004, 0.003), (-0.004, -0.003)]
    groove = manifold3d.Manifold.hull_points(
        np.array([(x, y, z) for x, z in section for y in (-0.010, 0.010)])
    )
    notch = manifold3d.Manifold.cube((0.002, 0.020, 0.002)).translate((-0.003, -0.010, 0.004))
    return blank - (groove + notch)


def _hulls(pieces) -> list[manifold3d.Manifold]:
    return [manifold3d.Manifold.hull_points(np.asarray(p, float)) for p in pieces]


def test_exact_convex_pieces_are_convex_disjoint_and_fill_the_solid():
    solid = _blank_minus_groove()
    pieces = exact_convex_pieces(solid, max_pieces=32)
    assert 2 <= len(pieces) <= 32
    hulls = _hulls(pieces)
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    # Exact: the union is the solid (nothing added, nothing missing) ...
    assert (union - solid).volume() < 1e-12  # m³: 0.001 mm³ of round-off
    assert (solid - union).volume() < 1e-12
    # ... and the pieces do not overlap: their volumes add up to the solid's.
    assert sum(h.volume() for h in hulls) == pytest.approx(solid.volume(), rel=1e-9)


def test_exact_convex_pieces_of_a_convex_solid_is_the_solid():
    cube = manifold3d.Manifold.cube((0.01, 0.02, 0.03))
    (piece,) = exact_convex_pieces(cube, max_pieces=4)
    assert manifold3d.Manifold.hull_points(piece).volume() == pytest.approx(6e-6, rel=1e-12)


def test_exact_convex_pieces_are_the_same_every_time():
    first = exact_convex_pieces(_blank_minus_groove(), max_pieces=32)
    second = exact_convex_pieces(_blank_minus_groove(), max_pieces=32)
    assert len(first) == len(second)
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a, b)


def test_exact_convex_pieces_of_a_finely_curved_dent_are_the_solid_exactly():
    """A ball's imprint of 24 × 12 facets in a block (the kind of body that once went to
    CoACD): one piece per facet or so, their union the solid to 0.001 mm³."""
    blank = manifold3d.Manifold.cube((0.03, 0.03, 0.03)).translate((-0.03, -0.015, -0.015))
    solid = blank - manifold3d.Manifold.sphere(0.01, 24)
    pieces = exact_convex_pieces(solid, max_pieces=2000)
    hulls = _hulls(pieces)
    assert 100 <= len(pieces) <= 400
    union = manifold3d.Manifold.batch_boolean(hulls, manifold3d.OpType.Add)
    assert (union - solid).volume() < 1e-12
    assert (solid - union).volume() < 1e-12
    assert sum(h.volume() for h in hulls) == pytest.approx(solid.volume(), rel=1e-9)


def test_exact_convex_pieces_open_a_void_inside_the_solid():
    """manifold3d gives a void as a part of its own: the pieces leave it empty."""
    block = manifold3d.Manifold.cube((0.02, 0.02, 0.02), center=True)
    void = manifold3d.Manifold.cube((0.004, 0.004, 0.004), center=True)
    solid = block - void
    hulls = _hulls(exact_convex_pieces(solid, max_pieces=64))
    assert sum(h.volume() for h in hulls) == pytest.approx(solid.volume(), rel=1e-9)
    assert all((h ^ void).volume() < 1e-15 for h in hulls)


def test_exact_convex_pieces_beyond_the_piece_budget_is_a_geometry_error():
    with pytest.raises(GeometryError, match="more than 1 convex pieces"):
        exact_convex_pieces(_blank_minus_groove(), max_pieces=1)


def test_a_mesh_of_overlapping_shells_becomes_their_union():
    """Two 10 mm cubes overlapping by half: one solid of 1.5 cm³, not two of 1 cm³."""
    first = trimesh.creation.box((0.01,) * 3)
    second = trimesh.creation.box((0.01,) * 3).apply_translation((0.005, 0.0, 0.0))
    solid = to_manifold(trimesh.util.concatenate([first, second]))
    assert solid.volume() == pytest.approx(1.5e-6, rel=1e-9)
    assert len(solid.decompose()) == 1
    # the blank minus it: its imprint, exactly
    blank = manifold3d.Manifold.cube((0.04, 0.04, 0.04), center=True)
    assert (blank - solid).volume() == pytest.approx(64e-6 - 1.5e-6, rel=1e-9)
