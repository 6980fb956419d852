"""Mesh helpers: I/O, solid checks, manifold3d conversions, atomic STL writes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from gripopt.geometry.mesh import (
    GeometryError,
    check_manifold_status,
    check_volume,
    from_manifold,
    load_mesh,
    to_manifold,
    write_stl_atomic,
)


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

    monkeypatch.setattr("gripopt.geometry.mesh.os.replace", failing_replace)
    with pytest.raises(OSError, match="disk full"):
        write_stl_atomic(trimesh.creation.box(), path)
    # Readers still see the complete old file, and no temporary file is left behind.
    assert path.read_bytes() == b"old content"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["finger.stl"]
