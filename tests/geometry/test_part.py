"""The part as the simulator sees it: primitives and cached CoACD pieces."""

import numpy as np
import pytest
import trimesh

from gripopt.geometry import part as part_module
from gripopt.geometry.part import convex_pieces, part_model, primitive_fit


def test_cylinder_fit_finds_the_axis():
    disc = trimesh.creation.cylinder(radius=0.0075, height=0.003, sections=96)
    disc.apply_transform(trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0]))  # axis y
    fit = primitive_fit(disc.vertices, disc.faces, "cylinder")
    np.testing.assert_allclose(fit.dimensions, (0.0075, 0.003), rtol=1e-6)
    np.testing.assert_allclose(np.abs(fit.rotation[:, 2]), [0, 1, 0], atol=1e-12)
    assert np.linalg.det(fit.rotation) == pytest.approx(1.0)
    assert fit.volume == pytest.approx(fit.mesh_volume, rel=2e-3)


def test_box_model_has_textbook_inertia():
    box = trimesh.creation.box((0.02, 0.03, 0.04))
    model = part_model(box.vertices, box.faces, 0.1, "box")
    expected = 0.1 / 12 * np.array([0.03**2 + 0.04**2, 0.02**2 + 0.04**2, 0.02**2 + 0.03**2])
    np.testing.assert_allclose(model.inertia, expected)
    assert model.max_radius == pytest.approx(np.linalg.norm([0.01, 0.015, 0.02]))


def _l_shape():
    a = trimesh.creation.box((0.03, 0.01, 0.01))
    b = trimesh.creation.box((0.01, 0.01, 0.03))
    b.apply_translation((-0.01, 0, 0.01))
    return trimesh.boolean.union([a, b], engine="manifold")


def test_mesh_part_is_decomposed_into_pieces_in_its_principal_frame(tmp_path, monkeypatch):
    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path))
    shape = _l_shape()
    model = part_model(shape.vertices, shape.faces, 0.05, "none")
    assert model.kind == "hulls" and len(model.hulls) >= 2
    # The pieces cover the part: their hull volumes add up to about its volume.
    total = sum(trimesh.convex.convex_hull(h).volume for h in model.hulls)
    assert total == pytest.approx(shape.volume, rel=0.1)
    # Body frame at the centre of mass: the pieces' centroid is near the origin.
    points = np.vstack(model.hulls)
    assert np.linalg.norm(points.mean(axis=0)) < 0.01


def test_a_part_of_convex_shells_is_simulated_on_them_without_coacd(tmp_path, monkeypatch):
    """A part made of overlapping convex blobs (a collision model of convex pieces, such
    as pybullet_data's random objects): each shell is a piece, exactly, and CoACD (here a
    stand-in that would abort) is never called."""
    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(
        part_module, "DECOMPOSITION", "tests.geometry.test_part:abort_decomposition"
    )
    blobs = [
        trimesh.creation.icosphere(2, 0.01).apply_translation((0.012 * i, 0.0, 0.0))
        for i in range(3)
    ]
    blobs.append(trimesh.creation.box((0.02, 0.01, 0.01)))
    shape = trimesh.util.concatenate(blobs)
    model = part_model(shape.vertices, shape.faces, 0.05, "none")
    assert len(model.hulls) == 4
    volumes = sorted(trimesh.convex.convex_hull(h).volume for h in model.hulls)
    assert volumes == pytest.approx(sorted(b.volume for b in blobs), rel=1e-9)


def test_a_part_with_a_non_convex_shell_goes_to_coacd(tmp_path, monkeypatch):
    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path))
    shape = trimesh.util.concatenate(
        [_l_shape(), trimesh.creation.box((0.01,) * 3).apply_translation((0.1, 0.0, 0.0))]
    )
    model = part_model(shape.vertices, shape.faces, 0.05, "none")
    assert len(model.hulls) >= 3  # the L in two or more, the box
    assert list((tmp_path / "coacd").glob("*.npz"))


def test_decomposition_is_cached_and_a_corrupt_entry_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path))
    shape = _l_shape()
    first = convex_pieces(shape.vertices, shape.faces)
    (entry,) = (tmp_path / "coacd").glob("*.npz")
    calls = []
    real = part_module._write_pieces
    monkeypatch.setattr(part_module, "_write_pieces", lambda *a: calls.append(a) or real(*a))
    again = convex_pieces(shape.vertices, shape.faces)
    assert calls == []  # served from the cache
    assert all(np.array_equal(p, q) for p, q in zip(first, again))
    entry.write_bytes(b"not an npz file")
    rebuilt = convex_pieces(shape.vertices, shape.faces)
    assert len(calls) == 1  # rebuilt and written again
    assert all(np.array_equal(p, q) for p, q in zip(first, rebuilt))


def abort_decomposition(vertices, faces, max_pieces, threshold):
    """A stand-in decomposition that dies as CoACD does on some meshes."""
    import os

    os.abort()


def fail_decomposition(vertices, faces, max_pieces, threshold):
    raise RuntimeError("no pieces for this mesh")


@pytest.mark.parametrize(
    "stand_in, how",
    [
        ("abort_decomposition", "CoACD aborted (its process died of SIGABRT) on a mesh of"),
        ("fail_decomposition", "CoACD failed (exit code 1): RuntimeError: no pieces for this mesh"),
    ],
)
def test_a_decomposition_that_dies_is_an_error_not_the_end(tmp_path, monkeypatch, stand_in, how):
    from gripopt.geometry.part import DecompositionError

    monkeypatch.setenv("GRIPOPT_CACHE", str(tmp_path))
    monkeypatch.setattr(part_module, "DECOMPOSITION", f"tests.geometry.test_part:{stand_in}")
    shape = _l_shape()
    with pytest.raises(DecompositionError) as caught:
        convex_pieces(shape.vertices, shape.faces)
    assert how in str(caught.value)
    assert not (tmp_path / "coacd").exists() or not list((tmp_path / "coacd").glob("*.npz"))
    # this process lives on and decomposes with CoACD again
    monkeypatch.setattr(part_module, "DECOMPOSITION", "gripopt.geometry.decomposition:run_coacd")
    assert len(convex_pieces(shape.vertices, shape.faces)) >= 2


def test_a_part_of_more_convex_shells_than_a_body_holds_goes_to_coacd(monkeypatch):
    from gripopt.geometry.part import MAX_SHELL_PIECES

    calls = []
    monkeypatch.setattr(
        part_module, "convex_pieces", lambda v, f, max_pieces=-1: calls.append(max_pieces) or (v,)
    )
    blobs = [
        trimesh.creation.box((0.001,) * 3).apply_translation((0.002 * i, 0.0, 0.0))
        for i in range(MAX_SHELL_PIECES + 1)
    ]
    too_many = trimesh.util.concatenate(blobs)
    part_model(too_many.vertices, too_many.faces, 0.05, "none")
    assert calls == [part_module.MAX_PART_PIECES]
    just_enough = trimesh.util.concatenate(blobs[:-1])
    part_model(just_enough.vertices, just_enough.faces, 0.05, "none")
    assert len(calls) == 1  # MAX_SHELL_PIECES shells: simulated as they are
