"""A carriage's target speed set only when it changes changes no pybullet trial.

A velocity motor keeps its target until it is given another, so through a cruise (one
speed for many steps) pybullet's trial sets nothing; these tests run the same trials
with the target set at every step, as before, and compare them field by field: the
magnet's lift and the trapezoid's motion sequence in stage 1's SMS fingers, every
variant. They also check that targets were left unset at all, so that the comparison
says something.
"""

from __future__ import annotations

from gripopt.sim import bodies, trial, world
from tests.sim.test_solved_contacts import _fields, _trapezoid_specs
from tests.sim.test_trial import box_spec


def _drives_every_step(self, axis: str, speed: float) -> None:
    joint = bodies.LIFT_JOINT if axis == "lift" else bodies.MOTION_JOINT
    world.drive(self.client, self.gripper.body, (joint,), speed, world.CARRIAGE_FORCE)


def test_targets_set_only_when_they_change_give_the_same_trials(monkeypatch):
    specs = [box_spec(10.0, lift_distance=0.05), *_trapezoid_specs([])[:3]]
    n_drives = []
    original = world.drive

    def counted(*args, **kwargs):
        n_drives[-1] += 1
        return original(*args, **kwargs)

    monkeypatch.setattr(world, "drive", counted)
    shortcut = []
    for spec in specs:
        n_drives.append(0)
        shortcut.append(_fields(trial.simulate(spec, spec.timestep)))
    monkeypatch.setattr(trial._Trial, "_drive_carriage", _drives_every_step)
    every_step = []
    for spec in specs:
        n_drives.append(0)
        every_step.append(_fields(trial.simulate(spec, spec.timestep)))
    assert all(few < many for few, many in zip(n_drives[: len(specs)], n_drives[len(specs) :]))
    assert shortcut == every_step
