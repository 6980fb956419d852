"""Why the solver runs all its iterations: stopping it early, measured.

Most of a part-shaped trial's step is the constraint solver's 50 iterations over the
contact rows (docs/performance.md), and the solver can stop once the largest squared
impulse change of an iteration falls below ``solverResidualThreshold`` (pybullet's
default 1e-7 (N s)^2; this project sets 0, docs/decisions.md). This script runs the
trapezoid's trials (stage 1's SMS fingers, the full motion sequence, 16 spread over its
trial set) with each threshold given, alternating with the project's 0, and prints the
time a trial and how far the final poses move against the full iterations, against
cruise skipping's tolerance of 0.05 mm and 0.05 deg.

    python benchmarks/solver_stop_check.py 1e-7 1e-9 1e-11
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from gripopt.common.poses import rotation_angle_between
from gripopt.jobs.bench import SMS_TASK, _stage_one_specs
from gripopt.sim import trial, world

N_TRIALS = 16


def _run(specs, threshold: float) -> tuple[list, float]:
    """The trials' results at this residual threshold, and the seconds a trial."""
    saved = world.ENGINE_PARAMETERS["solverResidualThreshold"]
    world.ENGINE_PARAMETERS["solverResidualThreshold"] = threshold
    try:
        start = time.perf_counter()
        results = trial.run_trials(specs)
        return results, (time.perf_counter() - start) / len(specs)
    finally:
        world.ENGINE_PARAMETERS["solverResidualThreshold"] = saved


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("thresholds", type=float, nargs="+", help="(N s)^2, e.g. 1e-7")
    arguments = parser.parse_args()
    specs = _stage_one_specs(SMS_TASK, N_TRIALS)
    for threshold in arguments.thresholds:
        full, full_time = _run(specs, 0.0)
        early, early_time = _run(specs, threshold)
        shifts = [1e3 * math.dist(a.pose_after_motion[:3], b.pose_after_motion[:3])
                  for a, b in zip(full, early)]
        turns = [math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
                 for a, b in zip(full, early)]
        print(f"threshold {threshold:g}: {len(specs)} trials, {1e3 * early_time:.0f} ms a "
              f"trial against {1e3 * full_time:.0f} ms; {np.mean([r.n_steps for r in early]):.0f}"
              f" steps against {np.mean([r.n_steps for r in full]):.0f}; the same status in "
              f"{sum(a.status == b.status for a, b in zip(full, early))}; final pose moved by "
              f"{np.median(shifts):.4f} mm and {np.median(turns):.4f} deg (median), "
              f"{max(shifts):.4f} mm and {max(turns):.4f} deg (largest)")


if __name__ == "__main__":
    main()
