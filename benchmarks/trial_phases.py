"""Where a trial's steps and time go: the close against the carry, for one task.

Runs the first N trials of the task's trial set at its start design (stage 1's (B*, t*)
for an SMS family) in this process, on pybullet, and prints per phase the mean number
of 1 ms steps, the wall time per step and per trial (docs/performance.md).

    python benchmarks/trial_phases.py tasks/trapezoid_eol.yaml 20
    python benchmarks/trial_phases.py tasks/magnet.yaml 20
"""

from __future__ import annotations

import argparse
import collections
import time

import numpy as np

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial
from gripopt.task import load_task

PHASES = ("_close", "_carry")


def _timed(method, record):
    def wrapper(self, *args, **kwargs):
        steps, start = self.n_steps, time.perf_counter()
        outcome = method(self, *args, **kwargs)
        record.append((self.n_steps - steps, time.perf_counter() - start))
        return outcome

    return wrapper


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("n_trials", type=int, nargs="?", default=20)
    args = parser.parse_args()
    task = load_task(args.task)
    records = {phase: [] for phase in PHASES}
    for phase in PHASES:
        setattr(trial._Trial, phase, _timed(getattr(trial._Trial, phase), records[phase]))
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        design = evaluator.fingers.stage1_design(task.design) or task.design
        specs = evaluator.specs(design)[: args.n_trials]
        start = time.perf_counter()
        results = trial.run_trials(specs)
        wall = time.perf_counter() - start
    print(f"{task.name}, {design.family} {design.describe()}: {len(specs)} trials, "
          f"{1e3 * wall / len(specs):.0f} ms per trial, "
          f"{np.mean([r.sim_time for r in results]):.3f} s simulated on average")
    for phase, rows in records.items():
        steps, seconds = np.array(rows).T
        print(f"  {phase.strip('_')}: {steps.mean():.0f} steps, "
              f"{1e3 * seconds.sum() / steps.sum():.3f} ms per step, "
              f"{1e3 * seconds.mean():.0f} ms per trial")
    print("  outcomes:", dict(collections.Counter(r.status for r in results)))


if __name__ == "__main__":
    main()
