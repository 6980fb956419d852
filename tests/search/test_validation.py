"""The optimum, validated: the best designs re-evaluated on a fresh trial set."""

import numpy as np
import pytest

from gripopt import WorkerOptions
from gripopt.cli import main
from gripopt.evaluation.evaluator import Evaluator, objective_intervals
from gripopt.evaluation.parallel import Executor
from gripopt.search.store import Store
from gripopt.search.validation import N_VALIDATED, validation_seed
from gripopt.task import load_task
from tests.conftest import MAGNET

# d alone free and capped at 2.5 mm (deeper is better on the magnet: the best design sits
# on that bound), 4 trials per variant, a 3-point slice.
SMALL = [
    "evaluation.n_trials=4",
    "optimizer.method=coordinate",
    "optimizer.n_points=3",
    "optimizer.max_passes=1",
    "finger.d={min: 0 mm, max: 2.5 mm}",
    "finger.w=0 mm",
    "finger.alpha1=90 deg",
    "finger.alpha2=90 deg",
]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("validated")
    args = ["optimize", str(MAGNET), "--out", str(out), "--jobs", "2"]
    assert main(args + [a for o in SMALL for a in ("--set", o)]) == 0
    with Store(out) as store:
        (record,) = store.runs()
    return out, record


def test_the_fresh_set_is_disjoint_from_the_search_set(run):
    _, record = run
    validation = record["best"]["validation"]
    task = load_task(MAGNET, SMALL)
    assert validation["seed"] == validation_seed(task.evaluation.seed) != task.evaluation.seed
    with Executor(n_jobs=1) as executor:
        search = Evaluator(task, executor).trials
        fresh = Evaluator(task, executor, seed=validation["seed"]).trials
    assert len(fresh) == len(search)  # the same size
    searched = {tuple(d) for d in search.deltas[~search.is_reference]}
    assert not searched & {tuple(d) for d in fresh.deltas[~fresh.is_reference]}


def test_the_top_designs_carry_both_figures_with_intervals(run):
    _, record = run
    rows = record["best"]["validation"]["designs"]
    assert 1 <= len(rows) <= N_VALIDATED
    assert rows[0]["values"] == pytest.approx(
        {**load_task(MAGNET, SMALL).design.values(), **record["best"]["values"]}
    )
    objectives = [row["f_search"] for row in rows]
    assert objectives == sorted(objectives, reverse=True)
    for row in rows:
        for name in ("f_search", "f_fresh", "S_fresh"):
            low, high = row[f"{name}_interval"]
            assert 0.0 <= low <= row[name] <= high <= 1.0, name


def test_the_summary_best_yaml_and_report_say_it_and_warn_of_the_bound(run, capsys):
    out, record = run
    run_dir = next((out / "magnet").iterdir())
    best_yaml = (run_dir / "best.yaml").read_text()
    assert "# validated: f on the search set" in best_yaml
    assert f"seed {validation_seed(1)}" in best_yaml
    assert record["best"]["values"]["d"] == pytest.approx(2.5e-3)
    warning = "the best design sits on the upper bound of d (2.5 mm)"
    assert warning in best_yaml
    assert warning in (run_dir / "report.html").read_text()


def test_objective_interval_is_reproducible_and_holds_f():
    task = load_task(MAGNET, SMALL)
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor)
        evaluation = evaluator.evaluate(task.design.with_values({"d": 2.5e-3}))
        first = evaluator.objective_interval(evaluation)
        assert first == evaluator.objective_interval(evaluation)
    assert first[0] <= evaluation.objective <= first[1]
    assert first[0] < first[1]  # four trials per variant leave real spread
    assert np.isfinite(first).all()


def test_design_best_and_run_take_the_last_runs_best(run, tmp_path, capsys):
    out, record = run
    sets = [a for o in [*SMALL, f"output={out}"] for a in ("--set", o)]
    capsys.readouterr()
    assert (
        main(["export", str(MAGNET), "--design", "best", "--out", str(tmp_path / "a"), *sets]) == 0
    )
    first = capsys.readouterr().out.splitlines()[0]
    assert first.startswith("design: d=2.5mm") and record["run_dir"] in first
    assert (
        main(
            ["export", str(MAGNET), "--run", record["run_dir"], "--out", str(tmp_path / "b"), *sets]
        )
        == 0
    )
    assert capsys.readouterr().out.splitlines()[0].startswith("design: d=2.5mm")
    assert (tmp_path / "a" / "left.stl").read_bytes() == (tmp_path / "b" / "left.stl").read_bytes()
    # Without --design the task's own design is used, and the run is pointed out.
    assert main(["export", str(MAGNET), "--out", str(tmp_path / "c"), *sets]) == 0
    assert capsys.readouterr().out.startswith("note: a finished run of this task exists")


def test_design_best_without_a_finished_run_is_a_clear_error(tmp_path, capsys):
    args = [
        "export",
        str(MAGNET),
        "--design",
        "best",
        "--out",
        str(tmp_path / "x"),
        "--set",
        f"output={tmp_path}",
    ]
    assert main(args) == 2
    assert "no finished run of task 'magnet'" in capsys.readouterr().err


