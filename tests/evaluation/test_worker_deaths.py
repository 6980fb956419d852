"""A crash in native code ends its item, not the run (docs/reliability.md, "A worker
that dies ends its item, not the run"): an item that kills its worker process gets a
WorkerDeath (or a WorkerDiedError), the executor replaces its workers, a design whose
trial crashed scores 0 with the reason and the search goes on; a command whose own
design crashes exits 2 with the reason."""

import os

import pytest

from gripopt import SimulationCrashError, WorkerDiedError, WorkerOptions
from gripopt.cli import main
from gripopt.evaluation import evaluator as evaluator_module
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor, WorkerDeath
from gripopt.evaluation.worker import simulate_and_score
from gripopt.task import load_task
from tests.conftest import MAGNET


def abort_on_three(items):
    """A chunk function that dies, as native code can, on the item 3."""
    if 3 in items:
        os.abort()
    return [item * 10 for item in items]


def abort_on_cutouts(specs, *args, **kwargs):
    """The worker's trial function, dying on the trials of a cutout finger (more than one
    convex piece) as an engine's step could, and simulating the flat finger's."""
    if any(len(spec.finger_hulls) > 1 for spec in specs):
        os.abort()
    return simulate_and_score(specs, *args, **kwargs)


@pytest.mark.parametrize("n_jobs, isolate", [(2, False), (1, True)])
def test_an_item_that_kills_its_worker_gets_a_death_and_the_others_their_results(n_jobs, isolate):
    with Executor(n_jobs=n_jobs, isolate=isolate) as executor:
        results = executor.map(abort_on_three, list(range(8)), survive=True)
        assert [r for i, r in enumerate(results) if i != 3] == [10 * i for i in range(8) if i != 3]
        assert isinstance(results[3], WorkerDeath) and "SIGABRT" in results[3].reason
        with pytest.raises(WorkerDiedError, match="worker process died"):
            executor.map(abort_on_three, list(range(8)))
        # the executor replaced its workers and goes on working
        assert executor.map(abort_on_three, [4, 5]) == [40, 50]


def test_an_isolated_single_worker_runs_outside_this_process():
    with Executor(n_jobs=1, isolate=True) as executor:
        assert not executor.in_process
        assert executor.map(_pids, [0]) != [os.getpid()]
    assert Executor(n_jobs=1).in_process


def _pids(items):
    return [os.getpid() for _ in items]


def test_a_design_whose_trial_crashes_is_an_error_naming_it(monkeypatch):
    monkeypatch.setattr(evaluator_module, "simulate_and_score", abort_on_cutouts)
    task = load_task(MAGNET, ["finger.d=5 mm"])
    flat = load_task(MAGNET).design
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor, n_trials=2)
        with pytest.raises(SimulationCrashError, match="crashed the simulator") as raised:
            evaluator.evaluate_many([task.design, flat])
        assert [d for d, _ in raised.value.crashes.values()] == [task.design]
        # the flat design's trials ran: asked again, it is scored without a crash
        assert evaluator.evaluate(flat).objective > 0


def test_a_search_scores_a_crashed_design_0_and_goes_on(tmp_path, monkeypatch, capsys):
    from gripopt.jobs.optimize import optimize

    monkeypatch.setattr(evaluator_module, "simulate_and_score", abort_on_cutouts)
    overrides = [
        "optimizer.method=coordinate",
        "optimizer.n_points=2",
        "optimizer.max_passes=1",
        "evaluation.n_trials=2",
    ]
    run = optimize(MAGNET, out=tmp_path / "out", workers=WorkerOptions(jobs=2), overrides=overrides)
    assert run.is_completed
    crashed = [row for row in run.history if "crashed the simulator" in row["why f = 0"]]
    flat = [row for row in run.history if float(row["d_mm"]) == 0]
    assert crashed and all(float(row["objective"]) == 0 for row in crashed)
    assert flat and all(float(row["objective"]) > 0 for row in flat)
    assert "SIGABRT" in crashed[0]["why f = 0"]


def test_evaluate_of_a_design_that_crashes_exits_2_with_the_reason(monkeypatch, capsys):
    monkeypatch.setattr(evaluator_module, "simulate_and_score", abort_on_cutouts)
    code = main(["evaluate", str(MAGNET), "--trials", "1", "--jobs", "1", "--set", "finger.d=5 mm"])
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    assert "a trial crashed the simulator (its worker process died: SIGABRT(-6))" in err


def test_a_finger_build_that_kills_its_worker_is_that_designs_build_problem(monkeypatch):
    """A side whose boolean crashes (a stand-in: os.abort) fails its design only; the
    executor's next map works."""
    from gripopt.evaluation.fingers import FingerBuilder

    task = load_task(MAGNET.parent / "trapezoid_eol.yaml")
    builder = FingerBuilder(task)
    monkeypatch.setattr(builder, "_recipe", lambda design: ([os.abort, os.abort], None))
    with Executor(n_jobs=2) as executor:
        builder.build_all([task.design], executor)
        assert executor.map(abort_on_three, [1]) == [10]
    assert builder.build_problem(task.design) == (
        "its fingers could not be built: the geometry kernel crashed: its worker process "
        "died: SIGABRT(-6)"
    )
