"""The evidence jobs (sweep, compare, baselines) called as functions: the same files,
numbers and printed text as their commands on the same inputs."""

import csv
import math
from pathlib import Path

import pytest

from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.jobs._base import JobError
from gripopt.jobs.baselines import BaselinesResult, baselines
from gripopt.jobs.compare import ComparisonResult, compare
from gripopt.jobs.sweep import SweepResult, sweep
from tests.conftest import MAGNET, ROOT

HOLD = ["evaluation.hold_time=0.05 s"]
EXAMPLE = Path(__file__).parents[1] / "data" / "real_trials_example.csv"
TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
# The trapezoid with one worn variant, two poses (y ±1 mm) and no motion: 24 trials.
SMALL_TRAPEZOID = [
    "evaluation.hold_time=0.05 s",
    "evaluation.motion_distance=0 mm",
    "uncertainty.bounds.Rx=0 deg",
    "uncertainty.bounds.Ry=0 deg",
    "uncertainty.bounds.Rz=0 deg",
    "sms.grid_points=6",
    "object.variants=[meshes/trapezoid_buildup.stl]",
]


def _sets(overrides):
    return [argument for override in overrides for argument in ("--set", override)]


def _cli(capsys, *argv):
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    assert code == 0, captured.err
    return captured.out


def _same_files(first: Path, second: Path, names, text_names=()):
    """Byte-identical files; ``text_names`` are the same once the output directory in
    them (the report's re-run line) is replaced."""
    for name in names:
        assert (first / name).read_bytes() == (second / name).read_bytes(), name
    for name in text_names:
        assert (first / name).read_text().replace(str(first), str(second)) == (
            second / name
        ).read_text(), name


def _printed_by_job(result, out: Path, cli_out: Path) -> str:
    return result.summary().replace(str(out), str(cli_out)) + "\n"


def _progress():
    calls = []
    return calls, lambda what, done, total: calls.append((what, done, total))


def test_sweep_job_writes_and_prints_what_the_command_does(tmp_path, capsys):
    store = tmp_path / "store"
    options = dict(axes="z,Rx", ranges="z=2mm,Rx=6deg", steps="1mm,3deg", store=store)
    calls, progress = _progress()
    first = sweep(
        MAGNET,
        out=tmp_path / "job",
        overrides=HOLD,
        workers=WorkerOptions(jobs=1),
        progress=progress,
        **options,
    )
    assert isinstance(first, SweepResult)
    n = len(first.trials)
    assert first.n_simulated == n and calls[0] == ("trials", 0, n) and calls[-1] == ("trials", n, n)
    assert first.files == (tmp_path / "job" / "sweep.csv", tmp_path / "job" / "plots" / "sweep.png")
    assert first.store == store / "gripopt.sqlite"

    argv = ["sweep", MAGNET, "--axes", "z,Rx", "--range", "z=2mm,Rx=6deg", "--step", "1mm,3deg"]
    argv += ["--out", tmp_path / "cli", "--store", store, "--jobs", "1", *_sets(HOLD)]
    printed = _cli(capsys, *argv)
    _same_files(tmp_path / "job", tmp_path / "cli", ["sweep.csv", "plots/sweep.png"])

    # From the store: the command's printed text is the job's summary.
    again = sweep(
        MAGNET, out=tmp_path / "job2", overrides=HOLD, workers=WorkerOptions(jobs=1), **options
    )
    assert again.n_simulated == 0
    assert printed.endswith(_printed_by_job(again, tmp_path / "job2", tmp_path / "cli"))
    assert f"{n} trials (0 simulated, the rest from the store)" in again.summary()
    assert repr(again) == again.summary()

    # The table: one row per axis and offset, the numbers of sweep.csv in SI.
    rows = again.tables()["sweep"]
    assert rows == first.tables()["sweep"]
    written = list(csv.DictReader((tmp_path / "cli" / "sweep.csv").open()))
    assert [(r["axis"], r["unit"], r["n"]) for r in rows] == [
        (w["axis"], {"mm": "m", "deg": "rad"}[w["unit"]], int(w["n"])) for w in written
    ]
    for row, w in zip(rows, written):
        scale = 1e-3 if w["unit"] == "mm" else math.pi / 180
        assert row["offset"] == pytest.approx(float(w["offset"]) * scale)
        assert row["success"] == float(w["success"]) and row["failure"] == float(w["failure"])

    # write() to a second directory gives the same files.
    assert again.write(tmp_path / "rewritten") == [
        tmp_path / "rewritten" / "sweep.csv",
        tmp_path / "rewritten" / "plots" / "sweep.png",
    ]
    _same_files(tmp_path / "rewritten", tmp_path / "cli", ["sweep.csv", "plots/sweep.png"])

    # Axes as a list, ranges and steps as mappings (SI numbers or unit strings): the
    # same sweep, taken from the store; nothing written without out.
    mapped = sweep(
        MAGNET,
        axes=["z", "Rx"],
        ranges={"z": 2e-3, "Rx": "6 deg"},
        steps={"z": "1 mm", "Rx": math.radians(3)},
        store=store,
        overrides=HOLD,
        workers=WorkerOptions(jobs=1),
    )
    assert mapped.n_simulated == 0 and mapped.files == ()
    assert mapped.tables() == again.tables() and "wrote" not in mapped.summary()


