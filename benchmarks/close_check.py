"""The close against Coulomb friction: how much of a turn about the closing axis each
engine's close keeps in a groove, beside what friction keeps for the engine's own depth.

For the disc of the static-hold tests turned about the closing axis in the 90 deg groove
and in the magnet's V groove (walls 22.5 deg off the closing axis), on both engines: the
turn after the close, the deepest finger contact, and the least turn Coulomb friction
keeps for a close whose walls sink that deep (tests/sim/test_close.py explains the analysis;
a kept turn below it means friction weaker than Coulomb's). The last column is what
friction keeps for the depth of the contact model's Hertz estimate (a sphere of the
disc's radius on the finger, depth a^2 / R), a real finger's order of magnitude.

    python benchmarks/close_check.py
    python benchmarks/close_check.py impratio=1     # MuJoCo with another impratio
    python benchmarks/close_check.py --nudges        # and each start nudged by 0.1 um

With ``--nudges`` each row of the 90 deg groove is run again from its start moved by
±0.1 µm along x, y and z: a grasp is chaotic, so whether a close keeps what Coulomb
keeps is a property of the engine only where it holds from every nudged start as well.
"""

from __future__ import annotations

import argparse
import math
import sys
from dataclasses import replace
from pathlib import Path
from unittest import mock

import numpy as np

# The scenes are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.evaluation.contact import (
    curvature_radius,
    effective_modulus,
    hertz_patch_radius,
)
from gripopt.sim import ENGINES, mujoco_world, run_trial
from tests.sim.test_close import (
    GROOVE_90,
    MAGNET_GROOVE,
    MU,
    rigid_levelling_limit,
    turn_after_close,
    turn_after_sink,
)
from tests.sim.test_static_hold import (
    FINGER_MODULUS,
    FINGER_POISSON,
    GRIP_FORCE,
    PART_MODULUS,
    PART_POISSON,
    disc,
    spec_for,
)

GROOVES = (
    ("90 deg groove", "disc-shallow-V", GROOVE_90),
    ("magnet's V groove", "disc-V", MAGNET_GROOVE),
)
TURNS = (2.5, 5.0)  # deg
NUDGE = 1.0e-7  # m, the nudges of the start position (--nudges)


def hertz_depth() -> float:
    """m, the depth a^2 / R of the contact model's Hertz patch on the disc's rim."""
    shape = disc()[0]
    radius = curvature_radius(shape.kind, shape.dimensions, None)
    modulus = effective_modulus(FINGER_MODULUS, FINGER_POISSON, PART_MODULUS, PART_POISSON)
    patch = hertz_patch_radius(GRIP_FORCE, radius, modulus)
    return patch**2 / radius


def measure(
    impratio: float | None = None, grooves=GROOVES, turns=TURNS, engines=ENGINES
) -> list[dict]:
    """One row per groove, turn placed and engine: the trial's status, the turn after the
    close, its deepest contact and what Coulomb friction keeps at that depth and at the
    Hertz depth (rad, m). ``impratio`` replaces MuJoCo's for these trials only."""
    depth = hertz_depth()
    rows = []
    impratio = mujoco_world.IMPRATIO if impratio is None else float(impratio)
    with mock.patch.object(mujoco_world, "IMPRATIO", impratio):  # read as a model is built
        for label, scene, wall_angle in grooves:
            for degrees in turns:
                turn = math.radians(degrees)
                for engine in engines:
                    result = run_trial(spec_for(scene, (0, 0, 0), (degrees, 0, 0)), engine)
                    rows.append(
                        {
                            "groove": label,
                            "wall_angle": wall_angle,
                            "placed": turn,
                            "engine": engine,
                            "status": result.status,
                            "after_close": turn_after_close(result),
                            "depth": result.max_penetration,
                            "coulomb": turn_after_sink(
                                turn, result.max_penetration, wall_angle, MU
                            ),
                            "hertz": turn_after_sink(turn, depth, wall_angle, MU),
                        }
                    )
    return rows


