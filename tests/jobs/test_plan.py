"""The jobs of ``plan``, ``calibrate``, ``measure`` and ``bench``: each called directly
gives the files, numbers and text of its command on the same inputs."""

import json
import math
import shutil

import numpy as np
import pytest
import yaml

from gripopt.cli import main
from gripopt.jobs._base import GripoptWarning, JobError
from gripopt.jobs.bench import BenchResult, bench, bench_script
from gripopt.jobs.camera import CalibrationResult, MeasurementResult, calibrate, measure
from gripopt.jobs.plan import PlanResult, plan
from tests.conftest import MAGNET, ROOT

MAGNET_STL = ROOT / "tasks" / "meshes" / "magnet.stl"
CAMERA_DATA = ROOT / "tests" / "data" / "camera"


def _timeless(text: str) -> str:
    """Printed text without the planning's wall time (the one number that varies)."""
    import re

    return re.sub(r"design process time [0-9.]+ s", "design process time X s", text)


# ---------------------------------------------------------------------------------------
# plan


def test_plan_of_a_mesh_gives_the_cli_files_and_text(tmp_path, capsys):
    cli_out = tmp_path / "cli" / "grasps.yaml"
    argv = ["plan", str(MAGNET_STL), "--units", "mm", "--support", "table", "--top", "3"]
    assert main([*argv, "--out", str(cli_out)]) == 0
    printed = capsys.readouterr().out

    job_out = tmp_path / "job" / "grasps.yaml"
    result = plan(MAGNET_STL, units="mm", support="table", top_k=3, out=job_out)
    assert isinstance(result, PlanResult) and len(result) == 3
    assert result.files == (job_out,)
    assert job_out.read_bytes() == cli_out.read_bytes()
    assert _timeless(result.summary()) + "\n" == _timeless(printed).replace(
        str(cli_out), str(job_out)
    )
    assert _timeless(repr(result)) == _timeless(result.summary())
    document = yaml.safe_load(job_out.read_text())
    assert [g["grasp"] for g in document["grasps"]] == [g.to_fragment() for g in result]

    again = tmp_path / "again.yaml"
    assert result.write(again) == [again]
    assert again.read_bytes() == job_out.read_bytes()

    (rows,) = result.tables().values()
    assert [row["rank"] for row in rows] == [1, 2, 3]
    for row, grasp in zip(rows, result):
        assert row["score"] == grasp.score and row["width"] == grasp.width  # m
        assert [row["x"], row["y"], row["z"]] == pytest.approx(list(grasp.position))
        assert [row["Rx"], row["Ry"], row["Rz"]] == pytest.approx(list(grasp.rotation))
        assert row["support"] == "table"


def test_plan_of_a_task_writes_the_cli_yaml_and_picture(tmp_path, capsys):
    cli = tmp_path / "cli"
    argv = ["plan", str(MAGNET), "--top", "2", "--set", "finger.B=20 mm"]
    assert main([*argv, "--out", str(cli / "g.yaml"), "--plot", str(cli / "g.png")]) == 0
    printed = capsys.readouterr().out
    job = tmp_path / "job"
    result = plan(
        MAGNET, top_k=2, overrides=["finger.B=20 mm"], out=job / "g.yaml", plot=job / "g.png"
    )
    assert result.finger_width == pytest.approx(0.020)
    assert result.files == (job / "g.yaml", job / "g.png")
    for name in ("g.yaml", "g.png"):
        assert (job / name).read_bytes() == (cli / name).read_bytes()
    assert _timeless(result.summary()) + "\n" == _timeless(printed).replace(str(cli), str(job))
    written = [f"wrote {job / 'g.yaml'}", f"wrote {job / 'g.png'}"]
    assert result.summary().splitlines()[-2:] == written


def test_a_planned_grasp_becomes_a_task_file_that_loads(tmp_path, magnet_document, write_task):
    from gripopt.task import load_task

    result = plan(MAGNET, top_k=2)
    assert result.files == () and result.best is result.grasp(1) is result[0]
    fragment = result.task_fragment(rank=2)
    assert fragment == {"grasp": result[1].to_fragment()}
    magnet_document.update(fragment)
    task = load_task(write_task(magnet_document))
    assert task.grasp.position == pytest.approx(tuple(result[1].position), abs=1e-6)
    assert task.grasp.rotation == pytest.approx(tuple(result[1].rotation), abs=1e-5)
    with pytest.raises(JobError, match="the ranks are 1 to 2"):
        result.task_fragment(rank=3)


