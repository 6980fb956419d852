"""Cruise skipping against the full cruise and against a 0.1 µm nudge, trial by trial.

Prints, for the first N trials of the trapezoid task with the fingers of the middle of
its (B, t) range (SMS, or the family given), the final-pose difference between the run
with skipping and the full run, and between the full run and the same run with the
start pose moved 0.1 µm along y: the simulator's own sensitivity, which bounds how
exact any change of a trial can be (docs/decisions.md, "How exact skipping can be").

    python benchmarks/cruise_skip_check.py [sms|nominal_cut] [N] [pybullet|mujoco]
"""

import math
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import run_trials
from gripopt.task import load_task

TASK = Path(__file__).resolve().parents[1] / "tasks" / "trapezoid_eol.yaml"
NUDGE = 1e-7  # m along y of the start pose


def difference(a, b) -> tuple[float, float]:
    """mm and deg between the final poses of two held trials (NaN otherwise)."""
    if a.status != "held" or b.status != "held":
        return math.nan, math.nan
    shift = np.linalg.norm(a.pose_after_motion[:3] - b.pose_after_motion[:3]) * 1e3
    turn = math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
    return float(shift), turn


def main(family: str = "sms", n_trials: int = 20, engine: str = "pybullet") -> None:
    task = load_task(TASK, [f"finger.family={family}"])
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        design = task.design  # the middle of the task's (B, t) range
        specs = evaluator.specs(design)[:n_trials]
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
    print(f"{engine}: {family} fingers, B = {design.B * 1e3:.1f} mm, t = {design.t * 1e3:.2f} mm")
    print("status full/skip/nudge  steps full/skip  skip vs full (mm, deg)  nudge vs full")
    for a, b, c in zip(full, skipped, nudged):
        print(
            f"{a.status}/{b.status}/{c.status}  {a.n_steps}/{b.n_steps}"
            "  {:.4f} {:.4f}  {:.4f} {:.4f}".format(*difference(a, b), *difference(a, c))
        )
    print(
        f"wall time per trial: full {full_s / len(specs) * 1e3:.0f} ms, "
        f"skipped {skipped_s / len(specs) * 1e3:.0f} ms"
    )


if __name__ == "__main__":
    family = sys.argv[1] if len(sys.argv) > 1 else "sms"
    n_trials = int(sys.argv[2]) if len(sys.argv) > 2 else 20
    main(family, n_trials, *sys.argv[3:4])
