"""What a worker imports: the evaluator's tasks unpickle and run without the finger stack."""

import contextlib
import pickle
import subprocess
import sys

import numpy as np

from gripopt.evaluation import worker
from gripopt.evaluation.evaluator import Evaluator, objective_intervals
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task
from tests.conftest import MAGNET

#: Imported by the coordinator only: the finger and part geometry, trial sets, figures.
COORDINATOR_ONLY = (
    "gripopt.evaluation.evaluator",
    "gripopt.evaluation.fingers",
    "trimesh",
    "manifold3d",
    "scipy.stats",
    "matplotlib",
)


class _Capture:
    """An executor that records the tasks it is given instead of running them."""

    def __init__(self):
        self.tasks = []

    def imap(self, function, items, *, survive=False):
        self.tasks.append((function, list(items)))
        return iter(())

    def map(self, function, items, *, survive=False):
        self.tasks.append((function, list(items)))
        return []


def _tasks() -> list:
    task = load_task(MAGNET, ["evaluation.n_trials=2"])
    capture = _Capture()
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        evaluator.executor = capture
        with contextlib.suppress(KeyError):  # the capture runs nothing: no result to return
            evaluator.simulate([(task.design, evaluator.trials)])
    inputs = worker.BootstrapInputs(
        objective=0.5,
        seed=1,
        variants=np.zeros(3, int),
        n_parts=1,
        approach=np.zeros((3, 6)),
        statuses=("success", "success", "failure"),
        is_held=np.array([True, True, False]),
        final_poses=np.zeros((3, 7)),
        epsilons=(0.1, 0.2, 0.0),
        fixed={"T": 1.0},
        weights={"S": 1.0, "W": 1.0},
        coverage_radii=(1e-3, 0.01),
        axes_perturbed=np.zeros(6, bool),
        expected_sigma=np.ones(6),
    )
    objective_intervals(capture, [inputs], n_resamples=20)
    return capture.tasks


def test_the_evaluators_tasks_live_in_the_worker_module():
    (simulate, specs), (intervals, inputs) = _tasks()
    assert simulate.func is worker.simulate_and_score
    assert intervals.func is worker.bootstrap_intervals
    assert len(specs) == 3 and len(inputs) == 1


def test_a_worker_runs_its_tasks_without_importing_what_only_the_coordinator_uses():
    # A worker imports the module its task's function lives in; the finger and part
    # stack (trimesh, manifold3d) is half a second of it that a trial never uses.
    (simulate, specs), (intervals, inputs) = _tasks()
    payload = pickle.dumps((simulate, specs[:1], intervals, inputs))
    code = (
        "import pickle, sys\n"
        "simulate, specs, intervals, inputs = pickle.loads(sys.stdin.buffer.read())\n"
        "((result, epsilon),) = simulate(specs)\n"
        "((low, high),) = intervals(inputs)\n"
        "assert result.status == 'held' and low <= high, (result.status, low, high)\n"
        f"print(sorted(set({COORDINATOR_ONLY!r}) & set(sys.modules)))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], input=payload, capture_output=True, check=True
    )
    assert result.stdout.decode().strip() == "[]", result.stdout + result.stderr
