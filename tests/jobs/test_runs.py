"""The main job: optimize with a store, determinism, reuse, interruption and resume."""

import json
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest

from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.optimize import run_optimization
from gripopt.search.store import Store
from gripopt.task import load_task
from tests.conftest import MAGNET

SMALL = [
    "evaluation.n_trials=3",
    "optimizer.method=coordinate",
    "optimizer.n_points=3",
    "optimizer.max_passes=1",
]
RUN_FILES = (
    "task.resolved.yaml",
    "best.yaml",
    "fingers/left.stl",
    "fingers/right.stl",
    "gripper.urdf",
    "history.csv",
    "trials.csv",
    "plots/slices.png",
    "plots/grasp.png",
    "plots/finger.png",
    "report.html",
)


def _optimize(root: Path, overrides=SMALL, jobs=1):
    task = load_task(MAGNET, overrides)
    with Executor(n_jobs=jobs) as executor, Store(root) as store:
        evaluator = Evaluator(task, executor)
        summary = run_optimization(task, evaluator, store, root)
        points = [entry["point"] for entry in store.run_points(summary.run_id)]
    return summary, points


@pytest.fixture(scope="module")
def first_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("first")
    return root, *_optimize(root)


def test_a_run_writes_every_output(first_run):
    root, summary, points = first_run
    assert summary.status == "completed"
    for name in RUN_FILES:
        assert (summary.run_dir / name).is_file(), name
    report = (summary.run_dir / "report.html").read_text()
    assert "data:image/png;base64," in report
    assert len(points) == 1 + 4 * 3  # the start, then one 3-point slice per variable
    best_yaml = (summary.run_dir / "best.yaml").read_text()
    assert "finger:" in best_yaml and "family: cutout" in best_yaml
    no_temporary_files = [p for p in summary.run_dir.rglob("*") if p.name.endswith(".tmp")]
    assert no_temporary_files == []


def test_best_yaml_is_accepted_by_evaluate_design(first_run, tmp_path, capsys):
    _, summary, _ = first_run
    code = main(
        [
            "evaluate",
            str(MAGNET),
            "--design",
            str(summary.run_dir / "best.yaml"),
            "--trials",
            "3",
            "--jobs",
            "1",
            "--json",
            str(tmp_path / "e.json"),
        ]
    )
    assert code == 0
    document = json.loads((tmp_path / "e.json").read_text())
    assert document["design"] == {"family": "cutout", **summary.best_point.values} | {"B": 0.025}


def test_same_seed_gives_the_same_best_design_and_history(first_run, tmp_path):
    _, summary, points = first_run
    again, points_again = _optimize(tmp_path)
    assert again.best_point.values == summary.best_point.values
    assert points_again == points


def test_a_second_run_reuses_the_store(first_run):
    root, summary, points = first_run
    again, points_again = _optimize(root)
    assert again.n_trials_simulated == 0
    assert again.n_designs_simulated == 0
    assert points_again == points


def test_runs_lists_the_run(first_run, capsys):
    root, summary, _ = first_run
    assert main(["runs", "--out", str(root)]) == 0
    out = capsys.readouterr().out
    assert "magnet" in out and str(summary.run_dir) in out


def test_report_rebuilds_from_the_store(first_run):
    _, summary, _ = first_run
    report = summary.run_dir / "report.html"
    slices = summary.run_dir / "plots" / "slices.png"
    report.unlink()
    slices.unlink()
    assert main(["report", str(summary.run_dir)]) == 0
    assert report.is_file() and slices.is_file()


def _evaluations_in(store_path: Path) -> int:
    try:
        with sqlite3.connect(store_path, timeout=1) as connection:
            return connection.execute("select count(*) from evaluations").fetchone()[0]
    except sqlite3.Error:
        return 0


