"""Two static-hold cases where MuJoCo turned a clamped disc that friction holds.

The disc turned 5° about the closing axis in the 3 mm 90° groove, and the disc tilted 5°
about the width axis between flat faces (`tests/test_static_hold.py`,
docs/crosscheck.md). For each, on both engines, this prints how far the disc turned
relative to the fingers and the contact points per finger piece at the end of the
trial; on MuJoCo with its stick state (static friction, the engine's setting), without it
(the soft friction alone) and, without it, with its no-slip post-solver
(`noslip_iterations`), which removes the soft constraint's creep in the friction
directions.

    python benchmarks/groove_contacts.py
"""

from __future__ import annotations

import collections
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial, trial
from tests.test_static_hold import CONFIGS, relative_motion, spec_for

CASES = (("disc-shallow-V", "Rx+5deg"), ("disc-flat", "Ry+5deg"))


def _count_contacts(engine, record: list) -> None:
    """After each step, record the contact points per (finger piece) of the part."""
    step = engine._Trial._step

    def counted_step(self):
        step(self)
        counts = collections.Counter()
        if engine is trial:
            for contact in trial.world.contacts(self.client, self.object, self.gripper.body):
                counts[f"finger link {contact.link_b}"] += 1
        else:
            model, data = self.model, self.data
            for contact in data.contact[: data.ncon]:
                names = {model.geom(int(contact.geom1)).name, model.geom(int(contact.geom2)).name}
                counts[" ".join(sorted(n for n in names if n.startswith(("left", "right"))))] += 1
        record[:] = [dict(counts)]

    engine._Trial._step = counted_step


def main() -> None:
    runs = [("pybullet", trial, True, 0), ("mujoco", mujoco_trial, True, 0),
            ("mujoco without the stick state", mujoco_trial, False, 0),
            ("mujoco without the stick state, noslip 10", mujoco_trial, False, 10)]
    for scene, config in CASES:
        spec = spec_for(scene, *CONFIGS[config])
        for label, engine, stick, noslip in runs:
            record: list = [{}]
            original_step = engine._Trial._step
            _count_contacts(engine, record)
            mujoco_trial.STICK, mujoco_trial.NOSLIP_ITERATIONS = stick, noslip
            try:
                result = engine.run_trial(spec)
            finally:
                engine._Trial._step = original_step
                mujoco_trial.STICK, mujoco_trial.NOSLIP_ITERATIONS = True, 0
            distance, angle = relative_motion(result)
            contacts = {k: v for k, v in record[0].items() if k}
            print(f"{scene} {config}, {label}: {result.status}, turned {angle:.3f} deg, moved "
                  f"{1e3 * distance:.4f} mm; contact points at the end {contacts}")


if __name__ == "__main__":
    main()
