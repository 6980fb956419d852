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
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np
from _scenes import SMS_TASK, stage_one_specs

from gripopt.common.poses import rotation_angle_between
from gripopt.sim import trial, world

ROOT = Path(__file__).resolve().parents[1]
N_TRIALS = 16


def run(specs, threshold: float) -> tuple[list, float]:
    """The trials' results at this residual threshold ((N s)^2), and the seconds a trial."""
    # Every trial sets the engine's parameters from this table: changed for these only.
    with mock.patch.dict(world.ENGINE_PARAMETERS, {"solverResidualThreshold": threshold}):
        start = time.perf_counter()
        results = trial.run_trials(specs)
        return results, (time.perf_counter() - start) / len(specs)


def measure(specs, thresholds) -> list[dict]:
    """Per threshold, alternating with the project's 0: seconds and steps a trial both
    ways, statuses kept, and how far the final poses moved (mm, deg)."""
    rows = []
    for threshold in thresholds:
        full, full_time = run(specs, 0.0)
        early, early_time = run(specs, threshold)
        rows.append(
            {
                "threshold": threshold,
                "n_trials": len(specs),
                "seconds": early_time,
                "seconds_full": full_time,
                "steps": float(np.mean([r.n_steps for r in early])),
                "steps_full": float(np.mean([r.n_steps for r in full])),
                "same_status": sum(a.status == b.status for a, b in zip(full, early)),
                "shifts_mm": [
                    1e3 * math.dist(a.pose_after_motion[:3], b.pose_after_motion[:3])
                    for a, b in zip(full, early)
                ],
                "turns_deg": [
                    math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
                    for a, b in zip(full, early)
                ],
            }
        )
    return rows


def format_row(row: dict) -> str:
    shifts, turns = row["shifts_mm"], row["turns_deg"]
    return (
        f"threshold {row['threshold']:g}: {row['n_trials']} trials, "
        f"{1e3 * row['seconds']:.0f} ms a trial against {1e3 * row['seconds_full']:.0f} ms; "
        f"{row['steps']:.0f} steps against {row['steps_full']:.0f}; the same status in "
        f"{row['same_status']}; final pose moved by {np.median(shifts):.4f} mm and "
        f"{np.median(turns):.4f} deg (median), {max(shifts):.4f} mm and {max(turns):.4f} "
        "deg (largest)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("thresholds", type=float, nargs="+", help="(N s)^2, e.g. 1e-7")
    arguments = parser.parse_args(argv)
    for row in measure(stage_one_specs(ROOT / SMS_TASK, N_TRIALS), arguments.thresholds):
        sys.stdout.write(format_row(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
