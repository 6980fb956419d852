"""The benchmark's structure and bookkeeping on tiny settings (``benchmarks/bench.py``,
which ``gripopt bench`` runs).

Timings are checked for being measured (positive, finite), never against the targets:
performance is measured by ``gripopt bench``, not by timed tests (docs/performance.md).
"""

import json
import math
import statistics

import numpy as np
import pytest

from tests.conftest import MAGNET, load_benchmark

N_TRIALS = 4
REPEATS = 2
OVERRIDES = [
    "evaluation.n_trials=2",
    "optimizer.method=coordinate",
    "optimizer.n_points=2",
    "optimizer.max_passes=1",
]
# The trapezoid shrunk to one variant, two trials per design and a 20 mm motion; the
# bevel gear (minutes of CoACD on a cold cache) is left out of the timed scenes.
PART_SHAPED_OVERRIDES = [
    "object.variants=[]",
    "uncertainty.generator=sobol",
    "evaluation.n_trials=1",
    "evaluation.motion_distance=20 mm",
    "optimizer.method=coordinate",
    "optimizer.n_points=2",
]
PART_SHAPED_TASKS = {"trapezoid": "tasks/trapezoid_eol.yaml"}


#: The search stage on a 2-design grid of the magnet (d alone).
SEARCH_GRIDS = {"magnet": ("tasks/magnet.yaml", {"d": (2.5e-3, 5e-3, 2)})}


#: A smaller part from elsewhere than the bench's (334 faces in 6 convex shells).
FOREIGN_PART = "random_urdfs/588"
FOREIGN_PART_OVERRIDES = ["sms.grid_points=6"]


