"""Two static-hold cases where MuJoCo turned a clamped disc that friction holds.

The disc turned 5° about the closing axis in the 3 mm 90° groove, and the disc tilted 5°
about the width axis between flat faces (`tests/sim/test_static_hold.py`,
docs/crosscheck.md). For each, on both engines, this prints how far the disc turned
relative to the fingers and the contact points per finger piece at the end of the
trial; on MuJoCo with its stick state (static friction, the engine's setting), without it
(the soft friction alone) and, without it, with its no-slip post-solver
(`noslip_iterations`), which removes the soft constraint's creep in the friction
directions.

    python benchmarks/groove_contacts.py
"""

from __future__ import annotations

import argparse
import collections
import sys
from pathlib import Path
from unittest import mock

# The scenes are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial, mujoco_world, run_trial, world
from tests.sim.test_static_hold import CONFIGS, relative_motion, spec_for

CASES = (("disc-shallow-V", "Rx+5deg"), ("disc-flat", "Ry+5deg"))
#: (label, engine, MuJoCo's stick state on, its no-slip iterations)
RUNS = (
    ("pybullet", "pybullet", True, 0),
    ("mujoco", "mujoco", True, 0),
    ("mujoco without the stick state", "mujoco", False, 0),
    ("mujoco without the stick state, noslip 10", "mujoco", False, 10),
)


def contact_points(attempt, engine: str) -> dict[str, int]:
    """The contact points of the part now, per finger piece (pybullet: the gripper's
    link; MuJoCo: the finger geoms of the contact)."""
    counts: collections.Counter = collections.Counter()
    if engine == "pybullet":
        for contact in world.contacts(attempt.client, attempt.object, attempt.gripper.body):
            counts[f"finger link {contact.link_b}"] += 1
    else:
        model, data = attempt.model, attempt.data
        for contact in data.contact[: data.ncon]:
            names = {model.geom(int(contact.geom1)).name, model.geom(int(contact.geom2)).name}
            pieces = " ".join(sorted(n for n in names if n.startswith(("left", "right"))))
            if pieces:
                counts[pieces] += 1
    return dict(counts)


def run(spec, engine: str, stick: bool = True, noslip: int = 0) -> tuple:
    """The trial on ``engine`` (MuJoCo with or without its stick state, with ``noslip``
    no-slip iterations) and its contact points per finger piece at the end."""
    at_end: dict[str, int] = {}

    def watch(attempt) -> None:
        if attempt.phase == "end":
            at_end.clear()
            at_end.update(contact_points(attempt, engine))

    # The engine's settings are read when a trial builds its model: set for this trial.
    with (
        mock.patch.object(mujoco_trial, "STICK", stick),
        mock.patch.object(mujoco_world, "NOSLIP_ITERATIONS", noslip),
    ):
        result = run_trial(spec, engine, watch=watch)
    return result, at_end


def measure(cases=CASES, runs=RUNS) -> list[dict]:
    """One row per case and run: status, the turn (deg) and the move (m) relative to the
    fingers between the measurements, and the contact points at the end."""
    rows = []
    for scene, config in cases:
        spec = spec_for(scene, *CONFIGS[config])
        for label, engine, stick, noslip in runs:
            result, contacts = run(spec, engine, stick, noslip)
            distance, angle = relative_motion(result)
            rows.append(
                {
                    "case": f"{scene} {config}",
                    "run": label,
                    "status": result.status,
                    "turn": angle,
                    "move": distance,
                    "contacts": contacts,
                }
            )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    for row in measure():
        sys.stdout.write(
            f"{row['case']}, {row['run']}: {row['status']}, turned "
            f"{row['turn']:.3f} deg, moved {1e3 * row['move']:.4f} mm; contact "
            f"points at the end {row['contacts']}\n"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
