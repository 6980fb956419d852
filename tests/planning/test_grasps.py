"""Grasp planning (FGAFD paper, §III.A): geometry of the best grasps, support, seeds,
real meshes, repair of open meshes, and the picture's data."""

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh

from gripopt.common.perturb import make_rng
from gripopt.geometry.part_file import load_part
from gripopt.planning.grasps import plan_grasps
from gripopt.planning.surface import principal_frame
from gripopt.report.grasps import grasps_data, plot_grasps

FINGER = {"finger_width": 0.025, "finger_length": 0.1, "tcp_offset": 0.075}


def box_40_20_10():
    """40 × 20 × 10 mm box lying flat: its 10 mm side is vertical (mesh z)."""
    return trimesh.creation.box([0.04, 0.02, 0.01])


def closing_axis(grasp) -> np.ndarray:
    """(3,) the TCP x axis (closing direction) in the part's mesh frame."""
    return grasp.tcp_from_part[:3, :3][0]


def approach_axis(grasp) -> np.ndarray:
    return grasp.tcp_from_part[:3, :3][2]


def fingertip_clearance(mesh, grasp) -> float:
    """m, from the fingertips to the support plane (the part's far side along z_TCP)."""
    tcp = mesh.vertices @ grasp.tcp_from_part[:3, :3].T + grasp.position
    return float(tcp[:, 2].max() - (FINGER["finger_length"] - FINGER["tcp_offset"]))


def test_principal_frame_of_a_box_is_its_axes_and_extents():
    mesh = box_40_20_10()
    mesh.apply_translation([0.1, 0.2, 0.3])
    frame, extents = principal_frame(mesh)
    np.testing.assert_allclose(frame[:3, 3], [0.1, 0.2, 0.3], atol=1e-12)
    np.testing.assert_allclose(np.abs(frame[:3, :3]), np.eye(3), atol=1e-9)
    assert np.linalg.det(frame[:3, :3]) == pytest.approx(1.0)
    np.testing.assert_allclose(extents, [0.04, 0.02, 0.01], atol=1e-12)


def test_free_box_is_grasped_across_its_thinnest_side():
    """Without a support every approach is open: the 10 mm side is closed on."""
    grasps = plan_grasps(box_40_20_10(), stroke=0.05, support=False, rng=make_rng(0), **FINGER)
    best = grasps[0]
    np.testing.assert_allclose(np.abs(closing_axis(best)), [0, 0, 1], atol=1e-9)
    assert best.width == pytest.approx(0.01, abs=1e-6)
    assert best.quality > 0.99  # the patch centroids are sample means: ~0.1 mm noise
    assert grasps.planning_time > 0


def test_box_on_a_table_is_grasped_from_above_across_its_20_mm_side():
    """With a table under it the gripper comes from above (z_TCP = -z_mesh), so the
    vertical 10 mm side cannot be closed on; the thinnest horizontal side (20 mm) is."""
    mesh = box_40_20_10()
    grasps = plan_grasps(mesh, stroke=0.05, support=True, rng=make_rng(0), **FINGER)
    best = grasps[0]
    np.testing.assert_allclose(approach_axis(best), [0, 0, -1], atol=1e-9)
    np.testing.assert_allclose(np.abs(closing_axis(best)), [0, 1, 0], atol=1e-9)
    assert best.width == pytest.approx(0.02, abs=1e-6)
    # Too small a stroke for 20 mm leaves only ... nothing: 40 mm does not fit either.
    assert plan_grasps(mesh, stroke=0.015, support=True, rng=make_rng(0), **FINGER) == []


def test_cylinder_on_its_side_is_grasped_across_its_diameter():
    mesh = trimesh.creation.cylinder(radius=0.01, height=0.06, sections=64)
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2, [0, 1, 0]))
    best = plan_grasps(mesh, stroke=0.05, support=True, rng=make_rng(0), **FINGER)[0]
    assert abs(closing_axis(best)[0]) < 1e-6  # perpendicular to the axis (mesh x)
    assert best.width == pytest.approx(0.02, abs=2e-4)
    assert best.quality > 0.95


@pytest.mark.parametrize("seed", [0, 1])
def test_no_returned_grasp_reaches_past_the_support(seed):
    for mesh in (box_40_20_10(), trimesh.creation.icosphere(3, radius=0.012)):
        grasps = plan_grasps(mesh, support=True, top_k=10, rng=make_rng(seed), **FINGER)
        assert grasps
        for grasp in grasps:
            assert fingertip_clearance(mesh, grasp) >= 1e-3 - 1e-9


