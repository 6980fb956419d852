"""Where a trial's steps and time go: the close against the carry, for one task.

Runs the first N trials of the task's trial set at its start design (stage 1's (B*, t*)
for an SMS family) in this process, on pybullet, and prints per phase the mean number
of 1 ms steps, the wall time per step and per trial (docs/performance.md). The carry
is the lift, the motion sequence and the hold.

    python benchmarks/trial_phases.py tasks/trapezoid_eol.yaml 20
    python benchmarks/trial_phases.py tasks/magnet.yaml 20
    python benchmarks/trial_phases.py tasks/trapezoid_eol.yaml 68 --set "evaluation.rest_time=20 ms"
"""

from __future__ import annotations

import argparse
import collections
import sys
import time

import numpy as np
from _repository import add_task_overrides, task_file

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial, world
from gripopt.sim.protocol import with_half_step_retry
from gripopt.task import load_task

#: span -> the watcher's phases (gripopt.sim.protocol.PHASES) it covers
SPANS = {"close": ("close",), "carry": ("carry", "hold")}


class PhaseTimer:
    """A watcher of one attempt that adds, per span of :data:`SPANS`, its steps and wall
    time to ``rows`` (one (steps, seconds) row per span that ended). The timing is the
    watcher's: its own calls add their little to each span."""

    def __init__(self):
        self.rows: dict[str, list[tuple[int, float]]] = {name: [] for name in SPANS}
        self._running: tuple[str, int, float] | None = None

    def __call__(self, attempt) -> None:
        if attempt.n_steps != attempt.phase_start:  # a step, not a phase's start
            return
        now = time.perf_counter()
        if self._running is not None:
            name, steps, start = self._running
            if attempt.phase not in SPANS[name]:  # the span ended
                self.rows[name].append((attempt.n_steps - steps, now - start))
                self._running = None
        if self._running is None:
            for name, spans in SPANS.items():
                if attempt.phase == spans[0]:
                    self._running = (name, attempt.n_steps, now)


def start_specs(task, n_trials: int) -> tuple:
    """The start design (stage 1's (B*, t*) for an SMS family) and its first trials."""
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        design = evaluator.fingers.stage1_design(task.design) or task.design
        return design, evaluator.specs(design)[:n_trials]


def measure(specs) -> dict:
    """The trials on this thread's kept server with a :class:`PhaseTimer`: the results,
    the wall time of them all (s) and the timer's rows."""
    rows: dict[str, list[tuple[int, float]]] = {name: [] for name in SPANS}
    client = world.kept_client()
    start = time.perf_counter()
    results = []
    for spec in specs:
        timers = []  # one an attempt: only the attempt that counts adds its rows

        def attempt(timestep, spec=spec, timers=timers):
            timers.append(PhaseTimer())
            return trial.simulate(spec, timestep, client=client, watch=timers[-1])

        results.append(with_half_step_retry(attempt, spec.timestep))  # as run_trials does
        for name, spans in timers[-1].rows.items():
            rows[name] += spans
    return {"results": results, "wall": time.perf_counter() - start, "rows": rows}


def format_measurement(task, design, m: dict) -> str:
    results = m["results"]
    lines = [
        f"{task.name}, {design.family} {design.describe()}: {len(results)} trials, "
        f"{1e3 * m['wall'] / len(results):.0f} ms per trial, "
        f"{np.mean([r.sim_time for r in results]):.3f} s simulated on average, "
        f"{sum(r.n_steps for r in results):,} steps in all"
    ]
    for phase, rows in m["rows"].items():
        if not rows:
            continue
        steps, seconds = np.array(rows, dtype=float).T
        lines.append(
            f"  {phase}: {steps.mean():.0f} steps, "
            f"{1e3 * seconds.sum() / max(steps.sum(), 1):.3f} ms per step, "
            f"{1e3 * seconds.mean():.0f} ms per trial"
        )
    lines.append(f"  outcomes: {dict(collections.Counter(r.status for r in results))}")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    parser.add_argument("n_trials", type=int, nargs="?", default=20)
    add_task_overrides(
        parser, "task override (repeatable), e.g. a protocol setting: 'evaluation.rest_time=20 ms'"
    )
    args = parser.parse_args(argv)
    task = load_task(args.task, args.overrides)
    design, specs = start_specs(task, args.n_trials)
    sys.stdout.write(format_measurement(task, design, measure(specs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
