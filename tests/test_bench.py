"""The benchmark's structure and bookkeeping on tiny settings.

Timings are checked for being measured (positive, finite), never against the targets:
performance is measured by ``gripopt bench``, not by timed tests (DESIGN §10).
"""

import json
import math

import pytest

from gripopt.bench import (
    MEASUREMENTS,
    STAGES,
    TARGETS,
    format_markdown,
    format_table,
    measurement_rows,
    run_bench,
)

from .conftest import MAGNET

N_TRIALS = 4
REPEATS = 2
OVERRIDES = ["evaluation.n_trials=2", "optimizer.n_points=2", "optimizer.max_passes=1"]


@pytest.fixture(scope="module")
def bench():
    messages = []
    result = run_bench(
        MAGNET,
        n_trials=N_TRIALS,
        repeats=REPEATS,
        with_optimization=True,
        optimization_overrides=OVERRIDES,
        progress=messages.append,
    )
    return result, messages


def test_result_is_strict_json(bench):
    result, _ = bench
    assert json.loads(json.dumps(result, allow_nan=False)) == result


def test_every_stage_runs_and_reports_progress(bench):
    result, messages = bench
    assert [s["name"] for s in result["stages"]] == [s.name for s in STAGES]
    assert messages[: len(STAGES)] == [s.label for s in STAGES]
    for key in (
        "machine",
        "bare_loop",
        "evaluator",
        "overhead_ratio",
        "throughput",
        "optimization",
        "peak_rss_mb",
        "targets",
        "measurements",
        "pass",
    ):
        assert key in result
    assert result["targets"] == TARGETS
    assert result["machine"]["cpu_count"] >= 1
    assert result["machine"]["pybullet"] and result["machine"]["numpy"]


def _timings(result):
    yield from (s["seconds"] for s in result["stages"])
    yield from result["bare_loop"]["repeats"]
    yield from result["evaluator"]["repeats"]
    yield result["overhead_ratio"]
    yield from result["overhead_ratio_repeats"]
    for n_jobs in ("1", "2"):
        yield from result["throughput"][n_jobs]["repeats"]
        yield result["throughput"][n_jobs]["first_call_s"]
    yield result["throughput"]["speedup"]
    yield result["optimization"]["wall_time_s"]
    yield result["optimization"]["run_wall_time_s"]
    yield from result["peak_rss_mb"].values()


def test_every_timing_is_positive_and_finite(bench):
    result, _ = bench
    timings = list(_timings(result))
    assert all(isinstance(t, float) and math.isfinite(t) and t > 0 for t in timings), timings
    assert result["throughput"]["2"]["cold_start_s"] >= 0


def test_the_best_of_the_repeats_is_reported(bench):
    result, _ = bench
    for section in ("bare_loop", "evaluator"):
        assert len(result[section]["repeats"]) == REPEATS
        assert result[section]["seconds_per_trial"] == min(result[section]["repeats"])
    assert result["overhead_ratio"] == pytest.approx(
        result["evaluator"]["seconds_per_trial"] / result["bare_loop"]["seconds_per_trial"]
    )
    for n_jobs in ("1", "2"):
        rates = result["throughput"][n_jobs]["repeats"]
        assert len(rates) == REPEATS and result["throughput"][n_jobs]["trials_per_s"] == max(rates)
    assert result["throughput"]["speedup"] == pytest.approx(
        result["throughput"]["2"]["trials_per_s"] / result["throughput"]["1"]["trials_per_s"]
    )


def test_trial_counts_are_consistent(bench):
    result, _ = bench
    per_design = N_TRIALS + 1  # one reference trial: the magnet has no variants
    assert result["bare_loop"]["n_trials"] == result["evaluator"]["n_trials"] == per_design
    throughput = result["throughput"]
    assert throughput["n_designs"] == 5 and throughput["varied"] == "d"
    assert throughput["1"]["n_trials"] == throughput["2"]["n_trials"] == 5 * per_design
    o = result["optimization"]
    assert o["status"] == "completed" and o["n_jobs"] >= 1
    assert o["trials_per_design"] == 2 + 1
    assert o["n_trials_simulated"] == o["n_designs_simulated"] * o["trials_per_design"]
    assert o["n_points"] == 1 + 4 * 2  # start + 4 variables × 2 grid points × 1 pass
    assert 1 <= o["n_designs_simulated"] <= o["n_points"]
    assert o["n_designs_reused"] == 0  # a fresh store: nothing reused from earlier runs


def test_pass_flags_cover_the_measured_targets(bench):
    result, _ = bench
    assert set(result["pass"]) == set(TARGETS)
    assert all(isinstance(flag, bool) for flag in result["pass"].values())
    assert result["all_pass"] == all(result["pass"].values())


def test_tables_show_every_measurement(bench):
    result, _ = bench
    assert [row["name"] for row in result["measurements"]] == [m.name for m in MEASUREMENTS]
    table, markdown = format_table(result), format_markdown(result)
    for row in result["measurements"]:
        for text in (table, markdown):
            assert row["label"] in text and row["display"] in text
            assert row["target_display"] in text
    assert markdown.count("\n| ") == len(MEASUREMENTS) + 1  # header + one line per row
    assert "pybullet" in table.splitlines()[0]


def _synthetic(overhead_ratio, speedup):
    return {
        "targets": TARGETS,
        "overhead_ratio": overhead_ratio,
        "throughput": {
            "1": {"trials_per_s": 10.0},
            "2": {"trials_per_s": 10.0 * speedup},
            "speedup": speedup,
        },
    }


def test_upper_and_lower_bound_targets_are_judged_the_right_way():
    rows = {r["name"]: r for r in measurement_rows(_synthetic(1.3, 1.9))}
    assert rows["overhead_ratio"]["ok"] is False and rows["speedup"]["ok"] is True
    rows = {r["name"]: r for r in measurement_rows(_synthetic(1.2, 1.7))}
    assert rows["overhead_ratio"]["ok"] is True and rows["speedup"]["ok"] is False
    assert rows["throughput_1"]["ok"] is None  # no target


def test_rows_of_stages_not_run_are_left_out():
    names = [r["name"] for r in measurement_rows(_synthetic(1.0, 2.0))]
    assert names == ["overhead_ratio", "throughput_1", "throughput_2", "speedup"]
    assert "optimization" not in format_table(_synthetic(1.0, 2.0))


@pytest.mark.parametrize("keyword, value", [("n_trials", 0), ("repeats", 0)])
def test_invalid_settings_are_refused(keyword, value):
    with pytest.raises(ValueError, match=f"'{keyword}' parameter of run_bench"):
        run_bench(MAGNET, **{keyword: value})
