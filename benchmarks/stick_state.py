"""MuJoCo's stick state against the alternatives it was chosen over (docs/decisions.md).

For each variant this runs every static-hold case of tests/test_static_hold.py (the
no-couple configurations and the disc tilted 5 deg between flat faces) and the friction
limit's box at 1.03x its closed-form slip force (tests/test_sim.py) on MuJoCo, and
prints the largest motion relative to the fingers between the two measurements, the
flat-face tilt levelled, the steps a stuck part spent with a finger out of contact (the
fingers bounced off it), and the box's slide against the closed form's with the steps,
from the first that both fingers touched it, that a finger was off it:

- the engine's setting;
- the weld damped like the rigid contacts (damping ratio 3 instead of 1);
- the contacts' sliding friction left on while the part is stuck;
- no stick state (MuJoCo's soft friction alone).

    python benchmarks/stick_state.py
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial
from gripopt.sim.protocol import friction_slip
from tests.test_sim import box_spec, slip_force
from tests.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

TILTED = ("disc-flat", "Ry+5deg")
_set_stuck = mujoco_trial._Trial._set_stuck
_step = mujoco_trial._Trial._step


def friction_kept(self, is_stuck: bool) -> None:
    """The stick, with the contacts' friction left as it was."""
    _set_stuck(self, is_stuck)
    self.model.geom_condim[self._finger_geoms] = mujoco_trial.FINGER_CONDIM


def counting_step(self) -> None:
    """Count the steps, from the first that both fingers touch, with a finger off the part:
    all of them and those while the part is stuck."""
    _step(self)
    touching = self._touched_fingers() == {0, 1}
    self.gripped = getattr(self, "gripped", False) or touching
    if not self.gripped:
        return
    self.counts = getattr(self, "counts", np.zeros(4, dtype=int))
    self.counts += (1, not touching, self._stuck, self._stuck and not touching)


def run(spec) -> tuple:
    trial = mujoco_trial._Trial(spec, spec.timestep)
    result = trial.result(trial.run(), 0.0)
    return result, getattr(trial, "counts", np.zeros(4, dtype=int))


def measure(label: str) -> None:
    worst, tilt, counts = (0.0, 0.0), 0.0, np.zeros(4, dtype=int)
    for scene, config in [*CASES, TILTED]:
        result, trial_counts = run(spec_for(scene, *CONFIGS[config]))
        distance, angle = relative_motion(result)
        if (scene, config) == TILTED:
            tilt = angle
        worst = (max(worst[0], distance), max(worst[1], angle))
        counts += trial_counts
    force = 1.03 * slip_force(box_spec(1.0))
    box, box_counts = run(box_spec(force))
    slide = box.pose_after_motion[2] - box.pose_after_close[2]
    print(f"{label}: static hold worst {worst[0] * 1e3:.4f} mm / {worst[1]:.3f} deg, "
          f"flat-face tilt levelled {tilt:.3f} deg; a finger off a stuck part in "
          f"{counts[3]} of {counts[2]} steps; box at 1.03x: {box.status}, slides "
          f"{slide * 1e3:.2f} mm (closed form {friction_slip(box_spec(1.0), force) * 1e3:.2f}"
          f" mm), a finger off it in {box_counts[1]} of the {box_counts[0]} steps after it "
          f"was gripped ({box_counts[3]} of {box_counts[2]} while stuck)")


if __name__ == "__main__":
    mujoco_trial._Trial._step = counting_step
    measure("engine")
    mujoco_trial.STICK_DAMPING_RATIO = 3.0
    measure("weld damping ratio 3")
    mujoco_trial.STICK_DAMPING_RATIO = 1.0
    mujoco_trial._Trial._set_stuck = friction_kept
    measure("sliding friction on while stuck")
    mujoco_trial._Trial._set_stuck = _set_stuck
    mujoco_trial.STICK = False
    measure("no stick state")
