"""The auto search as a run: fidelity steps in the store, ties on the record, its
figures, and runs that repeat and resume bit for bit."""

import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from gripopt import WorkerOptions
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.optimize import optimize
from gripopt.report import search_plots
from gripopt.search import race
from gripopt.search.run import (
    StoredEvaluations,
    fidelity_levels,
    infeasible_document,
    search_budget,
)
from gripopt.search.store import Store
from gripopt.task import load_task
from tests.conftest import MAGNET, ROOT

# The magnet with two free variables (d, α1), 10 trials (fidelity steps 5 and 10) and a
# budget of 300 trials: a screen of 8, then one refinement round of 16.
AUTO = [
    "evaluation.n_trials=10",
    "optimizer.method=auto",
    "optimizer.budget=300",
    "finger.w=0 mm",
    "finger.alpha2=60 deg",
    "finger.alpha1={min: 30 deg, max: 120 deg, start: 90 deg}",
    "finger.d={min: 2.5 mm, max: 10 mm, start: 5 mm}",
]
#: The files whose bytes do not depend on the run id, the time or the directory.
DETERMINISTIC = (
    "task.resolved.yaml",
    "best.yaml",
    "fingers/left.stl",
    "fingers/right.stl",
    "history.csv",
    "trials.csv",
    "plots/slices.png",
    "plots/design_space.png",
    "plots/race.png",
)


def _run_dir(root: Path) -> Path:
    (run_dir,) = (root / "magnet").iterdir()
    return run_dir


@pytest.fixture(scope="module")
def first(tmp_path_factory):
    root = tmp_path_factory.mktemp("auto")
    return root, optimize(MAGNET, out=root, workers=WorkerOptions(jobs=2), overrides=AUTO)


def test_the_levels_halve_the_trial_set_and_a_sweep_has_one():
    assert fidelity_levels(load_task(MAGNET)) == (5, 10, 20, 40)
    assert fidelity_levels(load_task(MAGNET, ["evaluation.n_trials=12"])) == (6, 12)
    assert fidelity_levels(load_task(MAGNET, ["evaluation.n_trials=8"])) == (8,)
    sweep = load_task(MAGNET, ["uncertainty.generator=sweep"])
    assert fidelity_levels(sweep) == (sweep.evaluation.n_trials,)


def test_a_fidelity_step_is_the_first_trials_of_the_one_set():
    task = load_task(MAGNET, ["evaluation.n_trials=10"])
    with Executor(n_jobs=1) as executor:
        whole = Evaluator(task, executor)
        five = whole.first_trials(5)
        drawn = Evaluator(task, executor, n_trials=5)  # the same seed, 5 drawn
    assert len(five.trials) == 6 and five.trials.is_reference[0]
    np.testing.assert_array_equal(five.trials.deltas, whole.trials.deltas[:6])
    # a Sobol set's first trials are those a smaller set of the same seed draws
    np.testing.assert_array_equal(five.trials.deltas, drawn.trials.deltas)
    design = task.design
    assert five.key(design) != whole.key(design)  # each step is an evaluation of its own
    assert whole.first_trials(10) is whole
    with pytest.raises(ValueError, match="n_trials"):
        whole.first_trials(11)
    assert search_budget(task, whole) == 24 * whole.trial_count(1)


def test_a_design_that_cannot_be_built_is_on_the_record_as_not_simulated(tmp_path):
    # It then costs none of the auto search's budget (tests/search/test_race.py).
    task = load_task(MAGNET, ["evaluation.n_trials=5"])
    # its cutout breaks into a mount hole (a design of the magnet's reference run)
    unbuildable = {
        "d": 3.82e-3,
        "w": 8.79e-3,
        "alpha1": math.radians(171.6),
        "alpha2": math.radians(105.7),
    }
    with Executor(n_jobs=1) as executor, Store(tmp_path) as store:
        evaluator = Evaluator(task, executor)
        stored = StoredEvaluations(task, store)
        (f_unbuildable, _), (f_start, _) = stored.evaluate(evaluator, [unbuildable, {}])
        assert f_unbuildable == 0 and not stored.simulated(evaluator, unbuildable)
        assert f_start > 0 and stored.simulated(evaluator, {})
        assert evaluator.n_trials_simulated == evaluator.trial_count(1)  # the start's only
        # A design whose trial crashed the simulator scores 0 too, but its trials ran (and
        # a crash may not recur): it costs the budget what a simulation does.
        crashed = {"d": 6e-3}
        design = task.design.with_values(crashed)
        store.put_evaluation(
            evaluator.key(design),
            infeasible_document(design, "a trial crashed the simulator (a test)", crashed=True),
            [],
        )
        assert stored.evaluate(evaluator, [crashed])[0][0] == 0
        assert stored.simulated(evaluator, crashed)


