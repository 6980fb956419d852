"""Equal chunks of trials against chunks that shrink towards the end, on two workers.

Simulates the first slice of the task's coordinate search from stage 1's design (for the
trapezoid the B slice: the feasible designs' 204 trials, the wide fingers' costly ones
among them) through the worker pool twice per repeat, alternating: cut into equal
chunks (the pool before 2026-12-24) and into shrinking ones
(``Executor.chunk_sizes``). Prints each map's wall time, the work per worker (the
trials' own wall times summed, over two) and, replayed on the trials' measured times,
when each way of chunking would have finished: the first free worker takes the next
chunk, as joblib hands them out.

    python benchmarks/chunk_balance.py tasks/trapezoid_eol.yaml
"""

from __future__ import annotations

import argparse
import time

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor, equal_chunk_sizes, finish_time
from gripopt.evidence.crosscheck import slice_designs
from gripopt.task import load_task

N_WORKERS = 2


def _equal_sizes(guided_sizes, n_items: int) -> list[int]:
    """Chunks all as large as the first shrinking one: how the pool cut them before."""
    return equal_chunk_sizes(n_items, guided_sizes(n_items)[0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args()
    task = load_task(arguments.task)
    with Executor(n_jobs=N_WORKERS) as executor:
        evaluator = Evaluator(task, executor)
        fingers = evaluator.fingers
        start_design = fingers.stage1_design(task.design) or task.design
        bound = task.free[0]
        _, designs = slice_designs(task, start_design, bound.name)
        designs = [d for d in designs if fingers.infeasibility(d) is None]
        fingers.build_all(designs, executor)
        jobs = [(design, evaluator.trials) for design in designs]
        n_items = len(designs) * len(evaluator.trials)
        guided_sizes = executor.chunk_sizes
        ways = {"equal chunks": lambda n: _equal_sizes(guided_sizes, n), "shrinking": guided_sizes}
        print(f"{len(designs)} designs of the {bound.name} slice, {n_items} trials; chunks: "
              + "; ".join(f"{name} {way(n_items)}" for name, way in ways.items()))
        for repeat in range(arguments.repeats):
            for name, way in ways.items():
                executor.chunk_sizes = way
                # A fresh evaluator (the same fingers): one keeps the trials it simulated.
                fresh = Evaluator(task, executor, fingers=fingers)
                start = time.perf_counter()
                grouped = fresh.simulate(jobs)
                wall = time.perf_counter() - start
                costs = [result.wall_time for results in grouped for result, _ in results]
                replayed = ", ".join(f"{other} {finish_time(costs, w(n_items), N_WORKERS):.1f} s"
                                     for other, w in ways.items())
                print(f"  repeat {repeat + 1}, {name}: {wall:.1f} s; work per worker "
                      f"{sum(costs) / N_WORKERS:.1f} s; replayed: {replayed}")


if __name__ == "__main__":
    main()
