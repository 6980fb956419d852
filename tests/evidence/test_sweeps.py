"""Offset sweeps and sim-vs-real from the command line (cutout paper §4)."""

import csv

import numpy as np

from gripopt.cli import main
from gripopt.common.perturb import AXES
from gripopt.evidence.outcomes import OUTCOME_OF_STATUS
from gripopt.evidence.real_trials import read_real_trials, real_trials_csv
from gripopt.evidence.sweep_sets import sweep_trial_set
from tests.conftest import MAGNET

SMALL = ["--set", "evaluation.hold_time=0.05 s"]


def test_sweep_writes_the_table_and_the_plot(tmp_path, capsys):
    out = tmp_path / "sweep"
    code = main(
        [
            "sweep",
            str(MAGNET),
            "--axes",
            "z,Rx",
            "--range",
            "z=2mm,Rx=6deg",
            "--step",
            "1mm,3deg",
            "--out",
            str(out),
            "--store",
            str(tmp_path / "store"),
            "--jobs",
            "1",
            *SMALL,
        ]
    )
    assert code == 0, capsys.readouterr().err
    rows = list(csv.DictReader((out / "sweep.csv").open()))
    assert [(r["axis"], r["offset"], r["unit"]) for r in rows] == [
        ("z", "-2", "mm"),
        ("z", "-1", "mm"),
        ("z", "0", "mm"),
        ("z", "1", "mm"),
        ("z", "2", "mm"),
        ("Rx", "-6", "deg"),
        ("Rx", "-3", "deg"),
        ("Rx", "0", "deg"),
        ("Rx", "3", "deg"),
        ("Rx", "6", "deg"),
    ]
    for r in rows:
        total = float(r["success"]) + float(r["misaligned"]) + float(r["failure"])
        assert total == 1.0 and r["n"] == "1"
    assert (out / "plots" / "sweep.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_compare_with_its_own_simulation_agrees_perfectly(tmp_path, capsys):
    """A 'real' CSV made from a simulated sweep: κ = 1, every majority agrees."""
    from gripopt.evaluation.evaluator import Evaluator
    from gripopt.evaluation.parallel import Executor
    from gripopt.evidence.sweeps import simulate_sweep
    from gripopt.search.store import Store
    from gripopt.task import load_task

    task = load_task(MAGNET, ["evaluation.hold_time=0.05 s", "finger.d=5 mm"])
    trials = sweep_trial_set(["x", "z"], {"x": 2e-3, "z": 2e-3}, {"x": 1e-3, "z": 1e-3})
    with Executor(n_jobs=1) as executor, Store(tmp_path / "store") as store:
        outcome = simulate_sweep(Evaluator(task, executor), store, task.design, trials)
    perturbed = ~trials.is_reference
    statuses = [s for s, keep in zip(outcome.statuses, perturbed) if keep]
    real_csv = tmp_path / "real.csv"
    real_csv.write_text(
        real_trials_csv(
            trials.axis_of_trial[perturbed],
            trials.offsets[perturbed],
            [OUTCOME_OF_STATUS[s] for s in statuses],
            comment="made from a simulation",
        )
    )
    out = tmp_path / "compare"
    code = main(
        [
            "compare",
            str(MAGNET),
            "--real",
            str(real_csv),
            "--out",
            str(out),
            "--store",
            str(tmp_path / "store"),
            "--jobs",
            "1",
            "--set",
            "evaluation.hold_time=0.05 s",
            "--set",
            "finger.d=5 mm",
        ]
    )
    printed = capsys.readouterr().out
    assert code == 0
    lines = [line.split() for line in printed.splitlines() if line[:2] in ("x ", "z ")]
    assert len(lines) == 2
    for _, agreement, kappa in lines:
        assert float(agreement) == 1.0 and float(kappa) == 1.0
    report = (out / "report.html").read_text()
    assert "Agreement per axis" in report and report.count("data:image/png;base64,") == 2


def test_compare_reports_bad_rows_with_line_numbers(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("axis,offset,unit,outcome\ny,1,mm,success\ny,abc,mm,success\nq,1,mm,sucess\n")
    code = main(["compare", str(MAGNET), "--real", str(bad), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "line 3" in err and "line 4" in err and "did you mean 'success'" in err


def test_sweep_rejects_an_unknown_axis_and_a_missing_range(tmp_path, capsys):
    assert main(["sweep", str(MAGNET), "--axes", "q", "--out", str(tmp_path)]) == 2
    assert "unknown axis 'q'" in capsys.readouterr().err
    # The magnet task has no uncertainty on y: a y sweep needs a range.
    assert main(["sweep", str(MAGNET), "--axes", "y", "--out", str(tmp_path)]) == 2
    assert "no uncertainty bound on y" in capsys.readouterr().err


def test_bundled_real_trials_example_reads():
    real = read_real_trials(MAGNET.parent / "magnet_real_trials_example.csv")
    assert len(real) > 0 and set(np.unique(real.table().axes)) <= set(AXES)
