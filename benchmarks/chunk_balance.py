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
import sys
import time
from collections.abc import Callable

from _repository import task_file

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor, equal_chunk_sizes, finish_time
from gripopt.evidence.crosscheck import slice_designs
from gripopt.task import load_task

N_WORKERS = 2


class ChunkingExecutor(Executor):
    """An executor whose chunks are cut by ``way`` (a function of the number of items),
    or as :meth:`Executor.chunk_sizes` cuts them while ``way`` is None: both ways of
    chunking run on one pool, so its workers' start is paid once."""

    way: Callable[[int], list[int]] | None = None

    def chunk_sizes(self, n_items: int) -> list[int]:
        return super().chunk_sizes(n_items) if self.way is None else self.way(n_items)


def ways(executor: Executor) -> dict[str, Callable[[int], list[int]]]:
    """The two ways of chunking: equal chunks as large as the first shrinking one (how the
    pool cut them before), and the executor's own shrinking ones."""

    def guided(n_items: int) -> list[int]:
        return Executor.chunk_sizes(executor, n_items)

    return {"equal chunks": lambda n: equal_chunk_sizes(n, guided(n)[0]), "shrinking": guided}


def measure(task_path, repeats: int = 2, n_trials: int | None = None) -> dict:
    """The slice's trials mapped both ways, alternating, ``repeats`` times.

    Returns the slice (``variable``, ``n_designs``, ``n_items``), each way's ``chunks``,
    and per map (``maps``: repeat, way, wall s, the trials' own wall times ``costs``, the
    outcomes in submission order) the replayed finish of both ways on its costs.
    """
    task = load_task(task_path)
    with ChunkingExecutor(n_jobs=N_WORKERS) as executor:
        evaluator = Evaluator(task, executor, n_trials=n_trials)
        fingers = evaluator.fingers
        start_design = fingers.stage1_design(task.design) or task.design
        bound = task.free[0]
        _, designs = slice_designs(task, start_design, bound.name)
        designs = [d for d in designs if fingers.infeasibility(d) is None]
        fingers.build_all(designs, executor)
        jobs = [(design, evaluator.trials) for design in designs]
        n_items = len(designs) * len(evaluator.trials)
        chunking = ways(executor)
        result = {
            "variable": bound.name,
            "n_designs": len(designs),
            "n_items": n_items,
            "chunks": {name: way(n_items) for name, way in chunking.items()},
            "maps": [],
        }
        for repeat in range(repeats):
            for name, way in chunking.items():
                executor.way = way
                # A fresh evaluator (the same fingers): one keeps the trials it simulated.
                fresh = Evaluator(task, executor, n_trials=n_trials, fingers=fingers)
                start = time.perf_counter()
                grouped = fresh.simulate(jobs)
                wall = time.perf_counter() - start
                costs = [trial.wall_time for trials in grouped for trial, _ in trials]
                result["maps"].append(
                    {
                        "repeat": repeat + 1,
                        "way": name,
                        "wall": wall,
                        "costs": costs,
                        "statuses": [trial.status for trials in grouped for trial, _ in trials],
                        "replayed": {
                            other: finish_time(costs, w(n_items), N_WORKERS)
                            for other, w in chunking.items()
                        },
                    }
                )
        executor.way = None
    return result


def format_result(result: dict) -> str:
    lines = [
        f"{result['n_designs']} designs of the {result['variable']} slice, "
        f"{result['n_items']} trials; chunks: "
        + "; ".join(f"{name} {sizes}" for name, sizes in result["chunks"].items())
    ]
    for row in result["maps"]:
        replayed = ", ".join(
            f"{other} {seconds:.1f} s" for other, seconds in row["replayed"].items()
        )
        lines.append(
            f"  repeat {row['repeat']}, {row['way']}: {row['wall']:.1f} s; work per "
            f"worker {sum(row['costs']) / N_WORKERS:.1f} s; replayed: {replayed}"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args(argv)
    sys.stdout.write(format_result(measure(arguments.task, arguments.repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
