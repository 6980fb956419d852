"""The jobs of evaluate, replay, sms and crosscheck: called as functions they give the
numbers, files and text of the commands on the same inputs."""

import csv
import json
import re
from pathlib import Path

import pytest

from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.jobs._base import JobError
from gripopt.jobs.crosscheck import CrosscheckResult, crosscheck
from gripopt.jobs.evaluate import EvaluationResult, evaluate
from gripopt.jobs.replay import ReplayResult, replay
from gripopt.jobs.sms import SMSError, SMSResult, sms
from tests.conftest import MAGNET, ROOT

TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
SMALL_SMS = ["sms.grid_points=3", "uncertainty.bounds.Rz=0 deg", "uncertainty.bounds.Ry=0 deg"]
GROOVE = "d=7.5mm,w=0mm,alpha1=45deg,alpha2=45deg"


def _sets(overrides):
    return [argument for override in overrides for argument in ("--set", override)]


def _untimed(text: str) -> str:
    """``text`` with its wall times (``1.2 s``, ``0.55x``) masked."""
    return re.sub(r"\d+\.\d+(x| s)", r"T\1", text)


def _without_wall_times(document):
    """A JSON document with every wall time (and the cost ratio built of them) removed."""
    if isinstance(document, dict):
        return {
            k: _without_wall_times(v)
            for k, v in document.items()
            if not k.startswith(("wall_time", "cost_ratio", "stage_time"))
        }
    if isinstance(document, list):
        return [_without_wall_times(v) for v in document]
    return document


