"""Two costs outside the trials that every run waits for: a worker's imports, and the
coordinator's scoring of each evaluation after its trials (the workers idle meanwhile).

Prints the import time of the module a worker's task lives in (fresh interpreters, five
of them) against the evaluator's; the first evaluation on a fresh pool of two workers
(the magnet's start design, 41 trials: the workers start and import meanwhile) and a
second one on the same pool (d = 1 mm); and the time of ``Evaluator._evaluation`` (classifying
the trials and computing every index from them) and of its ``records`` on the magnet's
slice middle (d = 5 mm, 41 trials), best of ten (docs/performance.md, "A worker's imports
and the coordinator's scoring").

    python benchmarks/coordinator_costs.py
"""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np

from gripopt.evaluation.evaluator import Evaluator, simulate_and_score
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import _REPOSITORY
from gripopt.task import load_task


def import_seconds(module: str, n: int = 5) -> list[float]:
    """Wall time of ``import module`` in ``n`` fresh interpreters."""
    code = f"import time; t = time.perf_counter(); import {module}; print(time.perf_counter() - t)"
    return [float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                 check=True).stdout) for _ in range(n)]


def best_of(function, n: int = 10) -> float:
    times = []
    for _ in range(n):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    for module in sorted({simulate_and_score.__module__, "gripopt.evaluation.evaluator"}):
        seconds = import_seconds(module)
        print(f"import {module}: median {np.median(seconds):.2f} s, best {min(seconds):.2f} s"
              + ("  (a worker's task)" if module == simulate_and_score.__module__ else ""))
    task = load_task(_REPOSITORY / "tasks" / "magnet.yaml")
    with Executor(n_jobs=2) as executor:
        evaluator = Evaluator(task, executor)
        start = time.perf_counter()
        evaluator.evaluate(task.design)
        first = time.perf_counter() - start
        evaluator.evaluate(task.design.with_values({"d": 0.001}))
        second = time.perf_counter() - start - first
    print(f"on a fresh pool of 2 workers: the first evaluation {first:.2f} s, "
          f"the second {second:.2f} s")
    design = task.design.with_values({"d": 0.005})
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        (scored,) = evaluator.simulate([(design, evaluator.trials)])
        results = [result for result, _ in scored]
        evaluation = best_of(lambda: evaluator._evaluation(design, scored, None))
        records = best_of(lambda: evaluator.records(evaluator.trials, results))
    print(f"scoring one evaluation ({len(scored)} trials): {1e3 * evaluation:.1f} ms, "
          f"of which its records {1e3 * records:.1f} ms")


if __name__ == "__main__":
    main()
