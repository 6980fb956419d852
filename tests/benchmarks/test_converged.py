"""benchmarks/converged.py: levels of the timestep on both engines, against the finest."""

import pytest

from tests.conftest import load_benchmark


@pytest.fixture
def script(monkeypatch):
    return load_benchmark("converged", monkeypatch)


def test_a_level_scales_the_solver_iterations_with_the_step(script):
    assert script.level_overrides(0.25) == [
        "evaluation.timestep=0.25 ms",
        "evaluation.solver_iterations=200",
    ]


def test_every_level_of_every_engine_is_set_against_that_engines_finest(script):
    rows = script.measure([1.0, 0.5], n_trials=2, groups=["magnet"], n_jobs=2)
    assert len(rows) == 3 * 2 * 2  # three magnet designs, two engines, two levels
    for row in rows:
        assert row["n_trials"] == 2
        assert 0.0 <= row["with_other_engine"] <= 1.0
        if row["step_ms"] == 0.5:  # the finest level against itself
            assert row["with_finest"] == 1.0
            assert row["f_interval"] == (0.0, 0.0) and row["f_agrees"]
    table = script.markdown_table(rows)
    assert table.count("\n") == len(rows) + 1
    lines = script.summary(rows).splitlines()
    assert len(lines) == 4 and lines[1].startswith("pybullet at 0.5 ms")
    assert "3 of 3 scenes agree statistically" in lines[1]
