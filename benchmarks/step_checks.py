"""What pybullet's per-step reads cost: keyword against positional arguments, per call.

After every step a trial reads the part's pose and velocity and its contact points with
the fingers (the blow-up and penetration checks), and during the carry the TCP's pose
(the slip check). This script runs one magnet trial in the middle of its first slice
(d = 5 mm: a groove, five contacts) and, in its final state, times each read with
keyword arguments (``physicsClientId=...``) and with positional ones, and the trial's
whole per-step checks as they run (best of 3 repeats of 20,000 calls each). Run with the
code of another commit on ``PYTHONPATH`` it times that code's checks.

    python benchmarks/step_checks.py
"""

from __future__ import annotations

import argparse
import timeit

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import _REPOSITORY
from gripopt.sim import trial, world
from gripopt.sim._quiet_import import pybullet
from gripopt.task import load_task

N_CALLS = 20_000


def _microseconds(function) -> float:
    return 1e6 * min(timeit.repeat(function, number=N_CALLS, repeat=3)) / N_CALLS


class _TimedTrial(trial._Trial):
    """A pybullet trial that times its per-step reads once it has run."""

    def run(self) -> str:
        status = super().run()
        c, part, gripper = self.client, self.object, self.gripper.body
        n_contacts = len(pybullet.getContactPoints(part, gripper, -2, -2, c))
        print(f"{status}, {self.n_steps} steps, {n_contacts} contact points at the end; "
              "microseconds a call, keyword / positional arguments:")
        reads = {
            "part pose": (lambda: pybullet.getBasePositionAndOrientation(part,
                                                                          physicsClientId=c),
                          lambda: pybullet.getBasePositionAndOrientation(part, c)),
            "part velocity": (lambda: pybullet.getBaseVelocity(part, physicsClientId=c),
                              lambda: pybullet.getBaseVelocity(part, c)),
            "contact points": (lambda: pybullet.getContactPoints(bodyA=part, bodyB=gripper,
                                                                 physicsClientId=c),
                               lambda: pybullet.getContactPoints(part, gripper, -2, -2, c)),
            "TCP pose": (lambda: pybullet.getLinkState(gripper, world.TCP_LINK,
                                                       computeForwardKinematics=1,
                                                       physicsClientId=c),
                         lambda: pybullet.getLinkState(gripper, world.TCP_LINK, 0, 1, c)),
        }
        for name, (keyword, positional) in reads.items():
            print(f"  {name}: {_microseconds(keyword):.2f} / {_microseconds(positional):.2f}")
        print(f"  the checks after a step: {_microseconds(self._check):.2f}; "
              f"the slip check: {_microseconds(self._has_slipped):.2f}")
        return status


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.parse_args()
    task = load_task(_REPOSITORY / "tasks/magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        (spec,) = evaluator.specs(task.design.with_values({"d": 5e-3}))[:1]
    with world.connect() as client:
        _TimedTrial(client, spec, spec.timestep, None, False).run()


if __name__ == "__main__":
    main()