def test_a_higher_step_reuses_the_trials_a_lower_one_ran_bit_for_bit():
    """The step of 10 trials runs only the 5 trials the step of 5 did not; its evaluation
    is the one a fresh evaluator simulating all 11 gives (wall times aside)."""
    import dataclasses

    task = load_task(MAGNET, ["evaluation.n_trials=10"])
    design = task.design.with_values({"d": 5e-3})
    with Executor(n_jobs=1) as executor:
        whole = Evaluator(task, executor)
        whole.first_trials(5).evaluate(design)
        assert whole.n_trials_simulated == 6  # 5 perturbed + the reference
        stepped = whole.evaluate(design)
        assert whole.n_trials_simulated == 11  # not 6 + 11
        fresh = Evaluator(task, executor)
        direct = fresh.evaluate(design)
        assert fresh.n_trials_simulated == 11
    assert stepped.objective == direct.objective and stepped.indices == direct.indices
    for a, b in zip(stepped.records, direct.records, strict=True):
        assert dataclasses.replace(a, wall_time=0) == dataclasses.replace(b, wall_time=0)


def test_every_step_is_in_the_store_and_the_budget_is_kept(first):
    root, result = first
    assert result.is_completed
    with Store(root) as store:
        run = store.get_run(result.run_id)
        run_points = store.run_points(result.run_id)
        points = [entry["point"] for entry in run_points]
        keys = {entry["key"] for entry in store.run_points(result.run_id)}
        assert all(store.get_evaluation(key) is not None for key in keys)
    stages = [p["stage"] for p in points]
    assert stages[0] == "screen 5 trials"
    assert any(s == "screen 10 trials" for s in stages)
    assert any(s.startswith("refine 1 ") for s in stages)
    assert {p["n_trials"] for p in points} == {5, 10}
    # The budget holds the search; the slices through the chosen design come after it.
    # (a design never simulated, outside the feasible set, costs nothing)
    with Store(root) as store:
        simulated = {
            entry["key"]
            for entry in store.run_points(result.run_id)
            if "infeasible" not in store.get_evaluation(entry["key"])
        }
    searched = [
        entry["point"]
        for entry in run_points
        if entry["key"] in simulated and not entry["point"]["stage"].startswith("slice ")
    ]
    used = {(p["n_trials"], tuple(p["values"].values())) for p in searched}
    assert sum(k + 1 for k, _ in used) <= 300
    sliced = [p for p in points if p["stage"].startswith("slice ")]
    assert {p["stage"] for p in sliced} == {"slice d 5 trials", "slice alpha1 5 trials"}
    chosen = result.best.values()
    for point in sliced:
        others = {n: v for n, v in point["values"].items() if n != point["slice_variable"]}
        assert all(v == chosen[n] for n, v in others.items())
    best = run["best"]
    chosen = points[best["index"]]
    assert chosen["n_trials"] == 10 and chosen["values"] == best["values"]
    assert best["ties"][0]["difference"] == [0.0, 0.0]
    assert best["index"] in [t["index"] for t in best["ties"]]
    # the validation starts with the chosen design
    assert best["validation"]["designs"][0]["values"] == pytest.approx(
        {**load_task(MAGNET, AUTO).design.values(), **best["values"]}
    )
    rounds = {step["round"] for step in best["race"]}
    assert {"screen", "refine 1"} <= rounds
    assert all(r == "screen" or r.startswith("refine ") for r in rounds)


def test_the_ties_are_in_the_summary_and_best_yaml(first):
    _, result = first
    best_yaml = (result.run_dir / "best.yaml").read_text()
    summary = result.summary()
    if len(result.ties):
        assert "tie with the highest f" in summary and "tie with the highest f" in best_yaml
        assert re.search(r"difference \[[-+]\d\.\d{4}, [-+]\d\.\d{4}\]", best_yaml)
    report = (result.run_dir / "report.html").read_text()
    assert "The race:" in report and "Every evaluated design" in report