def test_same_seed_same_ranking_other_seed_still_valid():
    mesh = box_40_20_10()
    first, second = (plan_grasps(mesh, rng=make_rng(7), **FINGER) for _ in range(2))
    assert len(first) == len(second) > 0
    for a, b in zip(first, second):
        np.testing.assert_array_equal(a.position, b.position)
        np.testing.assert_array_equal(a.rotation, b.rotation)
        assert a.score == b.score and a.robust_quality == b.robust_quality
    other = plan_grasps(mesh, rng=make_rng(8), **FINGER)
    assert other and all(0 < g.score <= 1 and 0 < g.width < 0.05 for g in other)


def test_top_k_is_diverse():
    grasps = plan_grasps(box_40_20_10(), top_k=8, min_distance=0.005, rng=make_rng(0), **FINGER)
    for i, a in enumerate(grasps):
        for b in grasps[:i]:
            relative = a.tcp_from_part[:3, :3] @ b.tcp_from_part[:3, :3].T
            angle = math.acos(np.clip((np.trace(relative) - 1) / 2, -1, 1))
            assert np.linalg.norm(a.centre - b.centre) >= 0.005 or angle >= math.radians(15)


def test_fragment_has_units():
    grasp = plan_grasps(box_40_20_10(), support=True, rng=make_rng(0), **FINGER)[0]
    fragment = grasp.to_fragment()
    assert set(fragment) == {"position", "rotation", "support"}
    assert all(s.endswith(" mm") for s in fragment["position"])
    assert all(s.endswith(" deg") for s in fragment["rotation"])
    assert fragment["support"] == "table"


def _pybullet_parts():
    import pybullet_data  # ships with pybullet, a core dependency: never skipped

    root = Path(pybullet_data.getDataPath())
    return sorted([*root.glob("objects/*.urdf"), *root.glob("lego/*.urdf")])


@pytest.mark.parametrize("support", [False, True])
def test_pybullet_data_parts_are_planned(support, record_property):
    parts = _pybullet_parts()
    assert parts
    for path in parts:
        mesh = load_part(path)
        assert mesh.is_volume, path
        grasps = plan_grasps(mesh, stroke=0.05, support=support, rng=make_rng(0), **FINGER)
        assert grasps, path
        record_property(f"{path.parent.name}/{path.name} support={support}", grasps.planning_time)


def test_disc_15_mm(record_property):
    disc = trimesh.creation.cylinder(radius=0.0075, height=0.003, sections=64)
    grasps = plan_grasps(disc, stroke=0.024, rng=make_rng(0), **FINGER)
    assert grasps
    record_property("disc planning time", grasps.planning_time)


def _open_box(path: Path) -> Path:
    box = trimesh.creation.box([0.02, 0.02, 0.02])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)  # one side gone
    open_box.export(path)
    return path


def test_an_open_mesh_is_repaired(tmp_path):
    path = _open_box(tmp_path / "open.stl")
    assert not trimesh.load(path).is_watertight
    mesh = load_part(path, units="m")
    assert mesh.is_volume
    assert mesh.volume == pytest.approx(0.02**3, rel=1e-6)


def test_an_open_real_mesh_is_repaired():
    """pybullet's mug.obj (the visual mesh) has 24 open edges."""
    import pybullet_data  # ships with pybullet, a core dependency: never skipped

    mesh = load_part(Path(pybullet_data.getDataPath()) / "objects" / "mug.obj")
    assert mesh.is_volume


def test_an_unrepairable_mesh_is_rejected_with_the_reason():
    """pybullet's lego.obj (the visual mesh; its URDF collides as a box) has edges shared
    by more than two faces and a hollow underside: neither capped nor replaced by its
    hull (3.7 times its volume)."""
    import pybullet_data  # ships with pybullet, a core dependency: never skipped

    path = Path(pybullet_data.getDataPath()) / "lego" / "lego.obj"
    with pytest.raises(ValueError, match=r"lego\.obj' is not a closed solid.*more than two"):
        load_part(path, scale=0.1)


def test_wrong_units_are_named(tmp_path):
    path = _open_box(tmp_path / "box.stl")
    with pytest.raises(ValueError, match="is the file in m but declared as mm"):
        load_part(path, units="mm")
    with pytest.raises(ValueError, match="'units' or 'scale'"):
        load_part(path, units="m", scale=1.0)


