"""pybullet's per-step reads take their fast paths and change no trial.

The checks that run after every step (blow-up, penetration, slip, rest) read the part's
pose and velocity, the TCP's pose and the contact points with positional arguments and
plain floats (``world.base_pose``, ``world.min_contact_distance``, ...). These tests run
the same trials with the plain readings they replaced -- keyword arguments, named
contact tuples, numpy norms -- and compare them field by field: a box lifted, a box that
slips out of the fingers (the slip check ends the trial), and the trapezoid's motion
sequence in stage 1's SMS fingers, every variant.
"""

from __future__ import annotations

import math

import numpy as np
import pybullet

from gripopt.sim import bodies, trial, world
from tests.sim.test_solved_contacts import _fields, _trapezoid_specs
from tests.sim.test_trial import FRICTION_LIMIT, box_spec


def _plain_step(client: int) -> None:
    pybullet.stepSimulation(physicsClientId=client)


def _plain_check(self) -> None:
    client = self.client
    position, orientation = pybullet.getBasePositionAndOrientation(
        self.object, physicsClientId=client
    )
    self.object_pose = world.Pose(position, orientation)
    linear, angular = pybullet.getBaseVelocity(self.object, physicsClientId=client)
    values = (*position, *orientation, *linear, *angular)
    if not all(map(math.isfinite, values)) or math.hypot(*linear) > self.spec.max_speed:
        raise trial.InvalidSimulation
    points = world.contacts(client, self.object, self.gripper.body)
    if points:
        distance = min(point.distance for point in points)
        self.max_penetration = max(self.max_penetration, -distance)
        if not math.isfinite(distance) or -distance > self.spec.max_penetration:
            raise trial.InvalidSimulation


def _plain_tcp(self) -> world.Pose:
    state = pybullet.getLinkState(
        self.gripper.body, bodies.TCP_LINK, computeForwardKinematics=1, physicsClientId=self.client
    )
    return world.Pose(state[4], state[5])


def _plain_relative(frame: world.Pose, pose: world.Pose) -> world.Pose:
    inverse = pybullet.invertTransform(frame.position, frame.orientation)
    return world.compose(world.Pose(*inverse), pose)


def _plain_is_at_rest(self) -> bool:
    linear, angular = pybullet.getBaseVelocity(self.object, physicsClientId=self.client)
    state = pybullet.getLinkState(
        self.gripper.body,
        bodies.TCP_LINK,
        computeLinkVelocity=1,
        computeForwardKinematics=1,
        physicsClientId=self.client,
    )
    return bool(
        np.linalg.norm(np.array(linear) - np.array(state[6])) < trial.REST_SPEED
        and np.linalg.norm(np.array(angular) - np.array(state[7])) < trial.REST_ANGULAR_SPEED
    )


def test_fast_step_readings_give_the_same_trials(monkeypatch):
    specs = [
        box_spec(10.0, lift_distance=0.05),
        box_spec(0.5 * FRICTION_LIMIT),
        *_trapezoid_specs([])[:3],
    ]
    fast = [_fields(trial.simulate(spec, spec.timestep)) for spec in specs]
    monkeypatch.setattr(world, "step", _plain_step)
    monkeypatch.setattr(world, "relative", _plain_relative)
    monkeypatch.setattr(trial._Trial, "_check", _plain_check)
    monkeypatch.setattr(trial._Trial, "_tcp", _plain_tcp)
    monkeypatch.setattr(trial._Trial, "_is_at_rest", _plain_is_at_rest)
    plain = [_fields(trial.simulate(spec, spec.timestep)) for spec in specs]
    assert [f[0] for f in plain] == ["held", "failure", "held", "held", "held"]
    assert fast == plain
