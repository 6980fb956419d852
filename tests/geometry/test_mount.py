"""The jaw interface (``gripper.mount``): declared like every task field, cut into the
printed fingers where it says, infeasible where the finger leaves it no room, and never
a change to a trial."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import trimesh
import yaml

import gripopt
from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.finger_files import finger_meshes
from gripopt.evaluation.fingers import FingerBuilder
from gripopt.evaluation.parallel import Executor
from gripopt.geometry.finger import flat_finger
from gripopt.geometry.mesh import to_manifold
from gripopt.geometry.mount import Hole, mount_problems, mounted_mesh
from gripopt.part_shaped.stage1 import SMSError
from gripopt.task import MOUNT_PRESETS, TaskError, load_task
from tests.conftest import MAGNET, ROOT

TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"

M5 = "gripper.mount=generic_m5"
#: The magnet task's fingers without their mount (the task names generic_m5).
NO_MOUNT = "gripper.mount={holes: []}"
#: A slot whose base-side wall is flat (α1 = 180°): it removes the face layer 6 mm deep
#: from the slot down to the finger's base, through the counterbores of generic_m5.
SLOT_TO_THE_BASE = "d=6mm,w=0mm,alpha1=180deg,alpha2=60deg"


def _hole_loops(mesh: trimesh.Trimesh, x: float) -> list[tuple[np.ndarray, float]]:
    """(centre (y, z), mean radius) of every closed loop of the section of ``mesh`` at
    the plane x = ``x`` that is not the outline: the holes, in the mesh's unit."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    segments = trimesh.intersections.mesh_plane(mesh, (1.0, 0.0, 0.0), (x, 0.0, 0.0))
    ends = np.round(segments.reshape(-1, 3)[:, 1:], 9)
    points, index = np.unique(ends, axis=0, return_inverse=True)
    pairs = index.reshape(-1, 2)
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(points), len(points))
    )
    _, labels = connected_components(graph, directed=False)
    loops = []
    for label in np.unique(labels):
        yz = points[labels == label]
        if np.ptp(yz[:, 0]) < 20:  # narrower than the finger's 25 mm width: a hole
            centre = yz.mean(axis=0)
            loops.append((centre, float(np.linalg.norm(yz - centre, axis=1).mean())))
    return sorted(loops, key=lambda loop: loop[0][1])


def test_the_presets_are_there_and_read_like_a_task_field():
    assert MOUNT_PRESETS == ("generic_m4", "generic_m5")
    mount = load_task(MAGNET, [M5]).gripper.mount
    assert mount.axis == "x" and mount.origin == "base"
    assert [hole.at for hole in mount.holes] == [(0.0, 0.010), (0.0, 0.025)]
    assert mount.holes[0].diameter == pytest.approx(5.5e-3)
    assert mount.holes[0].counterbore.diameter == pytest.approx(9.5e-3)
    assert load_task(MAGNET).gripper.mount == mount  # the bundled task bolts on with it
    assert load_task(MAGNET, [NO_MOUNT]).gripper.mount.is_empty


def test_a_mount_follows_set_and_merges_into_a_preset(tmp_path):
    task = load_task(MAGNET, [M5, "gripper.mount.origin=tcp", "gripper.min_wall=2 mm"])
    assert task.gripper.mount.origin == "tcp" and len(task.gripper.mount.holes) == 2
    # a mapping merges into the preset the task names, field by field
    merged = load_task(MAGNET, ["gripper.mount={origin: tcp}"]).gripper.mount
    assert merged.origin == "tcp" and merged.holes == task.gripper.mount.holes
    assert task.gripper.min_wall == pytest.approx(2e-3)
    # the resolved document records the preset's holes, not its name
    assert task.raw["gripper"]["mount"]["holes"][0]["diameter"] == "5.5 mm"
    own = tmp_path / "my_mount.yaml"
    own.write_text("axis: z\nholes:\n  - {at: [-10 mm, 0 mm], diameter: 4 mm, depth: 12 mm}\n")
    mount = load_task(MAGNET, [f"gripper.mount={own}"]).gripper.mount
    assert mount.axis == "z" and mount.holes[0].depth == pytest.approx(0.012)


