"""Contact points far apart, left out of pybullet's solver: what it saves and changes.

Runs each bundled scene's trials twice in this process, once as the simulator does
(points farther apart than ``trial.SOLVED_APPROACH_SPEED`` times the step are left out)
and once with every manifold point solved, and prints per scene: how many trials are
the same bit for bit, the share of the part's contact points left out, the farthest
apart a point with a normal force was (every point solved) and the wall time per trial
both ways (``run_trials``, once each: compare within one run; docs/performance.md,
docs/decisions.md).

    python docs/solved_contacts.py
"""

from __future__ import annotations

import time

import numpy as np
import pybullet

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial
from gripopt.task import load_task

EVERY_POINT_SPEED = 1.0e21  # m/s: every manifold point within 1e18 m is solved

#: name: (task, design values, start from stage 1's (B*, t*), trials spread over the set)
SCENES = {
    "magnet, start design": ("tasks/magnet.yaml", {}, False, None),
    "magnet, 5 mm groove": ("tasks/magnet.yaml", {"d": 0.005}, False, None),
    "trapezoid, stage 1 SMS": ("tasks/trapezoid_eol.yaml", {}, True, None),
    "trapezoid, stage 1 nominal_cut": ("tasks/trapezoid_eol.yaml", {}, True, None),
    "bevel gear, stage 1 SMS": ("tasks/bevel_gear.yaml", {}, True, 8),
}


def _specs(path: str, values: dict, stage1: bool, n_trials: int | None, family: str | None):
    overrides = [f"finger.family={family}"] if family else []
    task = load_task(path, overrides)
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        design = task.design
        if stage1:
            selection = evaluator.fingers.stage.selection
            design = design.with_values({"B": selection.B, "t": selection.t})
        specs = evaluator.specs(design.with_values(values) if values else design)
    if n_trials:
        picks = np.unique(np.linspace(0, len(specs) - 1, n_trials).round().astype(int))
        specs = [specs[i] for i in picks]
    return specs


def _fields(result: trial.TrialResult) -> tuple:
    return (result.status, result.n_steps, result.pose_after_close.tobytes(),
            result.pose_after_motion.tobytes(), result.contact_points.tobytes(),
            result.contact_forces.tobytes(), result.max_penetration, result.finger_opening)


def _measure(specs) -> dict:
    """Both ways over ``specs``: trials the same, points left out, farthest active, time."""
    default_speed = trial.SOLVED_APPROACH_SPEED
    limit = default_speed * specs[0].timestep
    counts = {"points": 0, "left_out": 0, "farthest_active": 0.0}

    def watch(client, sim_time, tcp_pose):
        for point in pybullet.getContactPoints(physicsClientId=client):
            counts["points"] += 1
            counts["left_out"] += point[8] > limit
            if trial.SOLVED_APPROACH_SPEED == EVERY_POINT_SPEED and point[9] > 0:
                counts["farthest_active"] = max(counts["farthest_active"], point[8])

    runs, seconds = {}, {}
    try:
        for speed in (default_speed, EVERY_POINT_SPEED):
            trial.SOLVED_APPROACH_SPEED = speed
            runs[speed] = [_fields(trial.simulate(s, s.timestep, on_step=watch))
                           for s in specs]
            start = time.perf_counter()  # timed again without the watch
            trial.run_trials(specs)
            seconds[speed] = (time.perf_counter() - start) / len(specs)
    finally:
        trial.SOLVED_APPROACH_SPEED = default_speed
    return {
        "same": sum(a == b for a, b in zip(runs[default_speed], runs[EVERY_POINT_SPEED])),
        "left_out": counts["left_out"] / max(counts["points"], 1),
        "farthest_active": counts["farthest_active"],
        "seconds": seconds[default_speed],
        "seconds_every_point": seconds[EVERY_POINT_SPEED],
    }


def main() -> None:
    for name, (path, values, stage1, n_trials) in SCENES.items():
        family = "nominal_cut" if "nominal_cut" in name else None
        specs = _specs(path, values, stage1, n_trials, family)
        m = _measure(specs)
        print(f"{name}: {len(specs)} trials, {m['same']} the same bit for bit; "
              f"{100 * m['left_out']:.0f} % of the points left out; farthest apart with a "
              f"force {1e3 * m['farthest_active']:.3f} mm; {1e3 * m['seconds']:.0f} ms per "
              f"trial against {1e3 * m['seconds_every_point']:.0f} ms with every point "
              f"solved", flush=True)


if __name__ == "__main__":
    main()
