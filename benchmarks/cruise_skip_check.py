"""Cruise skipping against the full cruise and against a 0.1 µm nudge, trial by trial.

Prints, for the first N trials of the trapezoid task with the fingers of the middle of
its (B, t) range (SMS, or the family given), the final-pose difference between the run
with skipping and the full run, and between the full run and the same run with the
start pose moved 0.1 µm along y: the simulator's own sensitivity, which bounds how
exact any change of a trial can be (docs/decisions.md, "How exact skipping can be").

    python benchmarks/cruise_skip_check.py [sms|nominal_cut] [N] [pybullet|mujoco]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from _repository import task_file

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, run_trials
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
TASK = ROOT / "tasks" / "trapezoid_eol.yaml"
NUDGE = 1e-7  # m along y of the start pose


def difference(a, b) -> tuple[float, float]:
    """mm and deg between the final poses of two held trials (NaN otherwise)."""
    if a.status != "held" or b.status != "held":
        return math.nan, math.nan
    shift = np.linalg.norm(a.pose_after_motion[:3] - b.pose_after_motion[:3]) * 1e3
    turn = math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
    return float(shift), turn


def task_specs(task_path=TASK, family: str = "sms", n_trials: int = 20):
    """The design (the task's: the middle of its (B, t) range) and the first ``n_trials``
    specs of the task with ``family`` fingers."""
    task = load_task(task_path, [f"finger.family={family}"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        return task.design, evaluator.specs(task.design)[:n_trials]


def measure(specs, engine: str = "pybullet") -> dict:
    """The trials run in full, with skipping and in full with the start nudged, and the
    seconds a trial of the first two."""
    start = time.perf_counter()
    full = run_trials([replace(s, skip_cruise=False) for s in specs], engine)
    full_s = time.perf_counter() - start
    start = time.perf_counter()
    skipped = run_trials([replace(s, skip_cruise=True) for s in specs], engine)
    skipped_s = time.perf_counter() - start
    nudged = run_trials(
        [
            replace(
                s,
                skip_cruise=False,
                object_pose=np.asarray(s.object_pose) + [0, NUDGE, 0, 0, 0, 0, 0],
            )
            for s in specs
        ],
        engine,
    )
    return {
        "full": full,
        "skipped": skipped,
        "nudged": nudged,
        "full_s": full_s / len(specs),
        "skipped_s": skipped_s / len(specs),
    }


def format_measurement(m: dict, engine: str, design) -> str:
    lines = [
        f"{engine}: {design.family} fingers, B = {design.B * 1e3:.1f} mm, "
        f"t = {design.t * 1e3:.2f} mm",
        "status full/skip/nudge  steps full/skip  skip vs full (mm, deg)  nudge vs full",
    ]
    for a, b, c in zip(m["full"], m["skipped"], m["nudged"]):
        lines.append(
            f"{a.status}/{b.status}/{c.status}  {a.n_steps}/{b.n_steps}"
            "  {:.4f} {:.4f}  {:.4f} {:.4f}".format(*difference(a, b), *difference(a, c))
        )
    lines.append(
        f"wall time per trial: full {m['full_s'] * 1e3:.0f} ms, "
        f"skipped {m['skipped_s'] * 1e3:.0f} ms"
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("family", nargs="?", default="sms", help="sms (default), nominal_cut")
    parser.add_argument("n_trials", nargs="?", type=int, default=20)
    parser.add_argument("engine", nargs="?", default="pybullet", choices=ENGINES)
    parser.add_argument(
        "--task", type=task_file, default=TASK, help="the task (default the trapezoid)"
    )
    args = parser.parse_args(argv)
    design, specs = task_specs(args.task, args.family, args.n_trials)
    sys.stdout.write(format_measurement(measure(specs, args.engine), args.engine, design))
    return 0


if __name__ == "__main__":
    sys.exit(main())