def test_plan_refuses_bad_values_and_outputs_before_planning(tmp_path):
    with pytest.raises(ValueError, match="--top must be in the range"):
        plan(MAGNET, top_k=0)
    with pytest.raises(ValueError, match="--scale must be in the range"):
        plan(MAGNET_STL, scale=-1.0)
    (tmp_path / "folder.yaml").mkdir()
    with pytest.raises(JobError, match="--out .*is a directory"):
        plan(MAGNET, out=tmp_path / "folder.yaml")
    with pytest.raises(JobError, match="part file not found"):
        plan(tmp_path / "nothing.stl")


def test_plan_without_a_feasible_grasp_says_what_it_tried(monkeypatch, capsys):
    from gripopt.planning import grasps as planning

    def none_feasible(mesh, **kwargs):
        return planning.GraspList([], planning_time=0.1, step=1e-3, n_candidates=120, n_feasible=0)

    monkeypatch.setattr(planning, "plan_grasps", none_feasible)
    assert main(["plan", str(MAGNET_STL), "--units", "mm"]) == 2
    captured = capsys.readouterr()
    assert captured.out == (
        "0 grasps of magnet.stl from 0 feasible of 120 candidates; design process time 0.10 s; "
        "friction test at μ 0.5 (atan μ = 26.6°)\n"
    )
    assert "no feasible grasp of magnet.stl for a 50 mm stroke" in captured.err
    with pytest.raises(JobError, match="no feasible grasp of magnet.stl"):
        plan(MAGNET_STL, units="mm")


# ---------------------------------------------------------------------------------------
# calibrate and measure


@pytest.fixture(scope="module")
def bundled(tmp_path_factory):
    """The bundled photographs in a writable folder, the trials file naming the task."""
    folder = tmp_path_factory.mktemp("camera") / "camera"
    shutil.copytree(CAMERA_DATA, folder)
    trials = folder / "trials" / "trials.yaml"
    document = yaml.safe_load(trials.read_text())
    document["task"] = str(MAGNET)
    trials.write_text(yaml.safe_dump(document, sort_keys=False))
    return folder


@pytest.fixture(scope="module")
def views(bundled):
    return sorted(str(p) for p in (bundled / "calibration").glob("*.jpg"))


def test_calibrate_gives_the_cli_camera_file_and_text(bundled, views, tmp_path, capsys):
    blank = tmp_path / "blank.jpg"
    shutil.copy(bundled / "trials" / "reference.jpg", blank)  # no chessboard in it
    cli_out = tmp_path / "cli.yaml"
    argv = ["calibrate", *views, str(blank), "--board", "9x6", "--square", "25mm"]
    assert main([*argv, "--out", str(cli_out)]) == 0
    captured = capsys.readouterr()

    job_out = tmp_path / "job.yaml"
    with pytest.warns(GripoptWarning, match="blank.jpg: the 9x6 board not found") as caught:
        result = calibrate([*views, blank], board="9x6", square="25mm", out=job_out)
    assert isinstance(result, CalibrationResult)
    assert job_out.read_bytes() == cli_out.read_bytes()
    assert result.summary() + "\n" == captured.out.replace(str(cli_out), str(job_out))
    assert captured.err == "".join(f"warning: {w.message}\n" for w in caught)
    assert result.skipped == (str(blank),) and len(result.views) == len(views)
    fx, fy = result.focal_length
    assert fx == pytest.approx(900.0, rel=0.01) and fy == pytest.approx(900.0, rel=0.01)
    rows = result.tables()["views"]
    assert [row["image"] for row in rows] == list(result.views)
    assert max(row["reprojection_error"] for row in rows) < 1.0  # px
    again = tmp_path / "again.yaml"
    assert result.write(again) == [again] and again.read_bytes() == job_out.read_bytes()
    # a length in metres, as the camera function takes it, gives the same camera
    same = calibrate(views, square=0.025)
    assert np.allclose(same.camera_matrix, result.camera_matrix)


