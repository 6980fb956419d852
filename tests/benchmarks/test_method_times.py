"""benchmarks/method_times.py times `gripopt optimize` by method, alternately, in one run."""

import pytest

from tests.conftest import MAGNET, load_benchmark

#: 2 trials a design, a 2-point coordinate pass of one variable and an auto budget of a
#: few designs: seconds a run.
OVERRIDES = [
    "evaluation.n_trials=2",
    "optimizer.n_points=2",
    "optimizer.max_passes=1",
    "optimizer.budget=12",
    "finger.w=0 mm",
    "finger.alpha1=90 deg",
    "finger.alpha2=90 deg",
]


def test_each_method_runs_and_the_ratio_is_of_the_medians(monkeypatch, tmp_path):
    script = load_benchmark("method_times", monkeypatch)
    result = script.measure(
        MAGNET, repeats=1, overrides=OVERRIDES, jobs=1, cache=tmp_path / "cache"
    )
    runs = result["runs"]
    assert [(run["method"], run["round"]) for run in runs] == [("coordinate", 1), ("auto", 1)]
    for run in runs:
        assert run["seconds"] > 0
        assert 0.0 <= run["objective"] <= 1.0
        # each run into a fresh output root: nothing taken from another run's store
        assert run["designs_simulated"] >= 1 and run["trials_simulated"] >= 1
        assert run["design"].startswith("d=")
    medians = result["median_s"]
    assert medians == {run["method"]: run["seconds"] for run in runs}
    assert result["ratio"] == pytest.approx(medians["auto"] / medians["coordinate"])
    table = script.markdown(result)
    assert table.count("| coordinate |") == 1 and table.count("| auto |") == 1
    assert "auto / coordinate" in table


def test_a_method_named_twice_is_refused(monkeypatch):
    script = load_benchmark("method_times", monkeypatch)
    with pytest.raises(ValueError, match="more than once"):
        script.measure(MAGNET, methods=["auto", "auto"])


def test_a_failing_run_raises_with_the_commands_error(monkeypatch, tmp_path):
    script = load_benchmark("method_times", monkeypatch)
    with pytest.raises(RuntimeError, match="exited 2"):
        script.measure(tmp_path / "missing.yaml", repeats=1, cache=tmp_path / "cache")


def test_the_tie_lines_are_the_header_and_its_designs(monkeypatch):
    script = load_benchmark("method_times", monkeypatch)
    printed = "\n".join(
        [
            "run X: completed, 12 points, 9 designs simulated (612 trials), 0 taken from the "
            "store, 3.0 s",
            "best: B=11.7mm  f = 0.3902",
            "2 designs tie with the highest f on the whole trial set (paired ...)",
            "B=14.5mm: f 0.3948, difference [+0.0000, +0.0000]",
            "B=11.7mm: f 0.3902, difference [-0.0170, +0.0079]",
            "print: left_base.stl: watertight",
        ]
    )
    record = script._run_record(printed)
    assert record == {
        "design": "B=11.7mm",
        "objective": 0.3902,
        "designs_simulated": 9,
        "trials_simulated": 612,
        "ties": printed.splitlines()[2:5],
    }
    with pytest.raises(RuntimeError, match="no run summary"):
        script._run_record("nothing printed")