def _files(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


# -- evaluate ------------------------------------------------------------------------------


def test_evaluate_job_gives_the_commands_numbers_files_and_text(tmp_path, capsys):
    cli_json, cli_csv = tmp_path / "cli.json", tmp_path / "cli.csv"
    assert (
        main(
            [
                "evaluate",
                str(MAGNET),
                "--trials",
                "2",
                "--jobs",
                "1",
                "--json",
                str(cli_json),
                "--trials-csv",
                str(cli_csv),
            ]
        )
        == 0
    )
    printed = capsys.readouterr().out

    calls = []
    job_json, job_csv = tmp_path / "job.json", tmp_path / "job.csv"
    result = evaluate(
        MAGNET,
        trials=2,
        workers=WorkerOptions(jobs=1),
        json=job_json,
        trials_csv=job_csv,
        progress=lambda *step: calls.append(step),
    )
    assert isinstance(result, EvaluationResult)
    assert result.files == (job_json, job_csv)
    assert _without_wall_times(json.loads(job_json.read_text())) == _without_wall_times(
        json.loads(cli_json.read_text())
    )
    assert job_csv.read_bytes() == cli_csv.read_bytes()  # no wall time in it
    assert _untimed(result.summary()) == _untimed(printed.rstrip("\n"))
    assert repr(result) == result.summary()
    assert "objective f" in result.summary() and "95% interval" in result.summary()
    total = result.evaluation.n_trials + result.n_references
    assert calls[0] == ("trials", 0, total) and calls[-1] == ("trials", total, total)

    # the same result written again: the same bytes
    written = result.write(tmp_path / "again")
    assert [p.name for p in written] == ["evaluation.json", "trials.csv"]
    assert written[0].read_bytes() == job_json.read_bytes()
    assert written[1].read_bytes() == job_csv.read_bytes()

    tables = result.tables()
    assert [row["index"] for row in tables["indices"]] == list("SCAWRTVK")
    assert tables["indices"][0]["value"] == result.indices["S"] == result.evaluation.indices["S"]
    rows = list(csv.DictReader(cli_csv.open()))
    assert len(tables["trials"]) == len(rows) == total
    assert [str(row["status"]) for row in tables["trials"]] == [r["status"] for r in rows]
    assert [repr(row["z_m"]) for row in tables["trials"]] == [r["z_m"] for r in rows]


def test_evaluate_tells_each_part_variant_apart():
    # A task with worn variants: held count, A and the rotation errors of each variant,
    # the figures `baselines` gives per concept; and the finger volume.
    result = evaluate(
        TRAPEZOID,
        trials=1,
        workers=WorkerOptions(jobs=1),
        overrides=[*SMALL_SMS, "evaluation.motion_distance=0 mm"],
    )
    lines = result.summary().splitlines()
    start = lines.index(
        "per variant: held, A, rotation error after closure -> after motion "
        "(median over held trials)"
    )
    names = ["nominal", "trapezoid_broken_corner", "trapezoid_buildup", "trapezoid_bent_flank"]
    assert [line.split()[0] for line in lines[start + 1 :]] == names
    held = [int(line.split()[1].split("/")[0]) for line in lines[start + 1 :]]
    counts = result.evaluation.counts
    assert sum(held) == counts["success"] + counts["misaligned"]
    assert all(
        re.search(r"A \d\.\d{3}  (\d+\.\d\d deg -> \d+\.\d\d deg|—)$", line)
        for line in lines[start + 1 :]
    )
    assert re.search(r"^finger volume: \d+(\.\d+)? cm\^3 each$", result.summary(), re.M)
    # Without variants there is no such table.
    assert "per variant" not in evaluate(MAGNET, trials=1, workers=WorkerOptions(jobs=1)).summary()


def test_evaluate_job_checks_its_outputs_before_simulating(tmp_path):
    (tmp_path / "a_directory").mkdir()
    with pytest.raises(JobError, match="--json .* is a directory"):
        evaluate(MAGNET, trials=1, json=tmp_path / "a_directory")


# -- replay --------------------------------------------------------------------------------


def test_replay_job_renders_the_commands_frames_and_text(tmp_path, capsys):
    cli_gif = tmp_path / "cli.gif"
    argv = ["replay", str(MAGNET), "--trial", "1", "--trials", "2", "--frames", "4"]
    assert main([*argv, "--out", str(cli_gif)]) == 0
    printed = capsys.readouterr().out

    job_gif = tmp_path / "job.gif"
    result = replay(MAGNET, 1, trials=2, frames=4, out=job_gif)
    assert isinstance(result, ReplayResult)
    assert result.files == (job_gif,)
    assert job_gif.read_bytes() == cli_gif.read_bytes()
    assert result.summary().replace(str(job_gif), str(cli_gif)) == printed.rstrip("\n")
    assert result.status in ("success", "misaligned", "failure", "interference", "invalid")
    assert f"({result.n_frames} frames)" in printed

    frames = result.write(tmp_path / "frames")
    assert len(frames) == result.n_frames and all(p.suffix == ".png" for p in frames)
    assert result.write(tmp_path / "again.gif")[0].read_bytes() == cli_gif.read_bytes()
    rows = result.tables()["frames"]
    assert len(rows) == result.n_frames
    assert {row["phase"] for row in rows} <= {"closing", "lift", "hold", "motion"}


def test_replay_job_refuses_a_trial_outside_the_set():
    with pytest.raises(JobError, match="--trial must be in 0 … 2"):
        replay(MAGNET, 99, trials=2)


# -- sms -----------------------------------------------------------------------------------


def test_sms_job_writes_the_commands_files_and_text(tmp_path, capsys):
    cli_out = tmp_path / "cli"
    assert main(["sms", str(TRAPEZOID), "--out", str(cli_out), *_sets(SMALL_SMS)]) == 0
    printed = capsys.readouterr().out

    job_out = tmp_path / "job"
    result = sms(TRAPEZOID, out=job_out, overrides=SMALL_SMS)
    assert isinstance(result, SMSResult)
    cli_files, job_files = _files(cli_out), _files(job_out)
    assert (
        set(cli_files)
        == set(job_files)
        == {
            "left_base.stl",
            "right_base.stl",
            "left_insert.stl",
            "right_insert.stl",
            "print_sheet.yaml",
            "gripper.urdf",
            "selection.json",
            "plots/feasibility.png",
            "plots/envelope.png",
        }
    )
    for name in cli_files:
        if name == "selection.json":
            assert _without_wall_times(json.loads(job_files[name])) == _without_wall_times(
                json.loads(cli_files[name])
            )
        else:
            assert job_files[name] == cli_files[name], name
    assert [str(p) for p in result.files] == [
        str(job_out / n)
        for n in (
            "left_base.stl",
            "right_base.stl",
            "left_insert.stl",
            "right_insert.stl",
            "print_sheet.yaml",
            "gripper.urdf",
            "selection.json",
            "plots/feasibility.png",
            "plots/envelope.png",
        )
    ]
    assert _untimed(result.summary().replace(str(job_out), str(cli_out))) == _untimed(
        printed.rstrip("\n")
    )
    assert result.A >= result.Amin > 0 and result.B > 0 and result.t > 0
    selection = json.loads(job_files["selection.json"])["selected"]
    assert (result.B, result.t, result.H) == (selection["B"], selection["t"], selection["H"])

    # the same result written again: the same bytes, every file
    result.write(tmp_path / "again")
    assert _files(tmp_path / "again") == job_files
    cells = result.tables()["cells"]
    assert len(cells) == sum(result.counts.values())
    assert sum(cell["reason"] == "feasible" for cell in cells) == result.counts["feasible"]


def test_sms_job_needs_the_sms_family():
    with pytest.raises(SMSError, match="needs finger.family: sms"):
        sms(MAGNET)


# -- crosscheck ----------------------------------------------------------------------------


def test_crosscheck_job_writes_the_commands_report_and_figures(tmp_path, capsys):
    flags = [
        "--design",
        GROOVE,
        "--trials",
        "1",
        "--slice",
        "d",
        "--set",
        "optimizer.n_points=2",
        "--jobs",
        "1",
    ]
    cli_out, cli_json = tmp_path / "cli", tmp_path / "cli.json"
    assert (
        main(["crosscheck", str(MAGNET), *flags, "--out", str(cli_out), "--json", str(cli_json)])
        == 0
    )
    printed = capsys.readouterr().out

    job_out, job_json = tmp_path / "job", tmp_path / "job.json"
    result = crosscheck(
        str(MAGNET),
        [GROOVE],
        trials=1,
        slice="d",
        workers=WorkerOptions(jobs=1),
        overrides=["optimizer.n_points=2"],
        out=job_out,
        json=job_json,
    )
    assert isinstance(result, CrosscheckResult)
    assert _without_wall_times(json.loads(job_json.read_text())) == _without_wall_times(
        json.loads(cli_json.read_text())
    )
    assert _untimed(result.summary()) == _untimed(printed.rstrip("\n"))
    assert f"--design {GROOVE}" in result.command and "--slice d" in result.command
    assert [p.name for p in result.files] == [
        "crosscheck_0.png",
        "crosscheck_1.png",
        "report.html",
        "job.json",
    ]
    cli_files, job_files = _files(cli_out), _files(job_out)
    assert (
        set(cli_files)
        == set(job_files)
        == {"report.html", "plots/crosscheck_0.png", "plots/crosscheck_1.png"}
    )
    assert job_files["plots/crosscheck_0.png"] == cli_files["plots/crosscheck_0.png"]
    assert job_files["plots/crosscheck_1.png"] == cli_files["plots/crosscheck_1.png"]

    def report(files, out):  # the wall time ratio masked, the output named alike
        text = files["report.html"].decode().replace(str(out), "OUT")
        return [line for line in text.splitlines() if "wall time per trial" not in line]

    assert report(job_files, job_out) == report(cli_files, cli_out)

    # the same result written again: the same report and plots
    result.write(tmp_path / "again")
    assert _files(tmp_path / "again") == job_files
    tables = result.tables()
    (row,) = tables["designs"]
    assert row["trials"] == 1 and row["agreement"] == result.total_agreement
    assert [r["d"] for r in tables["slice"]] == list(result.slice.values)


def test_evaluating_a_design_whose_fingers_cannot_be_built_is_a_clear_error(monkeypatch, capsys):
    from gripopt.cli import main
    from gripopt.evaluation.fingers import FingerBuilder
    from gripopt.geometry.mesh import GeometryError

    def failing_build(self, design):
        raise GeometryError("step 'slot': a manifold3d boolean went wrong")

    monkeypatch.setattr(FingerBuilder, "_build", failing_build)
    assert main(["evaluate", str(MAGNET), "--trials", "1"]) == 2
    error = capsys.readouterr().err
    assert "magnet.yaml" in error and "could not be built: step 'slot'" in error
    assert "Traceback" not in error
