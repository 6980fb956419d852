"""Skipping the cruises of a part that jitters in place, against running them whole.

Runs every trial of the trapezoid task in SMS fingers of width B (stage 1's thickness)
twice in this process, on pybullet, with the motion sequence: with the jitter rule
(``protocol.jitters_in_place``) and without it, and prints the mean steps per trial,
the wall time, how many trials changed and the largest change of the final pose
(docs/decisions.md, "Cruise skipping"). ``angle=full`` lets the poses lie within the
whole angle drift budget of their mean instead of half of it. ``trace=N`` instead
follows trial N without the rule through each cruise: how far its pose moves between
samples and how far from the cruise's first sample it gets.

    python benchmarks/cruise_jitter_check.py              # B = 30 mm
    python benchmarks/cruise_jitter_check.py 20 angle=full
    python benchmarks/cruise_jitter_check.py trace=60
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import protocol, trial
from gripopt.task import load_task


def _specs(width: float):
    task = load_task("tasks/trapezoid_eol.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        thickness = evaluator.fingers.stage.selection.t
        return evaluator.specs(task.design.with_values({"B": width, "t": thickness}))


def _trace(spec) -> None:
    """Print how the pose moves through each cruise of ``spec``, without the jitter rule."""
    cruises: list[list[np.ndarray]] = []
    settled_cycle = protocol.settled_cycle

    def recorded(poses, skipped_time):
        if len(poses) == 1:
            cruises.append([])
        cruises[-1].append(poses[-1])
        return settled_cycle(poses, skipped_time)

    protocol.settled_cycle = recorded
    protocol.jitters_in_place = lambda poses, skipped_time: False
    (result,) = trial.run_trials([spec])
    for k, poses in enumerate(cruises):
        steps = [(1e6 * math.dist(a[:3], b[:3]), math.degrees(rotation_angle_between(a, b)))
                 for a, b in zip(poses[:-1], poses[1:])]
        away = [(1e6 * math.dist(poses[0][:3], p[:3]),
                 math.degrees(rotation_angle_between(poses[0], p))) for p in poses]
        if steps:
            shifts, turns = np.array(steps).T
            print(f"cruise {k + 1}: {len(poses)} samples; between samples {shifts.min():.1f}-"
                  f"{shifts.max():.1f} um and {turns.min():.4f}-{turns.max():.4f} deg; at "
                  f"most {max(a for a, _ in away):.1f} um and {max(t for _, t in away):.4f} "
                  f"deg from its first sample")
    print(f"{result.status}, {result.n_steps} steps")


def main() -> None:
    args = [a for a in sys.argv[1:] if "=" not in a]
    width = 1e-3 * float(args[0]) if args else 0.030
    if "angle=full" in sys.argv[1:]:
        protocol.JITTER_ANGLE = protocol.CRUISE_DRIFT_ANGLE
    specs = _specs(width)
    traced = [a.split("=")[1] for a in sys.argv[1:] if a.startswith("trace=")]
    if traced:
        _trace(specs[int(traced[0])])
        return
    jitter_rule = protocol.jitters_in_place
    fired = 0

    def counted(poses, skipped_time):
        nonlocal fired
        does = jitter_rule(poses, skipped_time)
        fired += does
        return does

    runs = {}
    for name, rule in (("without", lambda poses, skipped_time: False), ("with", counted)):
        protocol.jitters_in_place = rule
        start = time.perf_counter()
        runs[name] = (trial.run_trials(specs), time.perf_counter() - start)
    protocol.jitters_in_place = jitter_rule
    (full, full_s), (skipped, skipped_s) = runs["without"], runs["with"]
    changed = [(a, b) for a, b in zip(full, skipped) if a.n_steps != b.n_steps]
    shifts = [1e3 * math.dist(a.pose_after_motion[:3], b.pose_after_motion[:3])
              for a, b in changed]
    turns = [math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
             for a, b in changed]
    print(f"trapezoid, SMS B = {1e3 * width:.1f} mm, jitter band "
          f"{1e6 * protocol.CRUISE_DRIFT_POSITION:.0f} um and "
          f"{math.degrees(protocol.JITTER_ANGLE):.4f} deg: {len(specs)} trials, "
          f"{np.mean([r.n_steps for r in full]):.0f} steps a trial without the rule, "
          f"{np.mean([r.n_steps for r in skipped]):.0f} with it ({full_s:.1f} s against "
          f"{skipped_s:.1f} s); the rule fired {fired} times, in {len(changed)} trials; "
          f"the same status in {sum(a.status == b.status for a, b in zip(full, skipped))}")
    if changed:
        print(f"  final pose changed by at most {max(shifts):.4f} mm and {max(turns):.4f} "
              f"deg (median {np.median(shifts):.4f} mm, {np.median(turns):.4f} deg)")


if __name__ == "__main__":
    main()
