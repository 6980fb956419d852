"""The close against Coulomb friction: how much of a turn about the closing axis each
engine's close keeps in a groove, beside what friction keeps for the engine's own depth.

For the disc of the static-hold tests turned about the closing axis in the 90 deg groove
and in the magnet's V groove (walls 22.5 deg off the closing axis), on both engines: the
turn after the close, the deepest finger contact, and the least turn Coulomb friction
keeps for a close whose walls sink that deep (tests/test_close.py explains the analysis;
a kept turn below it means friction weaker than Coulomb's). The last column is what
friction keeps for the depth of the contact model's Hertz estimate (a sphere of the
disc's radius on the finger, depth a^2 / R), a real finger's order of magnitude.

    python benchmarks/close_check.py
    python benchmarks/close_check.py impratio=1     # MuJoCo with another impratio
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.evaluation.contact import (
    curvature_radius,
    effective_modulus,
    hertz_patch_radius,
)
from gripopt.sim import mujoco_trial, run_trial
from tests.test_close import (
    GROOVE_90,
    MAGNET_GROOVE,
    MU,
    rigid_levelling_limit,
    turn_after_close,
    turn_after_sink,
)
from tests.test_static_hold import (
    FINGER_MODULUS,
    FINGER_POISSON,
    GRIP_FORCE,
    PART_MODULUS,
    PART_POISSON,
    disc,
    spec_for,
)

GROOVES = (("90 deg groove", "disc-shallow-V", GROOVE_90),
           ("magnet's V groove", "disc-V", MAGNET_GROOVE))
TURNS = (2.5, 5.0)  # deg


def hertz_depth() -> float:
    shape = disc()[0]
    radius = curvature_radius(shape.kind, shape.dimensions, None)
    modulus = effective_modulus(FINGER_MODULUS, FINGER_POISSON, PART_MODULUS, PART_POISSON)
    patch = hertz_patch_radius(GRIP_FORCE, radius, modulus)
    return patch**2 / radius


def main() -> None:
    for argument in sys.argv[1:]:
        name, value = argument.split("=")
        if name != "impratio":
            raise SystemExit(f"unknown argument {argument!r}; expected impratio=VALUE")
        mujoco_trial.IMPRATIO = float(value)
    depth = hertz_depth()
    print(f"MuJoCo impratio {mujoco_trial.IMPRATIO:g}; Hertz depth at {GRIP_FORCE:g} N: "
          f"{depth * 1e3:.3f} mm")
    print("| groove | turn placed | engine | turn after the close | deepest contact | "
          "Coulomb keeps at that depth | at the Hertz depth |")
    print("|---|---|---|---|---|---|---|")
    for label, scene, wall_angle in GROOVES:
        limit = math.degrees(rigid_levelling_limit(wall_angle, MU))
        for degrees in TURNS:
            turn = math.radians(degrees)
            real = math.degrees(turn_after_sink(turn, depth, wall_angle, MU))
            for engine in ("pybullet", "mujoco"):
                result = run_trial(spec_for(scene, (0, 0, 0), (degrees, 0, 0)), engine)
                floor = turn_after_sink(turn, result.max_penetration, wall_angle, MU)
                print(f"| {label} | {degrees:g}° | {engine} ({result.status}) | "
                      f"{math.degrees(turn_after_close(result)):.2f}° | "
                      f"{result.max_penetration * 1e3:.3f} mm | {math.degrees(floor):.2f}° | "
                      f"{real:.2f}° |")
        slide = ("no levelling slide up to 45°" if limit >= 45.0
                 else f"a levelling slide starts above {limit:.2f}°")
        print(f"  ({label}: on rigid walls {slide})")


if __name__ == "__main__":
    main()