def test_grasps_data_draws_the_fingers_at_the_contacts():
    mesh = box_40_20_10()
    grasps = plan_grasps(mesh, support=True, top_k=3, rng=make_rng(0), **FINGER)
    data = grasps_data(mesh, grasps, **FINGER)
    assert data.fingers.shape == (len(grasps), 2, 2, 5, 2)
    assert data.labels == tuple(str(k + 1) for k in range(len(grasps)))
    # Top view of the best grasp (closing along mesh y): the finger faces lie on the
    # box's ±10 mm faces.
    top = data.fingers[0, 0]
    np.testing.assert_allclose(sorted(np.abs(top[:, :, 1]).mean(axis=1)), [10, 10], atol=1e-6)
    # The part as a shaded surface: every triangle on each view, a box's faces lit
    # (facing the view: 1) or edge-on (0); the legend names rank, score and width.
    assert data.triangles.shape == (2, len(mesh.faces), 3, 2)
    assert set(np.round(data.shades.ravel(), 9)) == {0.0, 1.0}
    assert data.legend[0].startswith("1: score ") and data.legend[0].endswith(" mm")
    fig = plot_grasps(data)
    assert len(fig.axes) == 2
    assert [t.get_text() for t in fig.legends[0].get_texts()][1:] == list(data.legend)


def test_a_part_far_wider_than_the_stroke_is_never_pinched_at_one_point():
    """A 200 mm cube only dips a corner into the fingers' footprint: no grasp may close
    both fingers on one point (width 0)."""
    from gripopt.planning.close import MIN_WIDTH

    cube = trimesh.creation.box(extents=(0.2, 0.2, 0.2))
    grasps = plan_grasps(cube, stroke=0.05, top_k=20, rng=make_rng(0), **FINGER)
    assert all(grasp.width >= MIN_WIDTH for grasp in grasps)


def diamond_prism(flank_deg: float = 35.0):
    """A prism 30 mm long along y whose xz section is a flat hexagon 40 mm wide at its
    waist (z = 0) and 10 mm high, each of its four flanks leaning ``flank_deg`` from the
    vertical: pinched along x, flat fingers meet the flanks at the waist, whose normals
    lie ``flank_deg`` off the closing direction; its top and bottom (along z) and its
    ends (along y) are parallel faces."""
    height = 0.005
    half_top = 0.02 - height * math.tan(math.radians(flank_deg))
    section = [
        (-0.02, 0.0),
        (-half_top, -height),
        (half_top, -height),
        (0.02, 0.0),
        (half_top, height),
        (-half_top, height),
    ]
    return trimesh.convex.convex_hull(
        np.array([(x, y, z) for x, z in section for y in (-0.015, 0.015)])
    )


def across_the_flanks(grasp) -> bool:
    return abs(closing_axis(grasp)[0]) > 0.9


def test_a_grasp_outside_the_friction_cone_ranks_below_one_inside_it():
    """At μ 1 (a 45° cone) the pinch across the 35° flanks can hold: it is planned, below
    the grasps on parallel faces, its cone angles the flanks' (the closing directions
    are rolled in steps of 30° and tilted by the PCA frame: a few degrees off); at μ 0.5
    (26.6°) it is squeezed out: rejected and counted, and every grasp returned closes
    inside both cones."""
    mesh = diamond_prism(35.0)
    grippy = plan_grasps(mesh, stroke=0.05, **FINGER, top_k=300, friction=1.0, rng=make_rng(0))
    flanks = [g for g in grippy if across_the_flanks(g)]
    assert flanks and not across_the_flanks(grippy[0])
    assert grippy.index(flanks[0]) > 10
    assert all(35.0 - 2.0 <= a <= 35.0 + 3.0 for a in np.degrees(flanks[0].cone_angles))
    assert flanks[0].friction_margin == pytest.approx(math.atan(1.0) - flanks[0].cone_angles.max())

    slippery = plan_grasps(mesh, stroke=0.05, **FINGER, top_k=300, friction=0.5, rng=make_rng(0))
    assert slippery and not any(across_the_flanks(g) for g in slippery)
    assert slippery.n_outside_cone > grippy.n_outside_cone
    assert all(g.friction_margin > 0 for g in slippery)
    assert all(max(g.cone_angles) <= math.atan(0.5) for g in slippery)


def test_cone_and_wedge_angles_of_known_faces():
    from gripopt.planning.close import cone_angles, wedge_angle

    tilt = math.radians(30.2)  # the bevel gear's flanks
    left = np.array([[-math.cos(tilt), 0.0, math.sin(tilt)]])
    right = np.array([[math.cos(tilt), 0.0, math.sin(tilt)]])
    assert np.degrees(cone_angles(np.array([1.0, 0.0, 0.0]), left, right)) == pytest.approx(
        np.array([[30.2, 30.2]])
    )
    assert np.degrees(wedge_angle(left, right)) == pytest.approx([60.4])
    assert np.degrees(wedge_angle(left, -left)) == pytest.approx([0.0], abs=1e-6)


def test_the_friction_test_uses_the_tasks_mu():
    from gripopt.planning.grasps import plan_for_task
    from gripopt.task import load_task
    from tests.conftest import MAGNET

    assert plan_for_task(load_task(MAGNET, ["object.friction=0.3"]), top_k=1).friction == 0.3
