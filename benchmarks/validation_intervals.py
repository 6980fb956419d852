"""A run's validation intervals of f: one after another here, or all at once on two workers.

Takes the latest completed run of the task in the store (the task's output, or
``--store``) and the designs its validation reports (the best distinct designs, on the
search set and, when one was drawn, on the fresh set), and computes their bootstrap
intervals of f both ways, alternating, ``--repeats`` times: one after another in this
process (``Evaluator.objective_interval``, how the validation computed them before
2026-12-24) and all at once on two workers (``objective_intervals``). Checks that both
give the same intervals, bit for bit, and prints the times.

    gripopt optimize tasks/magnet.yaml
    python benchmarks/validation_intervals.py tasks/magnet.yaml
"""

from __future__ import annotations

import argparse
import time

from gripopt.evaluation.evaluator import Evaluator, objective_intervals
from gripopt.evaluation.parallel import Executor
from gripopt.search.run import _stored_evaluation, validation_seed
from gripopt.search.store import Store
from gripopt.task import load_task


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--store", help="store (default: the task's output)")
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args()
    task = load_task(arguments.task)
    with Store(arguments.store or task.output) as store, Executor(n_jobs=2) as executor:
        runs = [r for r in store.runs() if r["task"] == task.name and r["status"] == "completed"]
        if not runs:
            raise SystemExit(f"no completed run of {task.name} in {store.path}")
        validation = runs[-1]["best"]["validation"]
        evaluator = Evaluator(task, executor)
        evaluators = [evaluator]
        if validation["fresh"]:
            evaluators.append(Evaluator(task, executor, n_trials=evaluator.n_samples,
                                        seed=validation_seed(evaluator.seed),
                                        fingers=evaluator.fingers))
        pairs = [(e, _stored_evaluation(store, e, task.design.with_values(row["values"])))
                 for e in evaluators for row in validation["designs"]]
        print(f"run {runs[-1]['run_id']}: {len(pairs)} intervals")
        executor.map(list, [0, 1])  # start the workers before timing
        for repeat in range(arguments.repeats):
            start = time.perf_counter()
            here = [e.objective_interval(evaluation) for e, evaluation in pairs]
            one_by_one = time.perf_counter() - start
            start = time.perf_counter()
            on_workers = objective_intervals(
                executor, [e.bootstrap_inputs(evaluation) for e, evaluation in pairs])
            at_once = time.perf_counter() - start
            assert on_workers == here, "the workers' intervals differ"
            print(f"  repeat {repeat + 1}: one after another {one_by_one:.2f} s, "
                  f"on two workers {at_once:.2f} s; the same intervals")


if __name__ == "__main__":
    main()
