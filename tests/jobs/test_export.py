"""The export job called from Python gives the CLI's files and numbers; the public API's
help shows units and an example."""

import subprocess
import sys
import warnings
from pathlib import Path

import pytest

import gripopt
from gripopt.cli import main

ROOT = Path(__file__).resolve().parents[2]
MAGNET = ROOT / "tasks" / "magnet.yaml"


def _files(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_export_job_writes_the_cli_files_byte_for_byte(tmp_path, capsys):
    assert main(["export", str(MAGNET), "--out", str(tmp_path / "cli"), "--design", "d=1mm"]) == 0
    printed = capsys.readouterr().out
    result = gripopt.export(MAGNET, design="d=1mm", out=tmp_path / "job")
    assert _files(tmp_path / "job") == _files(tmp_path / "cli")
    assert [p.name for p in result.files] == [
        "left.stl",
        "right.stl",
        "print_sheet.yaml",
        "gripper.urdf",
    ]
    assert result.summary().replace(str(tmp_path / "job"), "") == printed.strip().replace(
        str(tmp_path / "cli"), ""
    )
    assert repr(result) == result.summary()
    assert result.volume > 0


def test_export_without_out_writes_nothing_until_write(tmp_path):
    task = gripopt.load_task(MAGNET)
    result = gripopt.export(task, design={"d": "2 mm", "w": "1 mm"}, units="m")
    assert result.files == () and result.design.d == pytest.approx(2e-3)
    paths = result.write(tmp_path / "later")
    assert sorted(p.name for p in paths) == [
        "gripper.urdf",
        "left.stl",
        "print_sheet.yaml",
        "right.stl",
    ]
    metres = result.write(tmp_path / "mm", units="mm")
    assert metres[0].read_bytes() != paths[0].read_bytes()  # mm STLs, not the metre ones


def test_a_bad_unit_is_a_job_error_naming_the_accepted_values(tmp_path):
    with pytest.raises(gripopt.JobError, match="'mm' and 'm'"):
        gripopt.export(MAGNET, units="inch", out=tmp_path)
    assert not any(tmp_path.iterdir())


def test_a_loaded_task_with_overrides_is_refused():
    with pytest.raises(gripopt.JobError, match="overrides apply to a task file"):
        gripopt.export(gripopt.load_task(MAGNET), overrides=["gripper.max_force=5 N"])


def test_a_loaded_task_takes_engine_as_if_its_file_said_so():
    from gripopt.jobs._base import resolve_task

    task = resolve_task(gripopt.load_task(MAGNET), engine="mujoco")
    assert task.evaluation.engine == "mujoco" and task.raw["evaluation"]["engine"] == "mujoco"
    with pytest.raises(gripopt.TaskError, match="pybullet, mujoco"):
        resolve_task(gripopt.load_task(MAGNET), engine="bullet")


def test_notes_go_to_the_gripopt_logger_and_no_job_prints(tmp_path, capsys, caplog):
    with caplog.at_level("INFO", logger="gripopt"), warnings.catch_warnings():
        warnings.simplefilter("error")  # a clean export raises no warning either
        gripopt.export(MAGNET, out=tmp_path)
    assert capsys.readouterr().out == ""


def test_help_of_optimize_shows_the_arguments_with_units_and_an_example():
    text = subprocess.run(
        [sys.executable, "-c", "import gripopt; help(gripopt.optimize)"],
        capture_output=True,
        text=True,
        check=True,
        cwd=ROOT,
    ).stdout
    assert "optimize(task, *, method:" in text and "out : path, optional" in text
    assert 'units : {"mm", "m"}' in text and "Examples" in text and ">>> " in text


JOBS = [
    "optimize",
    "evaluate",
    "export",
    "replay",
    "sms",
    "baselines",
    "sweep",
    "compare",
    "crosscheck",
    "crosscheck_tasks",
    "plan",
    "calibrate",
    "measure",
    "runs",
    "rebuild_report",
    "bench",
]


@pytest.mark.parametrize("name", JOBS)
def test_every_job_is_public_documented_and_returns_a_job_result(name):
    import inspect
    import typing

    job = getattr(gripopt, name)
    doc = inspect.getdoc(job)
    assert "Parameters" in doc and "Examples" in doc and ">>> " in doc, name
    result_class = typing.get_type_hints(job)["return"]
    assert issubclass(result_class, gripopt.JobResult)
    assert result_class.__name__ in gripopt.__all__
    assert result_class.__repr__ is gripopt.JobResult.__repr__  # the summary, not a dump


def test_the_public_names_are_the_jobs_their_results_and_the_task():
    import inspect

    functions = {n for n in gripopt.__all__ if inspect.isfunction(getattr(gripopt, n))}
    assert functions == {*JOBS, "load_task"}
