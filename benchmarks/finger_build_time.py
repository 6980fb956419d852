"""How long a slice's part-shaped fingers take to build: one after another, and on the workers.

Takes the first slice of the task's coordinate search (its first free variable over the
grid, as `gripopt bench` does), keeps the designs inside stage 1's feasible set, and
builds their fingers twice from scratch: one design after another in this process
(``FingerBuilder.geometry``, as before 2026-12-21), then all at once on two workers, a
side of each pair per worker (``FingerBuilder.build_all``, what an optimization does
before a slice's trials). Prints each design's build time and both totals, best of
``--repeats``; the two ways must build the same pieces, bit for bit.

    python benchmarks/finger_build_time.py tasks/trapezoid_eol.yaml
"""

from __future__ import annotations

import argparse
import sys
import time

from _repository import task_file
from _scenes import first_slice_designs

from gripopt.evaluation.fingers import FingerBuilder
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task

N_WORKERS = 2


def _fresh_builder(task) -> FingerBuilder:
    """A builder with no fingers yet and stage 1 (envelope, selection) done: not timed."""
    builder = FingerBuilder(task)
    _ = builder.stage
    return builder


def _pieces(builder: FingerBuilder, designs) -> list[bytes]:
    """Every design's simulated pieces, both sides, as bytes."""
    return [
        b"".join(piece.tobytes() for piece in (*fingers.left_pieces, *fingers.right_pieces))
        for fingers in map(builder.geometry, designs)
    ]


def feasible_slice(task, max_designs: int | None = None) -> list:
    """The first slice's designs inside stage 1's feasible set (the first ``max_designs``)."""
    feasible = FingerBuilder(task).infeasibility
    return [d for d in first_slice_designs(task) if feasible(d) is None][:max_designs]


def measure(task, designs, repeats: int = 2) -> dict:
    """Per repeat, each design's build time one after another (s) and all of them on
    :data:`N_WORKERS` workers (s); raises when the two ways build other pieces."""
    serial, parallel = [], []
    with Executor(n_jobs=N_WORKERS) as executor:
        executor.map(list, [0, 1])  # start the workers before timing
        for _ in range(repeats):
            here = _fresh_builder(task)
            times = []
            for design in designs:
                start = time.perf_counter()
                here.geometry(design)
                times.append(time.perf_counter() - start)
            serial.append(times)
            on_workers = _fresh_builder(task)
            start = time.perf_counter()
            on_workers.build_all(designs, executor)
            parallel.append(time.perf_counter() - start)
            if _pieces(on_workers, designs) != _pieces(here, designs):
                raise RuntimeError("the workers built other fingers than this process")
    return {"serial": serial, "parallel": parallel}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args(argv)
    task = load_task(arguments.task)
    designs = feasible_slice(task)
    sys.stdout.write(f"{len(designs)} feasible designs of the first slice ({task.free[0].name})\n")
    m = measure(task, designs, arguments.repeats)
    for times in m["serial"]:
        sys.stdout.write(
            "  one after another: "
            + ", ".join(f"B {d.B * 1e3:.1f} mm {s:.2f} s" for d, s in zip(designs, times))
            + "\n"
        )
    sys.stdout.write(
        f"one after another {min(map(sum, m['serial'])):.2f} s, on two workers "
        f"{min(m['parallel']):.2f} s (best of {arguments.repeats})\n"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