def test_the_figures_data_come_from_the_history(first):
    root, result = first
    with Store(root) as store:
        run = store.get_run(result.run_id)
        run_points = store.run_points(result.run_id)
        points = [entry["point"] for entry in run_points]
    task = load_task(MAGNET, AUTO)
    variables = [
        {
            "name": b.name,
            "lower": b.lower,
            "upper": b.upper,
            "dimension": "length" if b.name == "d" else "angle",
        }
        for b in task.free
    ]
    ties = [t["index"] for t in run["best"]["ties"]]
    space = search_plots.design_space_data(points, variables, run["best"]["values"], ties)
    n_designs = len({tuple(p["values"].values()) for p in points})
    assert len(space.values) == n_designs == len(space.objectives)
    assert space.is_whole_set.sum() == len(
        {tuple(p["values"].values()) for p in points if p["n_trials"] == 10}
    )
    assert space.chosen == pytest.approx(
        [run["best"]["values"]["d"] * 1e3, np.degrees(run["best"]["values"]["alpha1"])]
    )
    assert len(space.ties) == len(ties)
    racing = search_plots.race_data(run["best"]["race"], points)
    compared = [s for s in run["best"]["race"] if s["interval"] is not None]
    assert len(racing.objectives) == len(compared)
    assert np.all(racing.lows <= racing.objectives + 1e-12)
    assert np.all(racing.objectives <= racing.highs + 1e-12)
    assert set(racing.n_trials) <= {5, 10}


def _files(run_dir: Path) -> dict[str, bytes]:
    return {name: (run_dir / name).read_bytes() for name in DETERMINISTIC}


def test_two_runs_are_byte_identical(first, tmp_path):
    _, result = first
    again = optimize(MAGNET, out=tmp_path, workers=WorkerOptions(jobs=1), overrides=AUTO)
    assert _files(_run_dir(tmp_path)) == _files(result.run_dir)
    assert again.history == result.history and again.ties == result.ties


def test_a_run_killed_in_the_race_resumes_to_the_same_files(first, tmp_path):
    root, result = first
    shutil.copy(root / "gripopt.sqlite", tmp_path / "gripopt.sqlite")  # its evaluations

    def stop_in_the_race(point, n_trials):
        if point.stage.startswith("refine 1"):
            raise KeyboardInterrupt

    interrupted = optimize(
        MAGNET,
        out=tmp_path,
        workers=WorkerOptions(jobs=1),
        overrides=AUTO,
        on_point=stop_in_the_race,
    )
    assert interrupted.status == "interrupted"
    resumed = optimize(
        MAGNET, out=tmp_path, workers=WorkerOptions(jobs=1), overrides=AUTO, resume=True
    )
    assert resumed.run_id == interrupted.run_id and resumed.is_completed
    assert _files(resumed.run_dir) == _files(result.run_dir)


def test_the_leader_is_reported_with_its_interval_and_the_budget(tmp_path):
    seen = []
    optimize(
        MAGNET,
        out=tmp_path,
        workers=WorkerOptions(jobs=1),
        overrides=AUTO,
        on_leader=lambda point, interval, used, budget: seen.append(
            (point.n_trials, interval, used, budget)
        ),
    )
    assert seen and all(budget == 300 and used <= 300 for _, _, used, budget in seen)
    assert all(low <= high for _, (low, high), _, _ in seen)
    assert [used for _, _, used, _ in seen] == sorted(used for _, _, used, _ in seen)
    assert seen[-1][0] == 10  # the chosen design, on the whole set


def test_the_planned_count_reads_the_budget_in_trials_of_every_variant():
    # The trapezoid: 4 shapes (the nominal part and 3 variants) x (16 + 1) trials = 68 a
    # design, and a budget of 544: planned before the run knows which designs are
    # infeasible, the screen of 8 designs costs all of it. (A budget read per variant,
    # 544 / 17, would plan 30; the run itself records 12, docs/sms.md.)
    from gripopt.search.run import planned_evaluations

    task = load_task(ROOT / "tasks" / "trapezoid_eol.yaml")
    assert task.optimizer.budget == 544 and len(task.variants) == 3
    assert planned_evaluations(task, "auto") == 8
    # one shape: what results/reference/magnet's run recorded (113 points, slices included)
    assert planned_evaluations(load_task(MAGNET), "auto") == 113


def test_plan_counts_match_a_budget():
    plan = race.plan_screen((5, 10), lambda k: k + 1, 300)
    assert plan.n_screen == 8 and plan.round_cost == 16 * 6 + 6 * 11


def test_the_race_plot_draws_an_interval_that_misses_its_estimate():
    """A bootstrap interval of f need not hold f (the trapezoid's leader: f 0.382 on
    [0.382, 0.415] after exact pieces); the plot draws it instead of failing the run."""
    import numpy as np

    from gripopt.report.search_plots import RaceData, plot_race

    data = RaceData(
        rounds=("screen", "screen"),
        n_trials=np.array([8, 16]),
        objectives=np.array([0.382, 0.39]),
        lows=np.array([0.3821, np.nan]),
        highs=np.array([0.415, np.nan]),
        designs=np.array([0, 0]),
        outcomes=("kept", "leader"),
    )
    figure = plot_race(data)
    assert len(figure.axes) == 1
