"""MuJoCo's stick state against the alternatives it was chosen over (docs/decisions.md).

For each variant this runs every static-hold case of tests/sim/test_static_hold.py (the
no-couple configurations and the disc tilted 5 deg between flat faces) and the friction
limit's box at 1.03x its closed-form slip force (tests/sim/test_trial.py) on MuJoCo, and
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

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

import numpy as np

# The scenes are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial, mujoco_world
from gripopt.sim.protocol import friction_slip
from tests.sim.test_static_hold import CASES, CONFIGS, relative_motion, spec_for
from tests.sim.test_trial import box_spec, slip_force

TILTED = ("disc-flat", "Ry+5deg")
#: label -> the MuJoCo settings of the variant, by the module that reads them: the
#: world's as a trial builds its model, the trial's as it runs
VARIANTS = {
    "engine": {},
    "weld damping ratio 3": {mujoco_world: {"STICK_DAMPING_RATIO": 3.0}},
    "sliding friction on while stuck": {mujoco_trial: {"STUCK_CONDIM": mujoco_world.FINGER_CONDIM}},
    "no stick state": {mujoco_trial: {"STICK": False}},
}


class Counter:
    """A watcher counting the steps, from the first that both fingers touch the part:
    all of them, those with a finger off it, those while it is stuck and those stuck with
    a finger off (``counts``, in that order). It only reads."""

    def __init__(self):
        self.gripped = False
        self.counts = np.zeros(4, dtype=int)

    def __call__(self, attempt) -> None:
        if attempt.n_steps == attempt.phase_start:  # a phase starts: no step
            return
        touching = attempt.touched_fingers() == {0, 1}
        self.gripped = self.gripped or touching
        if self.gripped:
            stuck = attempt.is_stuck
            self.counts += (1, not touching, stuck, stuck and not touching)


def run(spec) -> tuple:
    """One attempt of ``spec`` on MuJoCo and its step counts (see :class:`Counter`)."""
    counter = Counter()
    return mujoco_trial.simulate(spec, spec.timestep, counter), counter.counts


def measure(settings: dict, cases=(*CASES, TILTED), box_factor: float = 1.03) -> dict:
    """Every case and the box at ``box_factor`` x its slip force, with ``settings`` (a
    variant of :data:`VARIANTS`)."""
    worst, tilt, counts = (0.0, 0.0), 0.0, np.zeros(4, dtype=int)
    with ExitStack() as patches:
        for module, names in settings.items():
            patches.enter_context(mock.patch.multiple(module, **names))
        for scene, config in cases:
            result, trial_counts = run(spec_for(scene, *CONFIGS[config]))
            distance, angle = relative_motion(result)
            if (scene, config) == TILTED:
                tilt = angle
            worst = (max(worst[0], distance), max(worst[1], angle))
            counts += trial_counts
        force = box_factor * slip_force(box_spec(1.0))
        box, box_counts = run(box_spec(force))
    return {
        "worst": worst,
        "tilt": tilt,
        "counts": counts,
        "box": box,
        "box_factor": box_factor,
        "box_counts": box_counts,
        "slide": box.pose_after_motion[2] - box.pose_after_close[2],
        "closed_form": friction_slip(box_spec(1.0), force),
    }


def format_measurement(label: str, m: dict) -> str:
    worst, counts, box_counts = m["worst"], m["counts"], m["box_counts"]
    return (
        f"{label}: static hold worst {worst[0] * 1e3:.4f} mm / {worst[1]:.3f} deg, "
        f"flat-face tilt levelled {m['tilt']:.3f} deg; a finger off a stuck part in "
        f"{counts[3]} of {counts[2]} steps; box at {m['box_factor']:g}x: "
        f"{m['box'].status}, slides "
        f"{m['slide'] * 1e3:.2f} mm (closed form {m['closed_form'] * 1e3:.2f} mm), a "
        f"finger off it in {box_counts[1]} of the {box_counts[0]} steps after it was "
        f"gripped ({box_counts[3]} of {box_counts[2]} while stuck)\n"
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    for label, settings in VARIANTS.items():
        sys.stdout.write(format_measurement(label, measure(settings)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