def test_history_is_in_display_units_named_in_its_header(run):
    out, _ = run
    run_dir = next((out / "magnet").iterdir())
    header, *rows = (run_dir / "history.csv").read_text().splitlines()
    columns = header.split(",")
    assert "d_mm" in columns and "d" not in columns
    depths = {float(row.split(",")[columns.index("d_mm")]) for row in rows}
    assert depths == {0.0, 1.25, 2.5}  # the 3-point slice of 0 … 2.5 mm, in mm


def test_a_damaged_store_only_matters_when_its_run_is_asked_for(tmp_path, capsys):
    (tmp_path / "gripopt.sqlite").write_bytes(b"not a database" * 100)
    sets = ["--set", f"output={tmp_path}"]
    assert main(["export", str(MAGNET), "--out", str(tmp_path / "a"), *sets]) == 0
    assert (
        main(["export", str(MAGNET), "--design", "best", "--out", str(tmp_path / "b"), *sets]) == 2
    )
    assert "gripopt.sqlite" in capsys.readouterr().err


def test_a_factorial_set_is_validated_on_the_search_set_only_and_says_so(tmp_path):
    """No seed changes a factorial set: a "fresh" set would be the search set again, so
    the validation does not claim one (nor advise more evaluation.n_trials)."""
    from gripopt.jobs.optimize import optimize

    result = optimize(
        MAGNET,
        overrides=[*SMALL, "uncertainty.generator=factorial"],
        out=tmp_path,
        workers=WorkerOptions(jobs=1),
    )
    validation = result.validation
    assert validation["fresh"] is False and validation["seed"] is None
    assert validation["generator"] == "factorial"
    assert validation["n_trials_total"] == 2**4 + 1  # x, z, Rx, Ry corners and the reference
    rows = validation["designs"]
    assert rows and all(row["f_fresh"] is None and row["S_fresh"] is None for row in rows)
    for row in rows:
        for name in ("f_search", "S_search"):
            low, high = row[f"{name}_interval"]
            assert 0.0 <= low <= row[name] <= high <= 1.0, name
    best_yaml = (result.run_dir / "best.yaml").read_text()
    assert (
        "# validated on the search set only: the factorial trial set is the same for "
        "every seed, so no fresh set can be drawn"
    ) in best_yaml
    assert "fresh set (seed" not in best_yaml
    table = result.tables()["validation"]
    assert table[0]["f_search"] == rows[0]["f_search"] and table[0]["f_fresh"] is None


def test_overlapping_top_designs_on_a_seedless_set_are_told_how_to_separate_them():
    from gripopt.search.validation import _validation_warnings

    task = load_task(MAGNET, [*SMALL, "uncertainty.generator=factorial"])
    rows = [
        {"values": {"d": 1e-3}, "f_search_interval": [0.50, 0.60], "f_fresh_interval": None},
        {"values": {"d": 2e-3}, "f_search_interval": [0.55, 0.65], "f_fresh_interval": None},
    ]
    (warning,) = _validation_warnings(task, rows)
    assert warning.startswith(
        "the top designs are not distinguishable on the factorial "
        "trial set, which no other seed changes (f [0.500, 0.600]"
    )
    assert "uncertainty.generator: sobol" in warning
    rows[1]["f_search_interval"] = [0.61, 0.70]  # apart: nothing to say
    assert _validation_warnings(task, rows) == []


def test_intervals_computed_on_the_workers_are_those_computed_here():
    task = load_task(MAGNET, SMALL)
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor)
        evaluations = evaluator.evaluate_many([task.design, task.design.with_values({"d": 2.5e-3})])
        here = [evaluator.objective_interval(evaluation) for evaluation in evaluations]
        inputs = [evaluator.bootstrap_inputs(evaluation) for evaluation in evaluations]
        assert objective_intervals(executor, inputs) == here
    assert here[0] != here[1]


@pytest.mark.parametrize("weight_of_c, n_resampled", [(0, 0), (0.1, 500)])
def test_the_bootstrap_resamples_only_the_indices_f_weighs(weight_of_c, n_resampled, monkeypatch):
    # f reads only the indices of weight > 0: C (a kd-tree merge per resample) is left
    # out of the magnet's resamples, where its weight is 0.
    from gripopt.evaluation import quality

    task = load_task(MAGNET, [*SMALL, f"objective.weights.C={weight_of_c}"])
    calls = []
    coverage_index = quality.coverage_index
    monkeypatch.setattr(
        quality, "coverage_index", lambda *args: calls.append(1) or coverage_index(*args)
    )
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        evaluation = evaluator.evaluate(task.design.with_values({"d": 2.5e-3}))
        calls.clear()
        low, high = evaluator.objective_interval(evaluation)
    assert len(calls) == n_resampled
    assert low <= evaluation.objective <= high
