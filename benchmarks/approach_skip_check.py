"""Jumping the fingers over their free approach, measured trial for trial (from before
the protocol skipped it once the part rests, ``evaluation.approach_gap``).

Before the fingers touch the part nothing happens to it but settling (on the support,
or floating at rest), so the close could jump the fingers over the rest of their free
approach once the part has settled, as cruise skipping jumps over a cruise. This script
tries it on the bench's scenes (the magnet's start design, all its trials; the
trapezoid's 8 trials of stage 1's SMS fingers with the motion sequence) two ways: the
fingers jump to ``GAP`` from the part, at the closing speed, at the start of the close,
or once the part has settled by cruise skipping's drift rule (``cruise.is_settled``,
0.5 s ahead). It prints the steps saved and how far the final poses move against the
full close (docs/performance.md).

    python benchmarks/approach_skip_check.py
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pybullet
from _scenes import SMS_TASK, stage_one_specs

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import cruise, protocol, trial, world
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
GAP = 1.0e-3  # m, left between the fingers and the part after the jump
SETTLE_HORIZON = 0.5  # s, the drift rule's look-ahead
N_TRAPEZOID = 8
WHEN = ("at once", "once settled")


class Jump:
    """A watcher (``gripopt.sim`` ``watch``) that jumps the fingers over their free
    approach once in the close: at its start (``at_once``), or once the part's pose in
    the TCP frame, sampled every ``REST_TIME``, has settled by the drift rule. It changes
    the trial on purpose: it is the protocol variant measured."""

    def __init__(self, at_once: bool):
        self.at_once = at_once
        self.approaching = False
        self.samples: list[np.ndarray] = []

    def __call__(self, attempt) -> None:
        if attempt.n_steps == attempt.phase_start:  # a phase starts: no step
            if attempt.phase == "close":
                self.approaching, self.samples = True, []
                if self.at_once:
                    self._jump(attempt)
            return
        if not self.approaching:
            return
        n_rest = max(1, int(round(protocol.REST_TIME / attempt.timestep)))
        if attempt.n_steps % n_rest == 0:
            self.samples.append(attempt.object_in_tcp())
        if cruise.is_settled(self.samples, SETTLE_HORIZON):
            self._jump(attempt)

    def _jump(self, attempt) -> None:
        self.approaching = False
        client, gripper, spec = attempt.client, attempt.gripper, attempt.spec
        points = world.closest_points(client, gripper.body, attempt.object, 0.1)
        gap = min((p.distance for p in points if p.link_a in attempt.finger_of_link), default=0.0)
        step = spec.closing_speed * attempt.timestep
        jump = max(0, int((gap - GAP) / step)) * step  # whole steps of the free stroke
        for joint in gripper.finger_joints:
            position = world.joint_state(client, gripper.body, joint).position
            pybullet.resetJointState(
                gripper.body, joint, position + jump, spec.closing_speed, physicsClientId=client
            )


def run(specs, when: str | None = None) -> list[trial.TrialResult]:
    """The trials of ``specs`` on pybullet: the full close (``when`` None) or the fingers
    jumped ``when`` (one of :data:`WHEN`); one attempt each, on one kept server. The
    protocol's own skip of the approach (``approach_gap``) is off in both: this is the
    measurement from before it."""
    client = world.kept_client()
    return [
        trial.simulate(
            replace(spec, approach_gap=None),
            spec.timestep,
            client=client,
            watch=None if when is None else Jump(when == "at once"),
        )
        for spec in specs
    ]


def compare(full, jumped) -> dict:
    """Steps a trial both ways, statuses kept, and how far the final poses moved (mm, deg)."""
    shifts = [
        1e3 * math.dist(a.pose_after_motion[:3], b.pose_after_motion[:3])
        for a, b in zip(full, jumped)
    ]
    turns = [
        math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
        for a, b in zip(full, jumped)
    ]
    return {
        "n_trials": len(full),
        "steps_full": float(np.mean([r.n_steps for r in full])),
        "steps_jumped": float(np.mean([r.n_steps for r in jumped])),
        "same_status": sum(a.status == b.status for a, b in zip(full, jumped)),
        "shifts_mm": shifts,
        "turns_deg": turns,
    }


def measure(scenes: dict[str, list]) -> list[dict]:
    """One row per scene and way of jumping: its :func:`compare` against the full close."""
    rows = []
    for name, specs in scenes.items():
        full = run(specs)
        for when in WHEN:
            rows.append({"scene": name, "when": when, **compare(full, run(specs, when))})
    return rows


def bench_scenes(n_trapezoid: int = N_TRAPEZOID) -> dict[str, list]:
    """The bench's scenes: the magnet's start design (every trial) and the trapezoid's
    stage-1 SMS fingers (``n_trapezoid`` trials spread over its set)."""
    magnet_task = load_task(ROOT / "tasks" / "magnet.yaml")
    with Executor(n_jobs=1) as executor:
        magnet = Evaluator(magnet_task, executor).specs(magnet_task.design)
    return {"magnet": magnet, "trapezoid": stage_one_specs(ROOT / SMS_TASK, n_trapezoid)}


def format_row(row: dict) -> str:
    shifts, turns = row["shifts_mm"], row["turns_deg"]
    return (
        f"{row['scene']}, jump {row['when']}: {row['n_trials']} trials, "
        f"{row['steps_full']:.0f} steps a trial, {row['steps_jumped']:.0f} with the "
        f"jump; the same status in {row['same_status']}; final pose moved by "
        f"{np.median(shifts):.4f} mm and {np.median(turns):.4f} deg (median), "
        f"{max(shifts):.4f} mm and {max(turns):.4f} deg (largest)"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    for row in measure(bench_scenes()):
        sys.stdout.write(format_row(row) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
