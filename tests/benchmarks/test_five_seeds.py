"""benchmarks/five_seeds.py compares the chosen design with the grid best, seed by seed."""

import math

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task
from tests.conftest import MAGNET, load_benchmark

#: 4 trials: one fidelity step of 5 trials a design (the reference too); 60 trials: the
#: auto search's screen of 8 designs and a little more, seconds a seed.
OVERRIDES = ["evaluation.n_trials=4", "optimizer.budget=60"]
#: Two designs of the dense grid, one the search could never land on exactly.
GRID = [
    {"d": 5e-3, "w": 2.5e-3, "alpha1": math.radians(60), "alpha2": math.radians(90)},
    {"d": 7.5e-3, "w": 1.25e-3, "alpha1": math.radians(90), "alpha2": math.radians(60)},
]
FIELDS = (
    "seed",
    "fresh_seed",
    "chosen_values",
    "chosen_f_search",
    "chosen_f_fresh",
    "chosen_f_fresh_reevaluated",
    "reevaluation_matches",
    "grid_best_values",
    "grid_best_f_search",
    "grid_best_f_fresh",
    "grid_best_f_fresh_interval",
    "verdict",
    "passes",
)


def _load_script(monkeypatch):
    return load_benchmark("five_seeds", monkeypatch)


def test_a_row_per_seed_with_the_chosen_and_the_grid_best(tmp_path, monkeypatch):
    script = _load_script(monkeypatch)
    # One worker in this process: for 5-trial batches a pool costs more than it saves.
    rows = script.measure([1, 2], tmp_path / "store", OVERRIDES, grid=GRID, n_jobs=1)
    assert [row["seed"] for row in rows] == [1, 2]
    for row in rows:
        assert all(field in row for field in FIELDS), set(FIELDS) - set(row)
        assert row["grid_best_values"] in GRID
        assert set(row["chosen_values"]) == {"d", "w", "alpha1", "alpha2"}
        for key in ("chosen_f_search", "chosen_f_fresh", "grid_best_f_search", "grid_best_f_fresh"):
            assert 0.0 <= row[key] <= 1.0, (key, row[key])
        low, high = row["grid_best_f_fresh_interval"]
        assert low <= high
        assert row["verdict"] in ("inside", "above", "below")
        assert row["passes"] == (row["verdict"] != "below")
        assert row["chosen_f_fresh_reevaluated"] == row["chosen_f_fresh"]
        assert row["reevaluation_matches"]

    # The chosen fresh f is what an evaluator of the test's own gives on the fresh set.
    row = rows[1]
    task = load_task(MAGNET, [*OVERRIDES, "evaluation.seed=2"])
    with Executor(n_jobs=1) as executor:
        fresh = Evaluator(task, executor, seed=row["fresh_seed"])
        evaluation = fresh.evaluate(task.design.with_values(row["chosen_values"]))
    assert evaluation.objective == row["chosen_f_fresh"]

    table = script.markdown_table(rows)
    assert sum(line.startswith("| ") for line in table.splitlines()) == 1 + len(rows)
    assert "mm" in table and "°" in table


def test_a_race_setting_is_applied_and_a_bad_one_refused(monkeypatch):
    import argparse

    import pytest

    from gripopt.search import race

    script = _load_script(monkeypatch)
    for name in ("N_LOCAL", "SHRINK"):
        monkeypatch.setattr(race, name, getattr(race, name))  # restored after the test
    parser = argparse.ArgumentParser()
    script.set_race_setting("N_LOCAL=8", parser)
    script.set_race_setting("SHRINK=1.41", parser)
    assert race.N_LOCAL == 8 and isinstance(race.N_LOCAL, int) and race.SHRINK == 1.41
    assert set(script.RACE_RANGES) == set(script.RACE_SETTINGS)
    for bad in ("BUDGET=3", "N_LOCAL=eight", "N_LOCAL=", "N_LOCAL=12", "SHRINK=0.5"):
        with pytest.raises(SystemExit):
            script.set_race_setting(bad, parser)
    assert race.N_LOCAL == 8


def test_a_probe_scores_given_designs_on_each_seeds_sets_through_the_store(tmp_path, monkeypatch):
    script = _load_script(monkeypatch)
    rows = script.probe(GRID, [2], tmp_path / "store", OVERRIDES, n_jobs=1)
    assert [(row["seed"], row["values"]) for row in rows] == [(2, GRID[0]), (2, GRID[1])]
    task = load_task(MAGNET, [*OVERRIDES, "evaluation.seed=2"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        for row, values in zip(rows, GRID):
            # the search set's f is the evaluator's own on seed 2
            assert row["f_search"] == evaluator.evaluate(task.design.with_values(values)).objective
            low, high = row["f_fresh_interval"]
            assert low <= row["f_fresh"] <= high
    table = script.probe_table(rows)
    assert table.count("| 2 | d 5.00 mm") == 1 and table.count("| 2 |") == 2
    assert script._probe_design("7.5,2.5,30,30") == {
        "d": 7.5e-3,
        "w": 2.5e-3,
        "alpha1": math.radians(30),
        "alpha2": math.radians(30),
    }