def _same_rows(a, b) -> bool:
    """Rows equal, NaN equal to NaN."""

    def same(x, y):
        return (
            isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y)
        ) or x == y

    return len(a) == len(b) and all(
        r.keys() == q.keys() and all(same(r[k], q[k]) for k in r) for r, q in zip(a, b)
    )


def _measure_argv(camera, trials, out):
    return [
        "measure",
        "--camera",
        str(camera),
        "--marker",
        "10mm",
        "--trials",
        str(trials),
        "--out",
        str(out),
    ]


def test_measure_gives_the_cli_csv_and_text(bundled, views, tmp_path, capsys):
    camera = calibrate(views, out=tmp_path / "camera.yaml")
    trials = bundled / "trials" / "trials.yaml"
    cli_out = tmp_path / "cli.csv"
    assert main(_measure_argv(tmp_path / "camera.yaml", trials, cli_out)) == 0
    printed = capsys.readouterr().out

    job_out = tmp_path / "job.csv"
    result = measure(trials, tmp_path / "camera.yaml", marker="10mm", out=job_out)
    assert isinstance(result, MeasurementResult) and result.files == (job_out,)
    assert job_out.read_bytes() == cli_out.read_bytes()
    assert result.summary() + "\n" == printed.replace(str(cli_out), str(job_out))
    assert [t.outcome for t in result.trials] == ["success", "misaligned", "failure", "failure"]
    assert result.undetermined == () and result.problems == []

    rows = result.tables()["trials"]
    assert [row["outcome"] for row in rows] == [t.outcome for t in result.trials]
    assert rows[3]["axis"] == "Rz" and rows[3]["offset"] == pytest.approx(math.radians(10))
    assert rows[0]["position_error_close"] == result.trials[0].position_error_close  # m
    # the calibration's result serves as the camera (only the CSV's camera name differs)
    in_memory = measure(trials, camera, marker=0.010)
    assert in_memory.files == ()
    assert _same_rows(in_memory.tables()["trials"], rows)
    assert in_memory.csv_text().splitlines()[1:] == result.csv_text().splitlines()[1:]


