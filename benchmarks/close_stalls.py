"""Does the close end with the fingers at rest? Per finger concept and engine.

The close of a trial ends when the fingers stall (docs/concepts.md); a close that runs to
its time limit means the fingers never came to rest on the part. For flat, nominal_cut and
sms fingers (at stage 1's (B*, t*)) this runs the task's trial set on both
engines in this process and counts, per outcome, the trials whose close ran to the
limit, with the median close time and, for a close that ran out, the fingers' mean speed
over its last 0.3 s (docs/crosscheck.md).

    python benchmarks/close_stalls.py tasks/trapezoid_eol.yaml
"""

from __future__ import annotations

import argparse
import collections
import statistics
import sys

import numpy as np
from _repository import task_file

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, run_trial
from gripopt.sim.protocol import close_time
from gripopt.task import Design, load_task

CONCEPTS = ("flat", "nominal_cut", "sms")  # the cutout behaves as flat fingers here
TAIL = 0.3  # s, the end of the close over which the finger speed is averaged


class CloseRecorder:
    """A watcher (``gripopt.sim`` ``watch``) that keeps, of a trial's last attempt, how long
    its close took (s; None before a close ended) and the fingers' speed after each of its
    steps (m/s). It only reads."""

    def __init__(self):
        self.duration: float | None = None
        self.speeds: list[float] = []

    def __call__(self, attempt) -> None:
        starts = attempt.n_steps == attempt.phase_start
        if attempt.phase == "close":
            if starts:  # an attempt's close (a retry's too)
                self.duration, self.speeds = None, []
            else:
                self.speeds.append(abs(attempt.finger_speed()))
        elif attempt.phase == "settle" and starts:  # the close began at step 0
            self.duration = attempt.n_steps * attempt.timestep


def concept_specs(task, concepts=CONCEPTS, n_trials: int | None = None) -> dict[str, list]:
    """Each concept's trial specs at stage 1's (B*, t*) (at the task's B and t where it
    has no SMS stage 1), the first ``n_trials`` of the set (all by default)."""
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        base = evaluator.fingers.stage1_design(task.design) or task.design
        return {
            family: evaluator.specs(Design(family, B=base.B, t=base.t))[:n_trials]
            for family in concepts
        }


def measure(specs: dict[str, list], engines=ENGINES) -> list[dict]:
    """One row per engine and concept: the trials counted by (status, whether the close
    stalled or ran to its limit), the close times (s) and, of those that ran to the
    limit, the fingers' mean speed over the last :data:`TAIL` (m/s)."""
    rows = []
    for engine in engines:
        for family, family_specs in specs.items():
            limit = close_time(family_specs[0])
            counts, durations, tail_speeds = collections.Counter(), [], []
            for spec in family_specs:
                close = CloseRecorder()
                result = run_trial(spec, engine, watch=close)  # its last attempt counted
                if close.duration is None:  # interference (no close) or a blow-up in it
                    counts[(result.status, "no close")] += 1
                    continue
                ran_out = close.duration >= limit - 2 * result.timestep
                counts[(result.status, "ran to the limit" if ran_out else "stalled")] += 1
                durations.append(close.duration)
                if ran_out:
                    n_tail = max(1, int(round(TAIL / result.timestep)))
                    tail_speeds.append(float(np.mean(close.speeds[-n_tail:])))
            rows.append(
                {
                    "engine": engine,
                    "family": family,
                    "limit": limit,
                    "counts": dict(counts),
                    "durations": durations,
                    "tail_speeds": tail_speeds,
                }
            )
    return rows


def format_row(row: dict) -> str:
    chatter = (
        f"; the fingers of those that ran to it moved at a median "
        f"{1e3 * statistics.median(row['tail_speeds']):.1f} mm/s over its last {TAIL} s"
        if row["tail_speeds"]
        else ""
    )
    return (
        f"{row['engine']} {row['family']}: {row['counts']}; close median "
        f"{statistics.median(row['durations'] or [float('nan')]):.3f} s (limit "
        f"{row['limit']:.2f} s)"
        f"{chatter}"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("task", type=task_file)
    args = parser.parse_args(argv)
    for row in measure(concept_specs(load_task(args.task))):
        sys.stdout.write(format_row(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
