"""Two costs outside the trials that every run waits for: a worker's imports, and the
coordinator's scoring of each evaluation after its trials (the workers idle meanwhile).

Prints the import time of the module a worker's task lives in (fresh interpreters, five
of them) against the evaluator's; the first evaluation on a fresh pool of two workers
(the magnet's start design, 41 trials: the workers start and import meanwhile) and a
second one on the same pool (d = 1 mm); and the time of ``Evaluator.score`` (classifying
the trials and computing every index from them) and of its ``records`` on the magnet's
slice middle (d = 5 mm, 41 trials), best of ten (docs/performance.md, "A worker's imports
and the coordinator's scoring").

    python benchmarks/coordinator_costs.py
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from gripopt.evaluation.evaluator import Evaluator, simulate_and_score
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
MAGNET = ROOT / "tasks" / "magnet.yaml"
WORKER_MODULE = simulate_and_score.__module__  # where a worker's task lives
EVALUATOR_MODULE = "gripopt.evaluation.evaluator"


def import_seconds(module: str, n: int = 5) -> list[float]:
    """Wall time of ``import module`` in ``n`` fresh interpreters (this one's gripopt: the
    installed one or ``PYTHONPATH``'s, never a ``gripopt/`` in the working directory)."""
    code = (
        "import sys, time; t = time.perf_counter(); import "
        + module
        + "; sys.stdout.write(repr(time.perf_counter() - t))"
    )
    environment = {**os.environ, "PYTHONSAFEPATH": "1"}
    return [
        float(
            subprocess.run(
                [sys.executable, "-c", code],
                capture_output=True,
                text=True,
                check=True,
                env=environment,
            ).stdout
        )
        for _ in range(n)
    ]


def best_of(function, n: int = 10) -> float:
    """s, the fastest of ``n`` calls."""
    times = []
    for _ in range(n):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def pool_costs(task, n_trials: int | None = None) -> tuple[float, float]:
    """s of the first evaluation on a fresh pool of two workers (the start design) and of
    a second one on it (d = 1 mm)."""
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor, n_trials=n_trials)
        start = time.perf_counter()
        evaluator.evaluate(task.design)
        first = time.perf_counter() - start
        evaluator.evaluate(task.design.with_values({"d": 0.001}))
        second = time.perf_counter() - start - first
    return first, second


def scoring_costs(task, n_trials: int | None = None, repeats: int = 10) -> dict:
    """s of scoring one evaluation of the slice middle (d = 5 mm) from its simulated
    trials, and of its records, best of ``repeats``; with the trials scored."""
    design = task.design.with_values({"d": 0.005})
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor, n_trials=n_trials)
        (scored,) = evaluator.simulate([(design, evaluator.trials)])
        results = [result for result, _ in scored]
        return {
            "n_trials": len(scored),
            "score": best_of(lambda: evaluator.score(design, scored), repeats),
            "records": best_of(lambda: evaluator.records(evaluator.trials, results), repeats),
        }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    for module in sorted({WORKER_MODULE, EVALUATOR_MODULE}):
        seconds = import_seconds(module)
        sys.stdout.write(
            f"import {module}: median {np.median(seconds):.2f} s, best "
            f"{min(seconds):.2f} s"
            + ("  (a worker's task)" if module == WORKER_MODULE else "")
            + "\n"
        )
    task = load_task(MAGNET)
    first, second = pool_costs(task)
    sys.stdout.write(
        f"on a fresh pool of 2 workers: the first evaluation {first:.2f} s, "
        f"the second {second:.2f} s\n"
    )
    costs = scoring_costs(task)
    sys.stdout.write(
        f"scoring one evaluation ({costs['n_trials']} trials): "
        f"{1e3 * costs['score']:.1f} ms, of which its records "
        f"{1e3 * costs['records']:.1f} ms\n"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
