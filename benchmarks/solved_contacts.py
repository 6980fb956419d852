"""Contact points far apart, left out of pybullet's solver: what it saves and changes.

Runs each bundled scene's trials twice in this process, once as the simulator does
(points farther apart than ``trial.SOLVED_APPROACH_SPEED`` times the step are left out)
and once with every manifold point solved, and prints per scene: how many trials are
the same bit for bit, the share of the part's contact points left out, the farthest
apart a point with a normal force was (every point solved) and the wall time per trial
both ways (``run_trials``, once each: compare within one run; docs/performance.md,
docs/decisions.md).

    python benchmarks/solved_contacts.py
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from unittest import mock

import pybullet
from _scenes import GEAR_TASK, stage_one_specs

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
EVERY_POINT_SPEED = 1.0e21  # m/s: every manifold point within 1e18 m is solved

TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
ALL = 10**6  # more trials than any set has

#: name: specs of the scene (stage 1's are the bench's: every trial, or n spread over them)
SCENES = {
    "magnet, start design": lambda: magnet_specs({}),
    "magnet, 5 mm groove": lambda: magnet_specs({"d": 0.005}),
    "trapezoid, stage 1 SMS": lambda: stage_one_specs(TRAPEZOID, ALL),
    "trapezoid, stage 1 nominal_cut": lambda: stage_one_specs(
        TRAPEZOID, ALL, ["finger.family=nominal_cut"]
    ),
    "bevel gear, stage 1 SMS": lambda: stage_one_specs(ROOT / GEAR_TASK, 8),
}


def magnet_specs(values: dict):
    """The magnet's trial specs at its start design with ``values`` (SI)."""
    task = load_task(ROOT / "tasks" / "magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        return evaluator.specs(task.design.with_values(values) if values else task.design)


def _fields(result: trial.TrialResult) -> tuple:
    return (
        result.status,
        result.n_steps,
        result.pose_after_close.tobytes(),
        result.pose_after_motion.tobytes(),
        result.contact_points.tobytes(),
        result.contact_forces.tobytes(),
        result.max_penetration,
        result.finger_opening,
    )


def measure(specs) -> dict:
    """Both ways over ``specs``: trials the same, points left out, farthest active, time."""
    limit = trial.solved_contact_distance(specs[0], specs[0].timestep)
    counts = {"points": 0, "left_out": 0, "farthest_active": 0.0}
    every_point = False

    def watch(client, sim_time, tcp_pose):  # the trial's on_step: after every step
        for point in pybullet.getContactPoints(physicsClientId=client):
            counts["points"] += 1
            counts["left_out"] += point[8] > limit
            if every_point and point[9] > 0:
                counts["farthest_active"] = max(counts["farthest_active"], point[8])

    runs, seconds = {}, {}
    for speed in (trial.SOLVED_APPROACH_SPEED, EVERY_POINT_SPEED):
        every_point = speed == EVERY_POINT_SPEED
        # read when a trial sets its solved contact distance: this way's trials only
        with mock.patch.object(trial, "SOLVED_APPROACH_SPEED", speed):
            runs[every_point] = [
                _fields(trial.simulate(s, s.timestep, on_step=watch)) for s in specs
            ]
            start = time.perf_counter()  # timed again without the watch
            trial.run_trials(specs)
            seconds[every_point] = (time.perf_counter() - start) / len(specs)
    return {
        "n_trials": len(specs),
        "same": sum(a == b for a, b in zip(runs[False], runs[True])),
        "left_out": counts["left_out"] / max(counts["points"], 1),
        "farthest_active": counts["farthest_active"],
        "limit": limit,
        "seconds": seconds[False],
        "seconds_every_point": seconds[True],
    }


def format_measurement(name: str, m: dict) -> str:
    return (
        f"{name}: {m['n_trials']} trials, {m['same']} the same bit for bit; "
        f"{100 * m['left_out']:.0f} % of the points left out; farthest apart with a "
        f"force {1e3 * m['farthest_active']:.3f} mm; {1e3 * m['seconds']:.0f} ms per "
        f"trial against {1e3 * m['seconds_every_point']:.0f} ms with every point "
        f"solved\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    for name, scene_specs in SCENES.items():
        sys.stdout.write(format_measurement(name, measure(scene_specs())))
        sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