def test_an_undetermined_trial_is_named_by_the_job_and_the_cli(bundled, views, tmp_path, capsys):
    import cv2

    folder = tmp_path / "camera"
    shutil.copytree(bundled, folder)
    cv2.imwrite(str(folder / "trials" / "trial2_motion.jpg"), np.full((600, 800), 90, np.uint8))
    calibrate(views, out=tmp_path / "camera.yaml")
    trials = folder / "trials" / "trials.yaml"
    assert main(_measure_argv(tmp_path / "camera.yaml", trials, tmp_path / "cli.csv")) == 2
    err = capsys.readouterr().err
    result = measure(trials, tmp_path / "camera.yaml", marker="10mm", out=tmp_path / "job.csv")
    assert [t.plan.trial_id for t in result.undetermined] == ["2"]
    (problem,) = result.problems
    assert "trial 2" in problem and "trial2_motion.jpg" in problem
    assert err == f"gripopt measure: {problem}\n"
    assert (tmp_path / "job.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()


# ---------------------------------------------------------------------------------------
# bench


def _figures(kwargs) -> dict:
    """A benchmark result as run_bench makes it, from fixed numbers (no timing)."""
    script = bench_script()
    figures = {
        "machine": {
            "cpu_count": 2,
            "date": "2024-01-01T00:00:00+00:00",
            "platform": "test",
            "python": "3",
            "pybullet": "3",
            "numpy": "2",
            "load_average_start": [1.0],
        },
        "settings": {"task": str(kwargs["task"]), "n_trials": kwargs["n_trials"]},
        "stages": [
            {"name": s.name, "label": s.label, "seconds": 1.0, "process_cpu_s": 0.5}
            for s in script.STAGES
        ],
        "overhead": {"start": {"ratio": 1.1}, "slice_middle": {"ratio": 1.3}},
        "throughput": {"1": {"trials_per_s": 10.0}, "2": {"trials_per_s": 19.0}, "speedup": 1.9},
        "targets": dict(script.TARGETS),
    }
    figures["measurements"] = script.measurement_rows(figures)
    figures["pass"] = script.pass_flags(figures["measurements"])
    figures["all_pass"] = all(figures["pass"].values())
    return figures


@pytest.fixture
def fake_run_bench(monkeypatch):
    """The script's run_bench replaced by one that records its arguments and reports its
    stages."""
    calls = []
    script = bench_script()

    def fake(task_path, *, progress, **kwargs):
        calls.append({"task": task_path, **kwargs})
        for stage in script.STAGES:
            progress(stage.label)
        progress("peak memory")
        return _figures(calls[-1])

    monkeypatch.setattr(script, "run_bench", fake)
    return calls


@pytest.mark.parametrize("markdown", [False, True])
def test_bench_prints_and_writes_what_the_job_gives(fake_run_bench, markdown, tmp_path, capsys):
    cli_json = tmp_path / "cli.json"
    argv = [
        "bench",
        "--task",
        str(MAGNET),
        "--trials",
        "3",
        "--part-trials",
        "2",
        "--no-optimization",
        "--json",
        str(cli_json),
    ]
    assert main(argv + (["--markdown"] if markdown else [])) == 0
    captured = capsys.readouterr()

    seen = []
    job_json = tmp_path / "job.json"
    result = bench(
        str(MAGNET),
        trials=3,
        part_trials=2,
        with_optimization=False,
        json=job_json,
        progress=lambda *args: seen.append(args),
    )
    assert fake_run_bench[0] == fake_run_bench[1]  # the same arguments from both
    assert fake_run_bench[1]["n_trials"] == 3 and fake_run_bench[1]["n_part_trials"] == 2
    assert fake_run_bench[1]["with_optimization"] is False
    assert isinstance(result, BenchResult) and result.files == (job_json,)
    assert job_json.read_bytes() == cli_json.read_bytes()
    assert json.loads(job_json.read_text()) == result.figures
    assert captured.out == result.summary(markdown=markdown) + "\n"
    script = bench_script()
    tables = script.format_markdown if markdown else script.format_table
    assert result.summary(markdown=markdown) == tables(result.figures)
    labels = [s.label for s in script.STAGES] + ["peak memory"]
    assert captured.err == "".join(f"… {label}\n" for label in labels)
    assert seen == [(label, done, 1) for label in labels for done in (0, 1)]
    assert result.all_pass is False and result.passed == {"overhead_ratio": False, "speedup": True}
    assert result.tables()["measurements"] == result.measurements
    assert [row["name"] for row in result.tables()["stages"]] == [s.name for s in script.STAGES]
    again = tmp_path / "again.json"
    assert result.write(again) == [again] and again.read_bytes() == job_json.read_bytes()
    table = tmp_path / "bench.md"
    result.write(table)
    assert table.read_text() == result.markdown()


def test_bench_refuses_bad_settings_before_measuring(fake_run_bench, tmp_path):
    with pytest.raises(ValueError, match="--trials must be in the range"):
        bench(trials=0)
    with pytest.raises(ValueError, match="--part-trials must be in the range"):
        bench(part_trials=0)
    with pytest.raises(JobError, match="--json .*is a directory"):
        bench(json=tmp_path)
    with pytest.raises(Exception, match="task file"):
        bench(tmp_path / "missing.yaml")
    assert fake_run_bench == []


def test_bench_job_measures_for_real(monkeypatch, tmp_path, capsys):
    """One real stage (the evaluator overhead) on a few trials, by the job and the CLI."""
    script = bench_script()
    monkeypatch.setattr(script, "STAGES", script.STAGES[:1])
    result = bench(MAGNET, trials=2, repeats=1, with_optimization=False, json=tmp_path / "a.json")
    overhead = result.figures["overhead"]
    assert set(overhead) == {"start", "slice_middle"} and overhead["start"]["n_trials"] == 3
    names = [row["name"] for row in result.measurements]
    assert names[:3] == ["bare_start", "evaluator_start", "overhead_start"]
    assert "rss_total" in names
    assert json.loads((tmp_path / "a.json").read_text()) == result.figures
    assert (
        main(
            [
                "bench",
                "--task",
                str(MAGNET),
                "--trials",
                "2",
                "--no-optimization",
                "--json",
                str(tmp_path / "b.json"),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out
    figures = json.loads((tmp_path / "b.json").read_text())
    assert [row["name"] for row in figures["measurements"]] == names
    assert figures["settings"]["repeats"] == 3  # the command's default
    for row in figures["measurements"]:
        assert row["label"] in printed