@pytest.mark.parametrize(
    "override, message",
    [
        ("gripper.mount=generic_m6", "did you mean 'generic_m5'?"),
        ("gripper.mount.holes=[{at: [0, 0.01], diamter: 5 mm}]", "did you mean 'diameter'?"),
        ("gripper.mount.axis=y", "gripper.mount.axis must be one of 'x', 'z'"),
        ("gripper.mount={axis: z, holes: [{at: [0, 0], diameter: 4 mm}]}", "needs its depth"),
        (
            "gripper.mount.holes=[{at: [0, 0.01], diameter: 5 mm, depth: 5 mm, "
            "counterbore: {diameter: 9 mm, depth: 2 mm}}]",
            "this hole is blind",
        ),
        (
            "gripper.mount.holes=[{at: [0, 0.01], diameter: 5 mm, "
            "counterbore: {diameter: 4 mm, depth: 2 mm}}]",
            "must be larger than the hole's",
        ),
        ("gripper.mount.holes=[{at: [0 mm], diameter: 5 mm}]", "must be a list of 2 length"),
        ("gripper.mount.holes=3", "must be a list of mappings (at, diameter, depth, counterbore)"),
        ("gripper.min_wall=0 mm", "gripper.min_wall must be in the range (0 mm"),
    ],
)
def test_a_bad_mount_is_a_clear_error(override, message):
    with pytest.raises(TaskError, match="magnet.yaml") as error:
        load_task(MAGNET, [override])
    assert message in str(error.value)


def test_a_bad_mount_exits_2_without_a_traceback(capsys):
    assert main(["evaluate", str(MAGNET), "--set", "gripper.mount=generic_m6"]) == 2
    err = capsys.readouterr().err
    assert "generic_m6" in err and "Traceback" not in err


def test_the_holes_are_where_the_mount_says_on_the_written_stl(tmp_path):
    result = gripopt.export(MAGNET, design="d=5mm,w=1mm", out=tmp_path, overrides=[M5])
    left = trimesh.load(tmp_path / "left.stl")  # mm
    right = trimesh.load(tmp_path / "right.stl")
    assert left.is_watertight and right.is_watertight
    # generic_m5: Ø5.5 mm at 10 and 25 mm from the base (z = -75 mm), counterbored
    # Ø9.5 mm x 5.5 mm deep at the inner face (x = 0)
    for x, radius in ((-12.0, 2.75), (-2.0, 4.75)):
        loops = _hole_loops(left, x)
        assert len(loops) == 2
        for (centre, measured), z in zip(loops, (-65.0, -50.0)):
            np.testing.assert_allclose(centre, (0.0, z), atol=1e-6)
            # a 64-gon's corners on the circle: its mean radius is within 0.1 % below
            assert radius * 0.999 < measured <= radius + 1e-9
    # the right finger is the left one turned 180° about z, its holes with it
    loops = _hole_loops(right, 12.0)
    np.testing.assert_allclose([c for c, _ in loops], [(0.0, -65.0), (0.0, -50.0)], atol=1e-6)
    # the volume removed is that of the holes (prisms of 64-gons), exactly
    unmounted = (
        gripopt.export(MAGNET, design="d=5mm,w=1mm", overrides=[NO_MOUNT]).geometry.volume * 1e9
    )
    area = lambda r: 0.5 * 64 * r**2 * math.sin(2 * math.pi / 64)  # noqa: E731
    holes = 2 * (area(2.75) * (20.0 - 5.5) + area(4.75) * 5.5)
    assert unmounted - left.volume == pytest.approx(holes, rel=1e-6)  # float32 STL
    sheet = yaml.safe_load((tmp_path / "print_sheet.yaml").read_text())
    assert sheet["files"]["left.stl"]["orientation"] == "-x down"
    assert sheet["files"]["right.stl"]["orientation"] == "+x down"
    assert sheet["files"]["left.stl"]["mass"] == pytest.approx(left.volume * 1e-9 * 1010.0)
    assert any(line.startswith("print: left.stl: watertight") for line in result.printability)


