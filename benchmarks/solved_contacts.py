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

import time

import pybullet

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import _REPOSITORY, GEAR_TASK, _stage_one_specs
from gripopt.sim import trial
from gripopt.task import load_task

EVERY_POINT_SPEED = 1.0e21  # m/s: every manifold point within 1e18 m is solved

TRAPEZOID = "tasks/trapezoid_eol.yaml"
ALL = 10**6  # more trials than any set has

#: name: specs of the scene (stage 1's are the bench's: every trial, or n spread over them)
SCENES = {
    "magnet, start design": lambda: _magnet_specs({}),
    "magnet, 5 mm groove": lambda: _magnet_specs({"d": 0.005}),
    "trapezoid, stage 1 SMS": lambda: _stage_one_specs(TRAPEZOID, ALL),
    "trapezoid, stage 1 nominal_cut":
        lambda: _stage_one_specs(TRAPEZOID, ALL, ["finger.family=nominal_cut"]),
    "bevel gear, stage 1 SMS": lambda: _stage_one_specs(GEAR_TASK, 8),
}


def _magnet_specs(values: dict):
    task = load_task(_REPOSITORY / "tasks/magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        return evaluator.specs(task.design.with_values(values) if values else task.design)


def _fields(result: trial.TrialResult) -> tuple:
    return (result.status, result.n_steps, result.pose_after_close.tobytes(),
            result.pose_after_motion.tobytes(), result.contact_points.tobytes(),
            result.contact_forces.tobytes(), result.max_penetration, result.finger_opening)


def _measure(specs) -> dict:
    """Both ways over ``specs``: trials the same, points left out, farthest active, time."""
    default_speed = trial.SOLVED_APPROACH_SPEED
    limit = trial.solved_contact_distance(specs[0], specs[0].timestep)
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
    for name, scene_specs in SCENES.items():
        specs = scene_specs()
        m = _measure(specs)
        print(f"{name}: {len(specs)} trials, {m['same']} the same bit for bit; "
              f"{100 * m['left_out']:.0f} % of the points left out; farthest apart with a "
              f"force {1e3 * m['farthest_active']:.3f} mm; {1e3 * m['seconds']:.0f} ms per "
              f"trial against {1e3 * m['seconds_every_point']:.0f} ms with every point "
              f"solved", flush=True)


if __name__ == "__main__":
    main()
