"""Contact points left out of pybullet's solver change no trial (``trial.SOLVED_APPROACH_SPEED``).

pybullet keeps a pair's contact points until they are 2 cm apart and, by default, makes
every one of them a row of its solver. A point farther apart than the bodies approach
in one step keeps a zero impulse, so leaving it out must give the same trial bit for
bit. These tests run the same trials both ways on the scenes with such points (the
trapezoid in stage 1's SMS and nominal_cut fingers, every variant; the magnet's fingers
have none) and check that points were left out at all, so that the comparison says
something.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pybullet
import pytest

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial
from gripopt.task import load_task
from tests.conftest import ROOT
from tests.sim.test_trial import box_spec

TASKS = ROOT / "tasks"
N_TRIALS = 6
EVERY_POINT_SPEED = 1.0e21  # m/s: every manifold point within 1e18 m is solved


def _trapezoid_specs(overrides: list[str]):
    task = load_task(
        TASKS / "trapezoid_eol.yaml", ["evaluation.motion_distance=100 mm", *overrides]
    )
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage.selection
        specs = evaluator.specs(task.design.with_values({"B": selection.B, "t": selection.t}))
    picks = np.linspace(0, len(specs) - 1, N_TRIALS).round().astype(int)
    return [specs[i] for i in picks]


SCENES = {
    "trapezoid_sms": lambda: _trapezoid_specs([]),
    "trapezoid_nominal_cut": lambda: _trapezoid_specs(["finger.family=nominal_cut"]),
}


def _fields(result: trial.TrialResult) -> tuple:
    return (
        result.status,
        result.n_steps,
        result.pose_after_close.tobytes(),
        result.pose_after_motion.tobytes(),
        result.contact_points.tobytes(),
        result.contact_normals.tobytes(),
        result.contact_forces.tobytes(),
        result.max_penetration,
        result.finger_opening,
    )


@pytest.mark.parametrize("scene", sorted(SCENES))
def test_points_left_out_of_the_solver_change_no_trial(scene, monkeypatch):
    specs = SCENES[scene]()
    left_out = 0

    def count_left_out(client, sim_time, tcp_pose):
        nonlocal left_out
        limit = trial.solved_contact_distance(specs[0], specs[0].timestep)
        left_out += sum(p[8] > limit for p in pybullet.getContactPoints(physicsClientId=client))

    pruned = [_fields(trial.simulate(s, s.timestep, on_step=count_left_out)) for s in specs]
    monkeypatch.setattr(trial, "SOLVED_APPROACH_SPEED", EVERY_POINT_SPEED)
    every_point = [_fields(trial.simulate(s, s.timestep)) for s in specs]
    assert left_out > 0, "no contact point was left out: the comparison says nothing"
    assert pruned == every_point


def test_a_faster_gripper_solves_points_farther_apart():
    spec = replace(box_spec(1.0), closing_speed=0.05)
    assert trial.solved_contact_distance(spec, 1e-3) == pytest.approx(3e-4)  # 50 mm/s
    fast = replace(spec, closing_speed=0.5)  # the fingers close on each other at 1 m/s
    assert trial.solved_contact_distance(fast, 1e-3) == pytest.approx(3e-3)
    assert trial.solved_contact_distance(fast, 5e-4) == pytest.approx(1.5e-3)
