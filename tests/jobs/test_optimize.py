"""The optimize, runs and report jobs called from Python give the CLI's files, numbers and
text."""

import contextlib
import csv
import io
import re
import shutil
from pathlib import Path

import pytest

from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.jobs._base import JobError
from gripopt.jobs.optimize import RunResult, optimize
from gripopt.jobs.runs import ReportResult, RunsResult, rebuild_report, runs
from gripopt.search.store import Store
from gripopt.task import load_task
from tests.conftest import MAGNET

# A small run of the magnet task (as tests/jobs/test_reliability.py): one free variable (d),
# two designs per slice: the start and one slice, then 3 designs validated.
TINY = [
    "evaluation.n_trials=2",
    "optimizer.method=coordinate",
    "optimizer.n_points=2",
    "optimizer.max_passes=1",
    "finger.w=2 mm",
    "finger.alpha1=90 deg",
    "finger.alpha2=90 deg",
]
#: The files whose bytes do not depend on the run id, the time or the directory.
DETERMINISTIC = (
    "task.resolved.yaml",
    "best.yaml",
    "fingers/left.stl",
    "fingers/right.stl",
    "gripper.urdf",
    "history.csv",
    "trials.csv",
    "plots/slices.png",
    "plots/history.png",
    "plots/grasp.png",
    "plots/finger.png",
)


def _sets(overrides):
    return [argument for override in overrides for argument in ("--set", override)]


def _files(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def _run_dir(root: Path) -> Path:
    (run_dir,) = (root / "magnet").iterdir()
    return run_dir


def _without_times(text: str) -> str:
    return re.sub(r"\d+\.\d s$", "T s", text, flags=re.M)


@pytest.fixture(scope="module")
def both(tmp_path_factory):
    """The same small optimization by the CLI and by the job, each in its own root."""
    base = tmp_path_factory.mktemp("optimize")
    out_cli, out_job = base / "cli", base / "job"
    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["optimize", str(MAGNET), "--out", str(out_cli), "--jobs", "1", *_sets(TINY)])
    assert code == 0, stderr.getvalue()
    calls, points = [], []
    result = optimize(
        MAGNET,
        out=out_job,
        workers=WorkerOptions(jobs=1),
        overrides=TINY,
        progress=lambda what, done, total: calls.append((what, done, total)),
        on_point=lambda point, n_trials: points.append((point, n_trials)),
    )
    return base, stdout.getvalue(), result, calls, points


def test_the_job_writes_the_cli_run_directory(both):
    base, _, result, _, _ = both
    cli_files, job_files = _files(_run_dir(base / "cli")), _files(result.run_dir)
    assert sorted(cli_files) == sorted(job_files)
    assert result.run_dir == _run_dir(base / "job").resolve()
    assert sorted(str(p.relative_to(result.run_dir)) for p in result.files) == sorted(job_files)
    for name in DETERMINISTIC:
        assert job_files[name] == cli_files[name], name


def test_the_summary_is_what_the_cli_prints(both):
    base, printed, result, _, _ = both
    assert isinstance(result, RunResult) and result.is_completed
    cli_run = _run_dir(base / "cli")
    expected = printed.strip().replace(str(cli_run.resolve()), str(result.run_dir))
    expected = expected.replace(cli_run.name, result.run_id)
    assert _without_times(result.summary()) == _without_times(expected)
    assert repr(result) == result.summary()
    assert result.summary().splitlines()[-1] == f"results: {result.run_dir}/report.html"


def test_the_numbers_are_those_of_the_run(both):
    base, printed, result, _, _ = both
    assert f"f = {result.f:.4f}" in printed
    assert result.f == result.objective and 0 <= result.f <= 1
    assert list(result.indices) == [k for k in "SCAWRTVK" if k in result.indices]
    assert result.best.family == "cutout" and result.best.w == pytest.approx(2e-3)
    assert result.n_points == 3 == len(result.history)  # the start and a 2-point slice
    assert 1 <= result.n_designs_simulated + result.n_designs_reused <= result.n_points
    assert f"{result.n_designs_simulated} designs simulated" in printed
    assert result.n_trials_simulated > 0 and result.wall_time > 0
    assert result.validation["designs"][0]["values"] == result.best.values()
    # Cutout fingers are their exact pieces: no fallback, no note.
    assert {row["collision model"] for row in result.history} == {"exact"}
    assert "fallback" not in result.summary()
    with Store(base / "job") as store:
        (run,) = store.runs()
    assert run["best_objective"] == result.f and run["status"] == "completed"