def nudged(scene: str, degrees: float, wall_angle: float, engine: str) -> list[dict]:
    """The close of one row from its start and from the start moved by ±:data:`NUDGE`
    along x, y and z (7 starts): per start the turn after the close and what Coulomb
    friction keeps for that trial's depth (rad)."""
    spec = spec_for(scene, (0, 0, 0), (degrees, 0, 0))
    offsets = [np.zeros(3)] + [
        sign * NUDGE * np.eye(3)[axis] for axis in range(3) for sign in (1.0, -1.0)
    ]
    starts = []
    for offset in offsets:
        pose = np.array(spec.object_pose, dtype=float)
        pose[:3] += offset
        result = run_trial(replace(spec, object_pose=pose), engine)
        coulomb = turn_after_sink(math.radians(degrees), result.max_penetration, wall_angle, MU)
        starts.append(
            {
                "offset": offset.tolist(),
                "status": result.status,
                "after_close": turn_after_close(result),
                "coulomb": coulomb,
            }
        )
    return starts


def format_nudges(rows: list[dict]) -> str:
    """Per row, how many of its 7 starts keep at least what Coulomb keeps."""
    lines = [
        "| groove | turn placed | engine | starts keeping Coulomb's turn | turn after the "
        "close, least – most | Coulomb keeps, least – most |",
        "|---|---|---|---:|---|---|",
    ]
    for row in rows:
        starts = row["nudged"]
        kept = sum(s["coulomb"] <= s["after_close"] for s in starts)
        turns = [math.degrees(s["after_close"]) for s in starts]
        bounds = [math.degrees(s["coulomb"]) for s in starts]
        lines.append(
            f"| {row['groove']} | {math.degrees(row['placed']):g}° | {row['engine']} | "
            f"{kept} of {len(starts)} | {min(turns):.2f}–{max(turns):.2f}° | "
            f"{min(bounds):.2f}–{max(bounds):.2f}° |"
        )
    return "\n".join(lines) + "\n"


def format_table(rows: list[dict], impratio: float) -> str:
    lines = [
        f"MuJoCo impratio {impratio:g}; Hertz depth at {GRIP_FORCE:g} N: "
        f"{hertz_depth() * 1e3:.3f} mm",
        "| groove | turn placed | engine | turn after the close | deepest contact | "
        "Coulomb keeps at that depth | at the Hertz depth |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, row in enumerate(rows):
        lines.append(
            f"| {row['groove']} | {math.degrees(row['placed']):g}° | {row['engine']} "
            f"({row['status']}) | {math.degrees(row['after_close']):.2f}° | "
            f"{row['depth'] * 1e3:.3f} mm | {math.degrees(row['coulomb']):.2f}° | "
            f"{math.degrees(row['hertz']):.2f}° |"
        )
        if i + 1 == len(rows) or rows[i + 1]["groove"] != row["groove"]:
            limit = math.degrees(rigid_levelling_limit(row["wall_angle"], MU))
            slide = (
                "no levelling slide up to 45°"
                if limit >= 45.0
                else f"a levelling slide starts above {limit:.2f}°"
            )
            lines.append(f"  ({row['groove']}: on rigid walls {slide})")
    return "\n".join(lines) + "\n"


def _setting(text: str) -> float:
    name, _, value = text.partition("=")
    if name != "impratio" or not value:
        raise argparse.ArgumentTypeError(f"unknown argument {text!r}; expected impratio=VALUE")
    return float(value)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "impratio",
        nargs="?",
        type=_setting,
        metavar="impratio=VALUE",
        help=f"MuJoCo's impratio for these trials (default {mujoco_world.IMPRATIO:g})",
    )
    parser.add_argument(
        "--nudges",
        action="store_true",
        help="also run the 90 deg groove's rows from starts nudged by 0.1 um along x, y, z",
    )
    args = parser.parse_args(argv)
    rows = measure(args.impratio)
    impratio = mujoco_world.IMPRATIO if args.impratio is None else args.impratio
    sys.stdout.write(format_table(rows, impratio))
    if args.nudges:
        # The 90 deg groove, where friction keeps part of the turn (the tests hold the close
        # to Coulomb's floor there); in the magnet's groove friction levels the disc.
        label, scene, angle = GROOVES[0]
        in_groove = [row for row in rows if row["groove"] == label]
        with mock.patch.object(mujoco_world, "IMPRATIO", impratio):
            for row in in_groove:
                row["nudged"] = nudged(scene, math.degrees(row["placed"]), angle, row["engine"])
        sys.stdout.write("\n" + format_nudges(in_groove))
    return 0


if __name__ == "__main__":
    sys.exit(main())