def test_a_slot_that_reaches_a_hole_is_infeasible_and_says_why(tmp_path, capsys):
    task = load_task(MAGNET, [M5])
    builder = FingerBuilder(task)
    reaching = gripopt.task.parse_design_values(SLOT_TO_THE_BASE, task)
    problem = builder.build_problem(reaching)
    assert problem.startswith(
        "the mount does not fit: the finger's cutout or cavity breaks "
        "into hole 1 (Ø5.5 mm at y 0 mm, z -65 mm)"
    )
    assert builder.build_problem(gripopt.task.parse_design_values("d=6mm", task)) is None
    # in a search: f = 0, unsimulated, the reason in history.csv (auto search, 2 trials)
    from gripopt.search.run import StoredEvaluations
    from gripopt.search.store import Store

    with Store(tmp_path) as store, Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=2)
        stored = StoredEvaluations(task, store)
        [(f, _)] = stored.evaluate(evaluator, [reaching.values()])
        document = store.get_evaluation(evaluator.key(reaching))
    assert f == 0.0 and stored.n_infeasible == 1 and stored.n_simulated == 0
    assert "breaks into hole 1" in document["infeasible"]
    # the task's own design: exit 2 with the reason
    assert (
        main(["evaluate", str(MAGNET), "--set", M5, "--design", SLOT_TO_THE_BASE, "--trials", "1"])
        == 2
    )
    assert "breaks into hole 1" in capsys.readouterr().err


def test_min_wall_around_a_hole_and_in_a_thin_design(tmp_path):
    # B = 12 mm: the Ø9.5 mm counterbores leave 1.25 mm to the sides, under 1.5 mm
    task = load_task(MAGNET, [M5, "finger.B=12 mm"])
    problem = FingerBuilder(task).build_problem(task.design)
    assert (
        "leaves 1.25 mm of wall to the finger's y = -6 mm face, less than min_wall (1.5 mm)"
        in problem
    )
    assert (
        FingerBuilder(load_task(MAGNET, [M5, "finger.B=12.6 mm"])).build_problem(
            task.design.with_values({"B": 0.0126})
        )
        is None
    )
    # a known thin design: a finger 11 mm thick with a 10 mm slot keeps a 1 mm wall
    result = gripopt.export(
        MAGNET,
        design="d=10mm,w=4mm,alpha1=60deg,alpha2=60deg",
        out=tmp_path,
        overrides=["gripper.finger_thickness=11 mm"],
    )
    warnings = [line for line in result.printability if line.startswith("warning:")]
    assert any("thinnest wall 1.00 mm, below the 1.5 mm minimum" in line for line in warnings)
    sheet = yaml.safe_load((tmp_path / "print_sheet.yaml").read_text())
    assert sheet["files"]["left.stl"]["thinnest_wall"] == pytest.approx(1e-3, abs=1e-6)


def test_the_geometry_checks_each_rule():
    body = flat_finger(0.1, 0.025, 0.02, 0.075).left
    through = Hole("hole 1", "x", (0.0, -0.065), 0.005)
    assert mount_problems(body, [through], 1.5e-3, (-0.01, 0.01)) == []
    # in the part's contact range: it would change a contact surface
    [problem] = mount_problems(
        body, [Hole("hole 1", "x", (0.0, 0.0), 0.005)], 1.5e-3, (-0.01, 0.01)
    )
    assert "opens on the inner face where the part can touch it" in problem
    # blind from the outer face: it never reaches the inner face
    blind = Hole("hole 1", "x", (0.0, 0.0), 0.005, depth=0.01)
    assert mount_problems(body, [blind], 1.5e-3, (-0.01, 0.01)) == []
    assert (
        "leaves less than min_wall"
        in mount_problems(body, [dataclasses.replace(blind, depth=0.019)], 1.5e-3)[0]
    )
    # two holes too close
    [problem] = mount_problems(body, [through, Hole("hole 2", "x", (0.0, -0.059), 0.005)], 1.5e-3)
    assert "leave 1 mm of wall between them" in problem
    # along z, into the base end: a blind hole of the asked depth
    into_base = Hole("hole 1", "z", (-0.01, 0.0), 0.004, depth=0.012)
    mounted = mounted_mesh(body, [into_base])
    assert mounted.is_watertight
    removed = body.volume - mounted.volume
    polygon = 0.5 * 64 * 0.002**2 * math.sin(2 * math.pi / 64)
    assert removed == pytest.approx(polygon * 0.012, rel=1e-9)


