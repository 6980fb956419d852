"""MuJoCo's contact settings against the static-hold cases, one line per setting.

For each setting (impratio, no-slip iterations, the rigid contacts' solimp: d at zero
penetration, d at the width, the width in m; optionally their solref damping ratio) runs
every static-hold case of ``tests/sim/test_static_hold.py`` -- the no-couple configurations
and the disc tilted 5 deg between flat faces -- on MuJoCo, and prints the flat-face tilt
the lift levels (with that disc's deepest finger contact) and the cases that leave the
tests' limits (0.05 mm / 0.2 deg for the reference poses, 0.1 mm / 0.5 deg for the
others). The engine's stick state is off: it holds a part still whatever these settings
are, and the sweep measures MuJoCo's soft friction alone (docs/decisions.md).

    python benchmarks/mujoco_hold_sweep.py IMPRATIO,NOSLIP,D0,D1,WIDTH[,DAMPING_RATIO] ...
    python benchmarks/mujoco_hold_sweep.py 1,0,0.99,0.999,1e-3 1,3,0.99,0.999,1e-3 \\
        3,0,0.99,0.999,1e-3
    python benchmarks/mujoco_hold_sweep.py 1,0,0.99,0.999,1e-3,2 1,0,0.99,0.999,1e-3,1.5
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from unittest import mock

# The scenes are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial, mujoco_world
from tests.sim.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

TILTED = ("disc-flat", "Ry+5deg")


def limits(config: str) -> tuple[float, float]:
    """m and deg a case may move: the tests' limits."""
    return (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)


def sweep(
    impratio: float,
    noslip: int,
    impedance: tuple[float, float, float],
    damping_ratio: float = mujoco_world.RIGID_DAMPING_RATIO,
    cases=(*CASES, TILTED),
) -> dict:
    """Every case of ``cases`` on MuJoCo with this setting and no stick state: the tilted
    disc's levelled tilt (deg) and deepest contact (m), and the cases outside the limits."""
    failures, tilt, depth = [], 0.0, 0.0
    # The engine's settings are read when a trial builds its model: set for these trials.
    with (
        mock.patch.object(mujoco_trial, "STICK", False),
        mock.patch.multiple(
            mujoco_world,
            IMPRATIO=impratio,
            NOSLIP_ITERATIONS=noslip,
            RIGID_IMPEDANCE=(*impedance, 0.5, 2.0),
            RIGID_DAMPING_RATIO=damping_ratio,
        ),
    ):
        for scene, config in cases:
            result = mujoco_trial.run_trial(spec_for(scene, *CONFIGS[config]))
            distance, angle = relative_motion(result)
            if (scene, config) == TILTED:
                tilt, depth = angle, result.max_penetration
            distance_limit, angle_limit = limits(config)
            if result.status != "held" or distance > distance_limit or angle > angle_limit:
                failures.append((scene, config, result.status, distance, angle))
    return {
        "impratio": impratio,
        "noslip": noslip,
        "impedance": impedance,
        "damping_ratio": damping_ratio,
        "tilt": tilt,
        "depth": depth,
        "failures": failures,
    }


def format_sweep(row: dict) -> str:
    return (
        f"impratio {row['impratio']:g}, no-slip {row['noslip']}, solimp {row['impedance']}, "
        f"damping ratio {row['damping_ratio']:g}: flat-face tilt levelled by "
        f"{row['tilt']:.2f} deg (deepest finger contact {row['depth'] * 1e3:.2f} mm); "
        f"{len(row['failures'])} cases outside the limits"
        + "".join(
            f"\n    {scene}/{config} {distance * 1e3:.3f} mm {angle:.2f} deg"
            for scene, config, _, distance, angle in row["failures"]
        )
        + "\n"
    )


def setting(text: str) -> tuple:
    """``IMPRATIO,NOSLIP,D0,D1,WIDTH[,DAMPING_RATIO]`` as :func:`sweep`'s arguments."""
    try:
        ratio, iterations, d0, d1, width, *damping = text.split(",")
        if len(damping) > 1:
            raise ValueError
        return (
            float(ratio),
            int(iterations),
            (float(d0), float(d1), float(width)),
            *map(float, damping),
        )
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected IMPRATIO,NOSLIP,D0,D1,WIDTH[,DAMPING_RATIO]"
        ) from None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "settings", nargs="+", type=setting, metavar="IMPRATIO,NOSLIP,D0,D1,WIDTH[,DAMPING_RATIO]"
    )
    args = parser.parse_args(argv)
    for arguments in args.settings:
        sys.stdout.write(format_sweep(sweep(*arguments)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
