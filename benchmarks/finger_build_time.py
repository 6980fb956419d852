"""How long a slice's part-shaped fingers take to build: one after another, and on the workers.

Takes the first slice of the task's coordinate search (its first free variable over the
grid, as `gripopt bench` does), keeps the designs inside stage 1's feasible set, and
builds their fingers twice from scratch: one design after another in this process
(``FingerBuilder.geometry``, as before 2026-12-21), then all at once on two workers, a
side of each pair per worker (``FingerBuilder.build_all``, what an optimization does
before a slice's trials). Prints each design's build time and both totals, best of
``--repeats``.

    python benchmarks/finger_build_time.py tasks/trapezoid_eol.yaml
"""

from __future__ import annotations

import argparse
import time

from gripopt.evaluation.fingers import FingerBuilder
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import slice_designs
from gripopt.task import load_task


def _fresh_builder(task) -> FingerBuilder:
    """A builder with no fingers yet and stage 1 (envelope, selection) done: not timed."""
    builder = FingerBuilder(task)
    _ = builder.stage
    return builder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args()
    task = load_task(arguments.task)
    feasible = FingerBuilder(task).infeasibility
    designs = [d for d in slice_designs(task) if feasible(d) is None]
    print(f"{len(designs)} feasible designs of the first slice ({task.free[0].name})")
    serial, parallel = [], []
    with Executor(n_jobs=2) as executor:
        executor.map(list, [0, 1])  # start the workers before timing
        for _ in range(arguments.repeats):
            builder = _fresh_builder(task)
            times = []
            for design in designs:
                start = time.perf_counter()
                builder.geometry(design)
                times.append(time.perf_counter() - start)
            serial.append(sum(times))
            print("  one after another: " + ", ".join(
                f"B {d.B * 1e3:.1f} mm {s:.2f} s" for d, s in zip(designs, times)))
            builder = _fresh_builder(task)
            start = time.perf_counter()
            builder.build_all(designs, executor)
            parallel.append(time.perf_counter() - start)
    print(f"one after another {min(serial):.2f} s, on two workers {min(parallel):.2f} s "
          f"(best of {arguments.repeats})")


if __name__ == "__main__":
    main()