def test_the_sms_base_is_mounted_too(tmp_path):
    mount = "gripper.mount={axis: x, origin: base, holes: [{at: [0 mm, 8 mm], diameter: 3.4 mm}]}"
    result = gripopt.sms(TRAPEZOID, out=tmp_path, overrides=[mount])
    builder = FingerBuilder(result.task)
    plain = finger_meshes(result.geometry)
    mounted = finger_meshes(result.geometry, builder.holes)
    polygon = 0.5 * 64 * 1.7e-3**2 * math.sin(2 * math.pi / 64)
    for name in ("left_base.stl", "right_base.stl"):
        written = trimesh.load(tmp_path / name)
        assert written.is_watertight
        # manifold3d's volumes: the booleans' own (trimesh's differs by ~0.2 mm³ on an
        # SMS base, whose cavity leaves slivers that manifold3d merges on import)
        before, after = (to_manifold(meshes[name]).volume() for meshes in (plain, mounted))
        thickness = np.ptp(plain[name].bounds[:, 0])
        assert before - after == pytest.approx(polygon * thickness, rel=1e-9)
        assert written.volume * 1e-9 == pytest.approx(after, rel=1e-5)
    # the inserts carry no mount
    assert mounted["left_insert.stl"] is plain["left_insert.stl"]
    # the generic M4 pattern opens where this short finger touches the part: a clear error
    with pytest.raises(SMSError, match="opens on the inner face"):
        gripopt.sms(TRAPEZOID, overrides=["gripper.mount=generic_m4"])


def test_the_trials_of_a_design_with_and_without_a_mount_are_identical():
    design = "d=5mm,w=1mm,alpha1=75deg,alpha2=55deg"
    records = []
    for overrides in ([NO_MOUNT], [M5]):
        task = load_task(MAGNET, overrides)
        with Executor(n_jobs=1) as executor:
            evaluator = Evaluator(task, executor, n_trials=3)
            evaluation = evaluator.evaluate(gripopt.task.parse_design_values(design, task))
        records.append([dataclasses.replace(r, wall_time=0.0) for r in evaluation.records])
        objective = evaluation.objective
    assert records[0] == records[1]
    assert objective > 0


def test_a_hole_off_the_centre_line_turns_with_the_right_finger(tmp_path):
    mount = "gripper.mount={axis: x, origin: base, holes: [{at: [5 mm, 10 mm], diameter: 4 mm}]}"
    gripopt.export(MAGNET, design="d=5mm,w=1mm", out=tmp_path, overrides=[mount])
    [(left, _)] = _hole_loops(trimesh.load(tmp_path / "left.stl"), -10.0)
    [(right, _)] = _hole_loops(trimesh.load(tmp_path / "right.stl"), 10.0)
    np.testing.assert_allclose(left, (5.0, -65.0), atol=1e-6)
    np.testing.assert_allclose(right, (-5.0, -65.0), atol=1e-6)  # (x, y, z) -> (-x, -y, z)


@pytest.mark.parametrize("rotation", ["[0 deg, 0 deg, 0 deg]", "[90 deg, 0 deg, 30 deg]"])
def test_the_contact_range_holds_the_part_in_every_trial(rotation):
    """The z range a hole may not open in holds the part's vertices at every pose of the
    trial set and of the robustness set, as the simulator places them (grasp @ delta)."""
    from gripopt.common.poses import matrix_from_delta, matrix_from_xyz_angles

    task = load_task(
        MAGNET,
        [f"grasp.rotation={rotation}", "uncertainty.bounds.z=3 mm", "uncertainty.bounds.Ry=20 deg"],
    )
    low, high = FingerBuilder.of(task).contact_z_range
    grasp = matrix_from_xyz_angles(task.grasp.position, task.grasp.rotation)
    vertices = np.c_[task.part.vertices, np.ones(len(task.part.vertices))]
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, with_robustness=True)
    zs = [
        (vertices @ (grasp @ matrix_from_delta(delta)).T)[:, 2]
        for trials in (evaluator.trials, evaluator.robustness_trials)
        for delta in trials.deltas
    ]
    assert low <= min(z.min() for z in zs) and max(z.max() for z in zs) <= high
    # and it is not far wider than they are (the bound is tight to a few mm)
    assert high - max(z.max() for z in zs) < 0.01
