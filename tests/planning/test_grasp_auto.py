"""`gripopt plan` and `grasp: auto` on real meshes (pybullet_data), end to end."""

import os
from pathlib import Path

import pybullet_data
import pytest
import yaml

from gripopt.cli import main
from gripopt.jobs._run_files import RESOLVED_TASK
from gripopt.search.store import Store

MUG = os.path.join(pybullet_data.getDataPath(), "objects", "mug.urdf")
MUG_COLLISION = os.path.join(pybullet_data.getDataPath(), "objects", "mug_col.obj")


def test_plan_a_urdf_writes_grasp_fragments_and_a_picture(tmp_path, capsys):
    out, picture = tmp_path / "grasps.yaml", tmp_path / "grasps.png"
    assert main(["plan", MUG, "--top", "3", "--out", str(out), "--plot", str(picture)]) == 0
    printed = capsys.readouterr().out
    assert "design process time" in printed
    grasps = yaml.safe_load(out.read_text())["grasps"]
    assert 1 <= len(grasps) <= 3
    assert [g["rank"] for g in grasps] == list(range(1, len(grasps) + 1))
    assert {"position", "rotation", "support"} <= set(grasps[0]["grasp"])
    assert picture.read_bytes()[:4] == b"\x89PNG"


def test_plan_of_a_missing_part_is_a_clear_error(tmp_path, capsys):
    assert main(["plan", str(tmp_path / "nothing.stl")]) == 2
    assert "not found" in capsys.readouterr().err


@pytest.fixture
def mug_task(tmp_path):
    """A task on pybullet_data's mug (its URDF's collision mesh, scale 1), grasp: auto."""
    task = {
        "name": "mug",
        "object": {"mesh": MUG_COLLISION, "units": "m", "mass": "300 g", "friction": 0.6},
        "gripper": {"stroke": "160 mm", "max_force": "40 N"},
        "grasp": "auto",
        "uncertainty": {"bounds": {"x": "1 mm", "z": "1 mm"}},
        "finger": {"family": "flat", "B": {"min": "15 mm", "max": "30 mm"}},
        "evaluation": {"n_trials": 2, "motion_distance": 0, "hold_time": "0.05 s"},
        "optimizer": {"n_points": 2, "max_passes": 1},
    }
    path = tmp_path / "mug.yaml"
    path.write_text(yaml.safe_dump(task, sort_keys=False))
    return path


def test_optimize_with_grasp_auto_runs_end_to_end(mug_task, tmp_path, capsys):
    out = tmp_path / "results"
    code = main(["optimize", str(mug_task), "--out", str(out), "--jobs", "2"])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "grasp: auto ->" in captured.err
    with Store(out) as store:
        (run,) = store.runs()
    with open(os.path.join(run["run_dir"], RESOLVED_TASK)) as handle:
        resolved = yaml.safe_load(handle)
    # The planned grasp is recorded in place of `auto`.
    assert isinstance(resolved["grasp"], dict) and "position" in resolved["grasp"]
    assert resolved["grasp"].get("mode", "given") == "given"
    # The chosen pose is in the report's summary.
    report = (Path(run["run_dir"]) / "report.html").read_text()
    assert "(planned: grasp: auto)" in report
    assert "warning: the planned grasp" not in captured.err  # the mug is held


def test_grasp_auto_warns_when_the_reference_grasp_is_not_held(mug_task, capsys):
    # 10 mN cannot hold a 300 g mug: said before any trial set is simulated.
    args = [
        "evaluate",
        str(mug_task),
        "--trials",
        "1",
        "--jobs",
        "1",
        "--set",
        "gripper.max_force=0.01 N",
    ]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "warning: the planned grasp's reference trial (variant 0) ends 'failure'" in err


def test_the_planned_grasp_does_not_follow_the_trial_sets_seed(magnet_document, write_task):
    from gripopt.planning.grasps import with_planned_grasp
    from gripopt.task import load_task

    magnet_document["grasp"] = "auto"
    poses = set()
    for seed in (1, 2, 99):
        magnet_document["evaluation"]["seed"] = seed
        task, _ = with_planned_grasp(load_task(write_task(magnet_document)))
        poses.add((task.grasp.position, task.grasp.rotation))
    assert len(poses) == 1


def test_planned_grasp_holds_the_part_at_the_tcp_not_the_fingertips(magnet_document, write_task):
    """With equal contact quality, the grasp at the TCP (where a cutout sits) wins."""
    from gripopt.planning.grasps import with_planned_grasp
    from gripopt.task import load_task

    magnet_document["grasp"] = "auto"
    task, planned = with_planned_grasp(load_task(write_task(magnet_document)))
    assert planned is not None and task.grasp.mode == "given"
    assert abs(task.grasp.position[2]) < 2e-3  # m, along the approach
    assert planned.width == pytest.approx(0.015, abs=5e-4)  # across the Ø15 mm disc


def test_grasp_auto_warns_on_a_low_planning_score(mug_task, capsys, monkeypatch):
    import gripopt.planning.grasps

    monkeypatch.setattr(gripopt.planning.grasps, "LOW_SCORE", 1.0)  # every score is below 1
    assert main(["evaluate", str(mug_task), "--trials", "1", "--jobs", "1"]) == 0
    err = capsys.readouterr().err
    assert "warning: the planned grasp scores" in err and "below 1.0" in err
    assert f"gripopt plan {mug_task} --plot grasps.png" in err


def test_the_planned_grasps_check_and_the_job_share_one_finger_builder(monkeypatch):
    """Stage 1 and the start design's fingers are computed once per task: the check of
    the planned grasp and the job ask the task's one builder (FingerBuilder.of)."""
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.evaluation.parallel import Executor
    from gripopt.jobs._base import warn_if_reference_not_held
    from gripopt.task import load_task
    from tests.conftest import ROOT

    task = load_task(ROOT / "tasks" / "trapezoid_eol.yaml", ["evaluation.n_trials=1"])
    stages = []
    original = FingerBuilder._sms_stage
    monkeypatch.setattr(
        FingerBuilder, "_sms_stage", lambda self: stages.append(self) or original(self)
    )
    warn_if_reference_not_held(task)
    builder = FingerBuilder.of(task)
    start = builder.stage1_design(task.design)
    assert start in builder._geometries  # the check simulated stage 1's design
    with Executor(n_jobs=1) as executor:
        assert Evaluator(task, executor).fingers is builder
    assert len(stages) == 1
    # kept on the task, out of its pickle, and gone with it
    import gc
    import pickle
    import weakref

    assert "_finger_builder" not in pickle.loads(pickle.dumps(task)).__dict__
    gone = weakref.ref(builder)
    del task, builder
    stages.clear()  # the counter's own references
    gc.collect()
    assert gone() is None