@pytest.fixture(scope="module")
def script():
    """benchmarks/bench.py as a module."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        yield load_benchmark("bench", monkeypatch)


@pytest.fixture(scope="module")
def bench(script):
    messages = []
    result = script.run_bench(
        MAGNET,
        n_trials=N_TRIALS,
        repeats=REPEATS,
        with_optimization=True,
        optimization_overrides=OVERRIDES,
        progress=messages.append,
        n_part_trials=2,
        part_shaped_overrides=PART_SHAPED_OVERRIDES,
        part_shaped_tasks=PART_SHAPED_TASKS,
        search_grids=SEARCH_GRIDS,
        foreign_part=FOREIGN_PART,
        foreign_part_overrides=FOREIGN_PART_OVERRIDES,
    )
    return result, messages


def test_result_is_strict_json(bench):
    result, _ = bench
    assert json.loads(json.dumps(result, allow_nan=False)) == result


def test_every_stage_runs_and_reports_progress(bench, script):
    result, messages = bench
    stages = script.STAGES
    assert [s["name"] for s in result["stages"]] == [s.name for s in stages]
    assert messages[: len(stages)] == [s.label for s in stages]
    for key in (
        "machine",
        "settings",
        "overhead",
        "overhead_ratio",
        "throughput",
        "optimization",
        "peak_rss_mb",
        "targets",
        "measurements",
        "pass",
        "all_pass",
    ):
        assert key in result
    assert result["targets"] == script.TARGETS
    assert result["machine"]["cpu_count"] >= 1
    assert result["machine"]["pybullet"] and result["machine"]["numpy"]


def _timings(result):
    yield from (s["seconds"] for s in result["stages"])
    yield from (s["process_cpu_s"] for s in result["stages"])
    for design in result["overhead"].values():
        yield from design["bare_loop"]["repeats"]
        yield from design["evaluator"]["repeats"]
        yield design["ratio"]
        yield from design["ratio_repeats"]
    yield result["overhead_ratio"]
    for n_jobs in ("1", "2"):
        yield from result["throughput"][n_jobs]["repeats"]
        yield from result["throughput"][n_jobs]["simulation_s"]
        yield result["throughput"][n_jobs]["first_call_s"]
    yield result["throughput"]["speedup"]
    for mode in ("skip", "full"):
        for scene in ("magnet", "trapezoid"):
            yield from result["part_shaped"][mode][scene]["repeats"]
        yield result["part_shaped"][mode]["ratio"]
        yield result["part_shaped_end_to_end"][mode]["optimization_s"]
        yield result["part_shaped_end_to_end"][mode]["baselines_s"]
    yield result["part_shaped_end_to_end"]["full"]["magnet_optimization_s"]
    yield result["foreign_part"]["first_evaluation_s"]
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
    overhead = result["overhead"]
    assert set(overhead) == {"start", "slice_middle"}
    for design in overhead.values():
        for section in ("bare_loop", "evaluator"):
            assert len(design[section]["repeats"]) == REPEATS
            assert design[section]["seconds_per_trial"] == min(design[section]["repeats"])
        assert design["ratio"] == pytest.approx(
            design["evaluator"]["seconds_per_trial"] / design["bare_loop"]["seconds_per_trial"]
        )
    assert result["overhead_ratio"] == max(d["ratio"] for d in overhead.values())
    for n_jobs in ("1", "2"):
        rates = result["throughput"][n_jobs]["repeats"]
        assert len(rates) == REPEATS and result["throughput"][n_jobs]["trials_per_s"] == max(rates)
    assert result["throughput"]["speedup"] == pytest.approx(
        result["throughput"]["2"]["trials_per_s"] / result["throughput"]["1"]["trials_per_s"]
    )


def test_engine_costs_are_measured_on_the_same_specs(bench):
    result, _ = bench
    for scene in ("magnet", "trapezoid"):
        section = result["engines"][scene]
        for engine in ("pybullet", "mujoco"):
            assert len(section[engine]["repeats"]) == REPEATS
            assert section[engine]["seconds_per_trial"] == min(section[engine]["repeats"])
        assert section["ratio"] == pytest.approx(
            section["mujoco"]["seconds_per_trial"] / section["pybullet"]["seconds_per_trial"]
        )
    assert result["engines"]["magnet"]["n_trials"] == N_TRIALS + 1  # and the reference
    assert result["engines"]["trapezoid"]["n_trials"] == N_TRIALS // 2


def test_trial_counts_are_consistent(bench):
    result, _ = bench
    per_design = N_TRIALS + 1  # one reference trial: the magnet has no variants
    overhead = result["overhead"]
    assert overhead["start"]["n_trials"] == overhead["slice_middle"]["n_trials"] == per_design
    assert overhead["slice_middle"]["design"]["d"] == pytest.approx(0.005)  # d ∈ [0, 10] mm
    for design in overhead.values():
        assert 0 <= design["n_held"] <= N_TRIALS and design["mean_contacts"] >= 0
    throughput = result["throughput"]
    assert throughput["n_designs"] == 5 and throughput["varied"] == "d"
    assert throughput["1"]["n_trials"] == throughput["2"]["n_trials"] == 5 * per_design
    o = result["optimization"]
    assert o["status"] == "completed" and o["n_jobs"] >= 1
    assert o["trials_per_design"] == 2 + 1
    assert o["n_trials_simulated"] == o["n_designs_simulated"] * o["trials_per_design"]
    assert o["n_points"] == 1 + 4 * 2  # start + 4 variables × 2 grid points × 1 pass
    assert 1 <= o["n_designs_simulated"] <= o["n_points"]
    # A fresh store: what is reused is a finger this run simulated before (at d = 0 the
    # slot's w, α1 and α2 shape nothing); a point the search repeats is neither.
    assert o["n_designs_simulated"] + o["n_designs_reused"] <= o["n_points"]


def test_part_shaped_trials_are_timed_both_ways_in_one_run(bench):
    result, _ = bench
    section = result["part_shaped"]
    for mode in ("skip", "full"):
        times = section[mode]
        assert set(times) == {"magnet", "trapezoid", "ratio", "ratio_repeats"}
        assert times["magnet"]["n_trials"] == N_TRIALS + 1 and times["trapezoid"]["n_trials"] == 2
        # Both scenes of the ratio are timed every repeat, and the ratio is the median of
        # the repeats' own ratios (a slow spell hits both of a repeat alike).
        magnet, trapezoid = times["magnet"]["repeats"], times["trapezoid"]["repeats"]
        assert len(magnet) == len(trapezoid) == REPEATS
        assert times["ratio_repeats"] == pytest.approx([t / m for t, m in zip(trapezoid, magnet)])
        assert times["ratio"] == pytest.approx(np.median(times["ratio_repeats"]))
        for scene in ("magnet", "trapezoid"):
            assert times[scene]["seconds_per_trial"] == min(times[scene]["repeats"])
    # Skipping never adds steps; the full cruise is what the off switch simulates.
    for scene in ("magnet", "trapezoid"):
        assert section["skip"][scene]["mean_steps"] <= section["full"][scene]["mean_steps"]
    end_to_end = result["part_shaped_end_to_end"]
    assert end_to_end["skip"]["optimization_best"] is not None
    assert end_to_end["full"]["magnet_best"] is not None


def test_pass_flags_cover_the_measured_targets(bench, script):
    result, _ = bench
    # the protocol stage measures only with a candidate protocol (its own test below)
    assert set(result["pass"]) == set(script.TARGETS) - {"protocol_ratio"}
    assert all(isinstance(flag, bool) for flag in result["pass"].values())
    assert result["all_pass"] == all(result["pass"].values())


def test_tables_show_every_measurement(bench, script):
    result, _ = bench
    measured = [
        m.name
        for m in script.MEASUREMENTS  # the gear, the pin and a candidate protocol are not run here
        if not m.name.startswith(("gear_", "search_pin_", "protocol_"))
    ]
    assert [row["name"] for row in result["measurements"]] == measured
    table, markdown = script.format_table(result), script.format_markdown(result)
    for row in result["measurements"]:
        for text in (table, markdown):
            assert row["label"] in text and row["display"] in text
            assert row["target_display"] in text
    assert markdown.count("\n| ") == len(measured) + 1  # header + one line per row
    assert "pybullet" in table.splitlines()[0]


def _synthetic(script, overhead_ratio, speedup):
    return {
        "targets": script.TARGETS,
        "overhead": {"start": {"ratio": 1.0}, "slice_middle": {"ratio": overhead_ratio}},
        "throughput": {
            "1": {"trials_per_s": 10.0},
            "2": {"trials_per_s": 10.0 * speedup},
            "speedup": speedup,
        },
    }


def test_upper_and_lower_bound_targets_are_judged_the_right_way(script):
    measurement_rows, pass_flags = script.measurement_rows, script.pass_flags
    rows = measurement_rows(_synthetic(script, 1.3, 1.9))
    by_name = {r["name"]: r for r in rows}
    assert by_name["overhead_start"]["ok"] is True and by_name["overhead_middle"]["ok"] is False
    assert by_name["speedup"]["ok"] is True
    assert pass_flags(rows) == {"overhead_ratio": False, "speedup": True}  # all rows must pass
    rows = measurement_rows(_synthetic(script, 1.2, 1.7))
    by_name = {r["name"]: r for r in rows}
    assert by_name["overhead_middle"]["ok"] is True and by_name["speedup"]["ok"] is False
    assert pass_flags(rows) == {"overhead_ratio": True, "speedup": False}
    assert by_name["throughput_1"]["ok"] is None  # no target


def test_rows_of_stages_not_run_are_left_out(script):
    names = [r["name"] for r in script.measurement_rows(_synthetic(script, 1.0, 2.0))]
    assert names == ["overhead_start", "overhead_middle", "throughput_1", "throughput_2", "speedup"]
    assert "optimization" not in script.format_table(_synthetic(script, 1.0, 2.0))


@pytest.mark.parametrize("keyword, value", [("n_trials", 0), ("repeats", 0), ("n_part_trials", 0)])
def test_invalid_settings_are_refused(script, keyword, value):
    with pytest.raises(ValueError, match=f"'{keyword}' parameter of run_bench"):
        script.run_bench(MAGNET, **{keyword: value})


def test_a_workers_peak_memory_is_its_own_not_its_parents(monkeypatch):
    # ru_maxrss of a reaped child counts the parent's memory the child held between the
    # fork and the exec, so the largest worker is read from each live worker's VmHWM.
    import subprocess
    import sys

    probes = load_benchmark("_bench_probes", monkeypatch)

    child = subprocess.Popen(
        [sys.executable, "-c", "print('up', flush=True); input()"],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert child.stdout.readline().strip() == "up"  # the interpreter runs: exec is done
        peaks = probes.live_children_peaks_kib()
    finally:
        child.communicate("")
    assert peaks and 0 < min(peaks) < 100 * 1024  # a bare interpreter: well under 100 MB
    samples = [[100 * 1024, 200 * 1024], [150 * 1024, 120 * 1024]]
    peak = probes.peak_rss_mb(samples)
    assert (peak["largest_child"], peak["workers"]) == (200.0, 300.0)
    assert peak["total"] == peak["process"] + 300.0


def test_the_search_stage_sets_auto_beside_coordinate_and_the_grid(bench):
    result, _ = bench
    row = result["search"]["magnet"]
    assert row["grid_designs"] == 2
    assert row["regret"] == pytest.approx(row["grid_best_f"] - row["auto_f"])
    assert row["time_ratio"] == pytest.approx(row["auto_s"] / row["coordinate_s"])
    # Each method runs more than once (a run's wall time is noisy) and the medians count.
    for method in ("auto", "coordinate"):
        repeats = row[f"{method}_repeats_s"]
        assert len(repeats) >= 2 and all(seconds > 0 for seconds in repeats)
        assert row[f"{method}_s"] == statistics.median(repeats)
    assert 0 <= row["auto_f"] <= 1 and 0 <= row["grid_best_f"] <= 1
    assert row["auto_trials"] > 0 and row["coordinate_trials"] > 0


def test_the_foreign_part_is_evaluated_in_a_process_of_its_own(bench):
    result, _ = bench
    section = result["foreign_part"]
    assert section["part"] == FOREIGN_PART and section["n_trials"] == 2
    assert section["collision_model"] == "exact" and section["largest_process_mb"] > 0
    assert result["settings"]["foreign_part_overrides"] == FOREIGN_PART_OVERRIDES


def test_the_foreign_part_task_is_the_object_centred_at_40_mm(tmp_path, monkeypatch):
    import trimesh

    from gripopt.task import load_task

    path = load_benchmark("_scenes", monkeypatch).foreign_part_task(FOREIGN_PART, tmp_path)
    mesh = trimesh.load(tmp_path / "part.stl")
    assert mesh.extents.max() == pytest.approx(40.0, rel=1e-6)
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-6)
    task = load_task(path)
    assert task.finger.family == "sms_cutout" and task.evaluation.n_trials == 2


def test_only_the_stages_asked_for_run(script):
    result = script.run_bench(MAGNET, n_trials=1, repeats=1, stages=["sms"])
    assert [stage["name"] for stage in result["stages"]] == ["sms"]
    assert "sms" in result and "overhead" not in result
    with pytest.raises(ValueError, match="Got \\['nope'\\]"):
        script.run_bench(MAGNET, stages=["nope"])


def test_the_stage_option_names_every_stage_and_refuses_others(script, capsys):
    from gripopt.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert all(stage.name in text for stage in script.STAGES)
    assert main(["bench", "--stage", "nope"]) == 2
    err = capsys.readouterr().err
    assert "--stage" in err and "foreign_part" in err and "Traceback" not in err


def test_without_the_source_checkout_the_command_says_what_to_do(monkeypatch, tmp_path, capsys):
    from gripopt.cli import main
    from gripopt.jobs import bench as job

    # gripopt installed from a wheel: no benchmarks/ beside the package
    monkeypatch.setattr(job, "BENCHMARKS", tmp_path / "benchmarks")
    # the loader itself, not the script it has loaded once for this session
    monkeypatch.setattr(job, "bench_script", job.bench_script.__wrapped__)
    assert main(["bench", "--stage", "sms"]) == 2
    err = capsys.readouterr().err
    assert "source checkout" in err and "pip install -e ." in err and "Traceback" not in err


def test_the_protocol_stage_runs_each_job_with_todays_protocol_and_the_candidate(script):
    """On the shrunk scenes (no gear, no six-variable run): every job's time both ways and
    their ratio, and per engine the steps and cost of a trial; a shorter rest window takes
    fewer steps on the magnet, whose part rests through the lift."""
    candidate = ["evaluation.rest_time=20 ms"]
    result = script.run_bench(
        MAGNET,
        n_trials=2,
        repeats=1,
        optimization_overrides=OVERRIDES,
        part_shaped_overrides=PART_SHAPED_OVERRIDES,
        part_shaped_tasks=PART_SHAPED_TASKS,
        protocol_overrides=candidate,
        stages=["protocol"],
    )
    section = result["protocol"]
    assert section["overrides"] == candidate
    jobs = ("magnet_optimization_s", "sms_optimization_s", "sms_baselines_s")
    assert set(section["ratios"]) == set(jobs)  # nor the gear nor the six-variable run
    for job in jobs:
        today, changed = section["today"][job], section["candidate"][job]
        assert today > 0 and changed > 0
        assert section["ratios"][job] == changed / today
    for scene in ("magnet", "trapezoid"):
        for engine in ("pybullet", "mujoco"):
            for mode in ("today", "candidate"):
                entry = section[mode][f"{scene}_{engine}"]
                assert entry["seconds_per_trial"] > 0 and entry["steps"] > 0
        assert (
            section["candidate"]["magnet_pybullet"]["steps"]
            < (section["today"]["magnet_pybullet"]["steps"])
        )
    names = {row["name"] for row in result["measurements"]}
    assert "protocol_magnet_optimization_ratio" in names
    assert "protocol_gear_baselines_ratio" not in names
    assert "protocol_hybrid_optimization_ratio" not in names
    assert set(result["pass"]) == {"protocol_ratio", "peak_rss_mb"}


def test_without_a_candidate_the_protocol_stage_measures_nothing(script):
    result = script.run_bench(MAGNET, n_trials=1, repeats=1, stages=["protocol"])
    assert "protocol" not in result
    assert [stage["name"] for stage in result["stages"]] == ["protocol"]


def test_a_bad_candidate_protocol_is_refused_before_the_work(capsys):
    from gripopt.cli import main

    assert main(["bench", "--stage", "protocol", "--protocol", "evaluation.rest_time=0 ms"]) == 2
    err = capsys.readouterr().err
    assert "evaluation.rest_time" in err and "Traceback" not in err
