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
import sys
import time

from _repository import task_file

from gripopt.evaluation.evaluator import Evaluator, objective_intervals
from gripopt.evaluation.parallel import Executor
from gripopt.search.store import Store
from gripopt.search.validation import stored_evaluation, validation_seed
from gripopt.task import load_task

N_WORKERS = 2


def measure(task, store_path=None, repeats: int = 3) -> dict:
    """The latest completed run of ``task`` in the store (default the task's output):
    its validation's intervals computed both ways, alternating, ``repeats`` times (s).
    Raises when the workers' intervals differ from this process's."""
    with Store(store_path or task.output) as store, Executor(n_jobs=N_WORKERS) as executor:
        runs = [r for r in store.runs() if r["task"] == task.name and r["status"] == "completed"]
        if not runs:
            raise SystemExit(f"no completed run of {task.name} in {store.path}")
        validation = runs[-1]["best"]["validation"]
        evaluator = Evaluator(task, executor)
        evaluators = [evaluator]
        if validation["fresh"]:
            evaluators.append(
                Evaluator(
                    task,
                    executor,
                    n_trials=evaluator.n_samples,
                    seed=validation_seed(evaluator.seed),
                    fingers=evaluator.fingers,
                )
            )
        pairs = [
            (e, stored_evaluation(store, e, task.design.with_values(row["values"])))
            for e in evaluators
            for row in validation["designs"]
        ]
        if any(evaluation is None for _, evaluation in pairs):
            raise SystemExit(
                f"run {runs[-1]['run_id']}: a validated design is not in the "
                "store under this code's keys (a run of other code?)"
            )
        executor.map(list, [0, 1])  # start the workers before timing
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            here = [e.objective_interval(evaluation) for e, evaluation in pairs]
            one_by_one = time.perf_counter() - start
            start = time.perf_counter()
            on_workers = objective_intervals(
                executor, [e.bootstrap_inputs(evaluation) for e, evaluation in pairs]
            )
            at_once = time.perf_counter() - start
            if on_workers != here:
                raise RuntimeError("the workers' intervals differ")
            times.append((one_by_one, at_once))
    return {
        "run_id": runs[-1]["run_id"],
        "n_intervals": len(pairs),
        "intervals": here,
        "times": times,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    parser.add_argument("--store", help="store (default: the task's output)")
    parser.add_argument("--repeats", type=int, default=3)
    arguments = parser.parse_args(argv)
    m = measure(load_task(arguments.task), arguments.store, arguments.repeats)
    sys.stdout.write(f"run {m['run_id']}: {m['n_intervals']} intervals\n")
    for repeat, (one_by_one, at_once) in enumerate(m["times"], 1):
        sys.stdout.write(
            f"  repeat {repeat}: one after another {one_by_one:.2f} s, "
            f"on two workers {at_once:.2f} s; the same intervals\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