def test_sweep_job_checks_its_arguments_before_writing(tmp_path):
    from gripopt.evidence.sweeps import EvidenceError

    with pytest.raises(EvidenceError, match="unknown axis 'q'"):
        sweep(MAGNET, axes="q", out=tmp_path / "o")
    with pytest.raises(EvidenceError, match="no uncertainty bound on y"):
        sweep(MAGNET, axes=["y"], out=tmp_path / "o")
    with pytest.raises(JobError, match="ranges"):
        sweep(MAGNET, axes="z", ranges=2e-3, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_compare_job_writes_and_prints_what_the_command_does(tmp_path, capsys):
    store = tmp_path / "store"
    first = compare(
        MAGNET,
        EXAMPLE,
        out=tmp_path / "job",
        store=store,
        overrides=HOLD,
        workers=WorkerOptions(jobs=1),
    )
    assert isinstance(first, ComparisonResult)
    assert first.n_simulated == len(first.trials) > 0
    assert [p.relative_to(tmp_path / "job").as_posix() for p in first.files] == [
        "plots/raw.png",
        "plots/filtered.png",
        "sweep.csv",
        "report.html",
    ]
    argv = ["compare", MAGNET, "--real", EXAMPLE, "--out", tmp_path / "cli", "--store", store]
    printed = _cli(capsys, *argv, "--jobs", "1", *_sets(HOLD))
    _same_files(
        tmp_path / "job", tmp_path / "cli", ["plots/raw.png", "plots/filtered.png", "sweep.csv"]
    )
    # From the store, as the command was: the same report and printed text.
    again = compare(
        MAGNET,
        EXAMPLE,
        out=tmp_path / "job2",
        store=store,
        overrides=HOLD,
        workers=WorkerOptions(jobs=1),
    )
    assert again.n_simulated == 0
    _same_files(
        tmp_path / "job2",
        tmp_path / "cli",
        ["plots/raw.png", "plots/filtered.png", "sweep.csv"],
        ["report.html"],
    )
    assert printed.endswith(_printed_by_job(again, tmp_path / "job2", tmp_path / "cli"))
    report = (tmp_path / "cli" / "report.html").read_text()
    assert f"{len(again.trials)} (0 simulated now)" in report

    # The agreement table: the numbers the command prints (rounded) and more.
    agreement = again.tables()["agreement"]
    assert [row["axis"] for row in agreement] == ["y", "Rz"]
    shown = {line.split()[0]: line.split()[1:] for line in printed.splitlines()[-3:-1]}
    for row in agreement:
        assert shown[row["axis"]] == [f"{row['majority_agreement']:.3f}", f"{row['kappa']:.3f}"]
        assert row["offsets"] == 5
        assert row["majority_agreement"] == again.agreement[row["axis"]].majority_agreement
    assert again.tables()["sweep"] == first.tables()["sweep"]
    assert len(again.tables()["real"]) == 10  # five offsets on each of y and Rz

    again.write(tmp_path / "rewritten")
    _same_files(
        tmp_path / "rewritten",
        tmp_path / "job2",
        ["plots/raw.png", "plots/filtered.png", "sweep.csv"],
        ["report.html"],
    )


def test_compare_job_reports_a_bad_real_file_before_the_work(tmp_path):
    from gripopt.evidence.real_trials import RealTrialsError

    bad = tmp_path / "bad.csv"
    bad.write_text("axis,offset,unit,outcome\ny,abc,mm,success\n")
    with pytest.raises(RealTrialsError, match="line 2"):
        compare(MAGNET, bad, out=tmp_path / "o")
    assert not (tmp_path / "o").exists()


def test_baselines_job_writes_and_prints_what_the_command_does(tmp_path, capsys):
    store = tmp_path / "store"
    calls, progress = _progress()
    first = baselines(
        TRAPEZOID,
        out=tmp_path / "job",
        store=store,
        overrides=SMALL_TRAPEZOID,
        workers=WorkerOptions(jobs=1),
        progress=progress,
    )
    assert isinstance(first, BaselinesResult)
    assert calls[-1][0] == "trials" and calls[-1][1] == calls[-1][2] > 0
    assert list(first.designs) == ["flat", "cutout", "nominal_cut", "sms"]
    assert first.variant_names == ("nominal", "trapezoid_buildup")
    argv = ["baselines", TRAPEZOID, "--out", tmp_path / "cli", "--store", store, "--jobs", "1"]
    printed = _cli(capsys, *argv, *_sets(SMALL_TRAPEZOID))  # every evaluation from the store
    _same_files(
        tmp_path / "job",
        tmp_path / "cli",
        ["baselines.csv", "plots/rotation_error.png"],
        ["report.html"],
    )
    assert printed == _printed_by_job(first, tmp_path / "job", tmp_path / "cli")

    # The table: one row per concept and variant, the numbers of baselines.csv in SI.
    rows = first.tables()["baselines"]
    written = list(csv.reader((tmp_path / "cli" / "baselines.csv").open()))[1:]
    assert [(r["concept"], r["variant"], str(r["trials"])) for r in rows] == [
        tuple(w[:3]) for w in written
    ]
    for row, w in zip(rows, written):
        assert round(row["S"], 3) == float(w[3]) and round(row["A"], 3) == float(w[4])
        assert f"{math.degrees(row['rotation_close_median']):.2f}" == w[5].split()[0]
    ranking = first.tables()["increase"]
    assert [r["concept"] for r in ranking] == [name for name, _ in first.ranking]
    assert ranking[0]["increase"] == pytest.approx(math.radians(first.ranking[0][1]))

    first.write(tmp_path / "rewritten")
    _same_files(
        tmp_path / "rewritten",
        tmp_path / "job",
        ["baselines.csv", "plots/rotation_error.png"],
        ["report.html"],
    )

    # A loaded task and the cutout as a mapping of SI values: the evaluations in the
    # store are re-used.
    from gripopt.task import load_task

    task = load_task(TRAPEZOID, SMALL_TRAPEZOID)
    cutout = first.designs["cutout"].values()
    other = baselines(task, cutout=cutout, store=store, workers=WorkerOptions(jobs=1))
    assert other.designs["cutout"].describe() == first.designs["cutout"].describe()
    assert other.tables() == first.tables() and other.files == ()


def test_baselines_of_a_task_without_a_feasible_stage_1_leave_k_undefined(tmp_path):
    """The magnet task's stage 1 has no feasible (B, t): its nominal_cut baseline is
    scored without K instead of failing after the flat and cutout trials."""
    result = baselines(
        MAGNET, overrides=["evaluation.n_trials=2"], store=tmp_path, workers=WorkerOptions(jobs=1)
    )
    assert [row["concept"] for row in result.tables()["baselines"]] == [
        "flat",
        "cutout",
        "nominal_cut",
    ]


def test_a_store_given_as_a_new_database_file_is_made_as_that_file(tmp_path, capsys):
    store = tmp_path / "new" / "trials.sqlite"
    options = dict(
        axes="z", ranges="z=1mm", steps="1mm", overrides=HOLD, workers=WorkerOptions(jobs=1)
    )
    result = sweep(MAGNET, out=tmp_path / "job", store=store, **options)
    assert result.store == store and store.is_file() and result.n_simulated > 0
    argv = ["sweep", MAGNET, "--axes", "z", "--range", "z=1mm", "--step", "1mm"]
    printed = _cli(capsys, *argv, "--out", tmp_path / "cli", "--store", store, *_sets(HOLD))
    assert f"{len(result.trials)} trials (0 simulated, the rest from the store)" in printed
