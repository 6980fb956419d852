"""Why the fingers' free approach is simulated step by step: skipping it, measured.

Before the fingers touch the part nothing happens to it but settling (on the support,
or floating at rest), so the close could jump the fingers over the rest of their free
approach once the part has settled, as cruise skipping jumps over a cruise. This script
tries it on the bench's scenes (the magnet's start design, all its trials; the
trapezoid's 8 trials of stage 1's SMS fingers with the motion sequence) two ways: the
fingers jump to ``GAP`` from the part, at the closing speed, at the start of the close,
or once the part has settled by cruise skipping's drift rule (``protocol.is_settled``,
0.5 s ahead). It prints the steps saved and how far the final poses move against the
full close (docs/performance.md).

    python benchmarks/approach_skip_check.py
"""

from __future__ import annotations

import math

import numpy as np
import pybullet

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import _REPOSITORY, SMS_TASK, _stage_one_specs
from gripopt.sim import protocol, trial, world
from gripopt.task import load_task

GAP = 1.0e-3  # m, left between the fingers and the part after the jump
SETTLE_HORIZON = 0.5  # s, the drift rule's look-ahead


class _JumpingTrial(trial._Trial):
    """A pybullet trial whose close jumps the fingers once the part has settled."""

    waits_for_rest = True

    def _start_closing(self) -> None:
        super()._start_closing()
        self.approaching = True
        self.samples: list[np.ndarray] = []
        if not self.waits_for_rest:
            self._jump()

    def _step(self) -> None:
        super()._step()
        if not getattr(self, "approaching", False):
            return
        if self.n_steps % self._n_steps(protocol.REST_TIME) == 0:
            self.samples.append(self._object_in_tcp())
        if protocol.is_settled(self.samples, SETTLE_HORIZON):
            self._jump()

    def _jump(self) -> None:
        self.approaching = False
        points = world.closest_points(self.client, self.gripper.body, self.object, 0.1)
        gap = min((p.distance for p in points if p.link_a in self.finger_of_link),
                  default=0.0)
        step = self.spec.closing_speed * self.timestep
        jump = max(0, int((gap - GAP) / step)) * step
        for joint in self.gripper.finger_joints:
            position = world.joint_state(self.client, self.gripper.body, joint).position
            pybullet.resetJointState(self.gripper.body, joint, position + jump,
                                     self.spec.closing_speed, physicsClientId=self.client)


class _JumpingAtOnceTrial(_JumpingTrial):
    waits_for_rest = False


def _run(specs, trial_class):
    results = []
    with world.connect() as client:
        for spec in specs:
            attempt = trial_class(client, spec, spec.timestep, None, False)
            results.append((attempt.run(), attempt.n_steps, attempt.pose_after_motion))
    return results


def main() -> None:
    magnet_task = load_task(_REPOSITORY / "tasks/magnet.yaml")
    with Executor(n_jobs=1) as executor:
        magnet = Evaluator(magnet_task, executor).specs(magnet_task.design)
    for name, specs in (("magnet", magnet), ("trapezoid", _stage_one_specs(SMS_TASK, 8))):
        full = _run(specs, trial._Trial)
        for when, trial_class in (("at once", _JumpingAtOnceTrial),
                                  ("once settled", _JumpingTrial)):
            jumped = _run(specs, trial_class)
            shifts = [1e3 * math.dist(a[2][:3], b[2][:3]) for a, b in zip(full, jumped)]
            turns = [math.degrees(rotation_angle_between(a[2], b[2]))
                     for a, b in zip(full, jumped)]
            print(f"{name}, jump {when}: {len(specs)} trials, "
                  f"{np.mean([r[1] for r in full]):.0f} steps a trial, "
                  f"{np.mean([r[1] for r in jumped]):.0f} with the jump; the same status "
                  f"in {sum(a[0] == b[0] for a, b in zip(full, jumped))}; final pose moved "
                  f"by {np.median(shifts):.4f} mm and {np.median(turns):.4f} deg (median), "
                  f"{max(shifts):.4f} mm and {max(turns):.4f} deg (largest)")


if __name__ == "__main__":
    main()