def _ignored_signals(pid: int) -> str:
    """The SigIgn mask of a live process (Linux), for a failure's message."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return "unknown (the process has ended)"
    return next((line for line in status.splitlines() if line.startswith("SigIgn")), "")


def test_interrupted_run_resumes_to_the_same_result(first_run, tmp_path):
    _, summary, points = first_run
    overrides = [arg for o in SMALL for arg in ("--set", o)]
    command = [
        sys.executable,
        "-m",
        "gripopt.cli",
        "optimize",
        str(MAGNET),
        "--out",
        str(tmp_path),
        "--jobs",
        "1",
        *overrides,
    ]
    # The run takes SIGINT as a shell's command does, whatever this process ignores: an
    # ignored SIGINT is inherited, and Python installs its KeyboardInterrupt handler only
    # over the default action.
    interruptible = [
        sys.executable,
        "-c",
        "import runpy, signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "runpy.run_module('gripopt.cli', run_name='__main__', alter_sys=True)",
        *command[3:],
    ]
    process = subprocess.Popen(
        interruptible, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    # Interrupt at the run's first progress line, after its first evaluation is stored: a
    # run of 13 small evaluations takes 2 s, and polling the store for them lost the race
    # under the full suite's load.
    seen = []
    for line in process.stderr:
        seen.append(line)
        if line.startswith("evaluations: "):
            break
    process.send_signal(signal.SIGINT)
    ignored = _ignored_signals(process.pid)
    _, rest = process.communicate(timeout=120)
    err = "".join(seen) + rest
    assert process.returncode == 130, f"{err}\nsignals the child ignored: {ignored}"
    assert "--resume" in err and "Traceback" not in err
    interrupted = _evaluations_in(tmp_path / "gripopt.sqlite")
    assert 1 <= interrupted < 9  # stopped part-way: 9 distinct designs in the full run

    resumed = subprocess.run(command + ["--resume"], capture_output=True, text=True, check=False)
    assert resumed.returncode == 0, resumed.stderr
    (indices,) = [line for line in resumed.stdout.splitlines() if line.startswith("indices:")]
    names = [item.split()[0] for item in indices.removeprefix("indices: ").split(", ")]
    assert names == [n for n in "SCAWRTVK" if n in names]  # the usual order, not the store's
    with Store(tmp_path) as store:
        (run,) = store.runs()
        assert run["status"] == "completed"
        resumed_points = [entry["point"] for entry in store.run_points(run["run_id"])]
    assert resumed_points == points


def test_no_free_variable_is_a_clear_error(tmp_path, capsys):
    fixed = ["finger.d=1 mm", "finger.w=1 mm", "finger.alpha1=90 deg", "finger.alpha2=90 deg"]
    args = ["optimize", str(MAGNET), "--out", str(tmp_path)]
    assert main(args + [a for f in fixed for a in ("--set", f)]) == 2
    err = capsys.readouterr().err
    assert "no free design variable" in err and "Traceback" not in err


def test_unknown_method_is_a_clear_error(tmp_path, capsys):
    assert main(["optimize", str(MAGNET), "--out", str(tmp_path), "--method", "gradient"]) == 2
    err = capsys.readouterr().err
    assert "--method must be one of" in err and "got 'gradient'" in err and "coordinate" in err
    assert list(tmp_path.iterdir()) == []  # refused before the output root is touched


def test_unwritable_output_is_a_clear_error(tmp_path, capsys):
    blocker = tmp_path / "results"
    blocker.write_text("a file where the output directory should be")
    assert main(["optimize", str(MAGNET), "--out", str(blocker / "sub")]) == 2
    err = capsys.readouterr().err
    assert "cannot create the output directory" in err and "Traceback" not in err


def test_resume_without_an_interrupted_run_is_a_clear_error(tmp_path, capsys):
    assert main(["optimize", str(MAGNET), "--out", str(tmp_path), "--resume"]) == 2
    assert "nothing to resume" in capsys.readouterr().err


def test_resolved_task_keeps_absolute_mesh_paths_absolute(tmp_path):
    import shutil

    from gripopt.jobs._run_files import resolved_task_document

    mesh = tmp_path / "parts" / "magnet.stl"
    mesh.parent.mkdir()
    shutil.copy(MAGNET.parent / "meshes" / "magnet.stl", mesh)
    task = load_task(MAGNET, [f"object.mesh={mesh}"])
    document = resolved_task_document(task, tmp_path / "results" / "magnet" / "run")
    assert document["object"]["mesh"] == str(mesh)
    relative = resolved_task_document(load_task(MAGNET), tmp_path / "results" / "run")
    assert not Path(relative["object"]["mesh"]).is_absolute()