def test_the_tables_are_the_history_and_the_validation(both):
    _, _, result, _, _ = both
    tables = result.tables()
    history = tables["history"]
    assert len(history) == result.n_points
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=list(history[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(history)
    assert buffer.getvalue() == (result.run_dir / "history.csv").read_text()
    validation = tables["validation"]
    assert [row["rank"] for row in validation] == list(range(1, len(validation) + 1))
    assert validation[0]["f_fresh"] == result.validation["designs"][0]["f_fresh"]
    assert validation[0]["d_mm"] == pytest.approx(result.best.d * 1e3)
    assert validation[0]["f_fresh_low"] <= validation[0]["f_fresh"] <= validation[0]["f_fresh_high"]


def test_progress_counts_the_points_and_on_point_sees_each(both):
    _, _, result, calls, points = both
    assert calls[0] == ("points", 0, calls[0][2]) and calls[0][2] >= result.n_points
    assert [done for _, done, _ in calls] == list(range(result.n_points + 1))
    assert {what for what, _, _ in calls} == {"points"}
    assert [point.index for point, _ in points] == list(range(result.n_points))
    assert points[0][0].stage == "coordinate start"
    trials = [n for _, n in points]
    assert trials == sorted(trials) and trials[-1] <= result.n_trials_simulated


def test_write_gives_the_same_files_elsewhere(both):
    base, _, result, _, _ = both
    out = base / "copy" / "magnet" / "again"  # as deep as the run directory
    paths = result.write(out)
    assert sorted(str(p.relative_to(out)) for p in paths) == sorted(
        str(p.relative_to(result.run_dir)) for p in result.files
    )
    written, original = _files(out), _files(result.run_dir)
    for name in DETERMINISTIC:
        assert written[name] == original[name], name
    # the report differs only in where it says the run directory is
    assert written["report.html"] == original["report.html"].replace(
        str(result.run_dir).encode(), str(out).encode()
    )


def test_runs_job_gives_the_cli_table(both, capsys):
    base, _, result, _, _ = both
    listed = runs(base / "job")
    assert isinstance(listed, RunsResult)
    assert main(["runs", "--out", str(base / "job")]) == 0
    assert listed.summary() == capsys.readouterr().out.rstrip("\n")
    (row,) = listed.tables()["runs"]
    assert row["run_id"] == result.run_id and row["status"] == "completed"
    assert row["best_objective"] == result.f and Path(row["run_dir"]) == result.run_dir
    assert row["n_points"] == result.n_points


def test_runs_of_an_empty_or_missing_store(tmp_path):
    with pytest.raises(JobError, match="no store at"):
        runs(tmp_path / "nothing")
    Store(tmp_path).close()
    empty = runs(tmp_path)
    assert empty.summary() == "no runs" and empty.tables() == {"runs": []}


def test_an_interrupted_job_resumes_to_the_same_history(both, tmp_path):
    base, _, finished, _, _ = both
    shutil.copy(base / "job" / "gripopt.sqlite", tmp_path / "gripopt.sqlite")  # evaluations
    task = load_task(MAGNET, TINY)

    def stop_after_two(point, n_trials):
        if point.index == 1:
            raise KeyboardInterrupt

    interrupted = optimize(
        task, out=tmp_path, workers=WorkerOptions(jobs=1), on_point=stop_after_two
    )
    assert interrupted.status == "interrupted" and interrupted.best is None
    assert interrupted.summary().startswith(f"run {interrupted.run_id}: interrupted, ")
    assert len(interrupted.summary().splitlines()) == 1
    assert interrupted.resume_command == f"gripopt optimize {MAGNET} --resume --out {tmp_path}"
    with pytest.raises(JobError, match="interrupted"):
        interrupted.write(tmp_path / "files")
    resumed = optimize(task, out=tmp_path, workers=WorkerOptions(jobs=1), resume=True)
    assert resumed.run_id == interrupted.run_id and resumed.is_completed
    assert resumed.n_trials_simulated == 0  # everything from the store
    assert resumed.history == finished.history and resumed.f == finished.f


def test_optimize_job_errors_before_the_work(tmp_path):
    with pytest.raises(ValueError, match="--method must be one of"):
        optimize(MAGNET, out=tmp_path, method="gradient")
    with pytest.raises(JobError, match="'mm' and 'm'"):
        optimize(MAGNET, out=tmp_path, units="inch")
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(ValueError, match="nothing to resume"):
        optimize(MAGNET, out=tmp_path, resume=True, workers=WorkerOptions(jobs=1))


def test_report_job_rebuilds_the_files_the_cli_rebuilds(both, capsys):
    base, _, result, _, _ = both
    run_dir = result.run_dir
    (run_dir / "report.html").unlink()
    rebuilt = rebuild_report(run_dir)
    assert isinstance(rebuilt, ReportResult) and rebuilt.run_id == result.run_id
    assert (run_dir / "report.html").is_file()
    assert sorted(rebuilt.files) == sorted(result.files)
    by_job = _files(run_dir)
    assert main(["report", str(run_dir)]) == 0
    assert rebuilt.summary() == capsys.readouterr().out.rstrip("\n")
    assert _files(run_dir) == by_job  # byte for byte, the report too
    out = base / "rebuilt" / "magnet" / "elsewhere"
    rebuilt.write(out)
    again = _files(out)
    for name in DETERMINISTIC:
        assert again[name] == by_job[name], name
    with pytest.raises(JobError, match="is not a run directory"):
        rebuild_report(base / "job")


def test_the_resume_command_of_an_interrupted_run_repeats_its_settings(both, tmp_path, capsys):
    """The command said after a Ctrl-C resumes the same run: it carries the --set
    overrides and the method it was started with (the run is found by its settings)."""
    import shlex

    base, *_ = both
    shutil.copy(base / "job" / "gripopt.sqlite", tmp_path / "gripopt.sqlite")

    def stop_after_two(point, n_trials):
        if point.index == 1:
            raise KeyboardInterrupt

    interrupted = optimize(
        MAGNET,
        method="coordinate",
        overrides=TINY,
        out=tmp_path,
        workers=WorkerOptions(jobs=1),
        on_point=stop_after_two,
    )
    argv = shlex.split(interrupted.resume_command)
    assert argv[:4] == ["gripopt", "optimize", str(MAGNET), "--resume"]
    assert argv.count("--set") == len(TINY) and "--method" in argv
    assert main([*argv[1:], "--jobs", "1"]) == 0
    assert f"run {interrupted.run_id}" in capsys.readouterr().out


def test_a_design_whose_fingers_cannot_be_built_scores_0_and_the_search_goes_on(
    tmp_path, monkeypatch
):
    """A geometry step that gives no valid solid for one design (a manifold3d boolean gone
    wrong) ends that design, not the run: f = 0, not simulated, the reason in the history."""
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.geometry.mesh import GeometryError

    build = FingerBuilder._build

    def failing_build(self, design):
        if design.d > 0:
            raise GeometryError("step 'slot': a manifold3d boolean went wrong")
        return build(self, design)

    monkeypatch.setattr(FingerBuilder, "_build", failing_build)
    result = optimize(MAGNET, overrides=TINY, out=tmp_path, workers=WorkerOptions(jobs=1))
    assert result.status == "completed"
    unbuilt = [row for row in result.history if float(row["d_mm"]) > 0]
    assert unbuilt and all(float(row["objective"]) == 0 for row in unbuilt)
    assert all("could not be built: step 'slot'" in row["why f = 0"] for row in unbuilt)
    assert result.n_designs_infeasible == 1
    assert "1 not simulated" in result.summary()


def test_a_bug_in_the_finger_builder_is_not_scored_0(tmp_path, monkeypatch):
    """Only a GeometryError (a step that gave no valid solid) makes a design score 0; any
    other error is a bug and ends the run."""
    from gripopt.evaluation.fingers import FingerBuilder

    def buggy_build(self, design):
        raise RuntimeError("internal error: a slot-side piece does not touch the back slab")

    monkeypatch.setattr(FingerBuilder, "_build", buggy_build)
    with pytest.raises(RuntimeError, match="internal error"):
        optimize(MAGNET, overrides=TINY, out=tmp_path, workers=WorkerOptions(jobs=1))
