"""MuJoCo's contact settings against the static-hold cases, one line per setting.

For each setting (impratio, no-slip iterations, the rigid contacts' solimp: d at zero
penetration, d at the width, the width in m; optionally their solref damping ratio) runs
every static-hold case of ``tests/test_static_hold.py`` -- the no-couple configurations
and the disc tilted 5 deg between flat faces -- on MuJoCo, and prints the flat-face tilt
the lift levels (with that disc's deepest finger contact) and the cases that leave the
tests' limits (0.05 mm / 0.2 deg for the reference poses, 0.1 mm / 0.5 deg for the
others). The engine's stick state is off: it holds a part still whatever these settings
are, and the sweep measures MuJoCo's soft friction alone (docs/decisions.md).

    python benchmarks/mujoco_hold_sweep.py IMPRATIO,NOSLIP,D0,D1,WIDTH[,DAMPING_RATIO] ...
    python benchmarks/mujoco_hold_sweep.py 1,0,0.99,0.999,1e-3 1,3,0.99,0.999,1e-3 \
        3,0,0.99,0.999,1e-3
    python benchmarks/mujoco_hold_sweep.py 1,0,0.99,0.999,1e-3,2 1,0,0.99,0.999,1e-3,1.5
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial
from tests.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

TILTED = ("disc-flat", "Ry+5deg")


def sweep(impratio: float, noslip: int, impedance: tuple[float, float, float],
          damping_ratio: float = mujoco_trial.RIGID_DAMPING_RATIO) -> None:
    # The module's settings are read when a trial builds its model.
    mujoco_trial.STICK = False
    mujoco_trial.IMPRATIO = impratio
    mujoco_trial.NOSLIP_ITERATIONS = noslip
    mujoco_trial.RIGID_IMPEDANCE = (*impedance, 0.5, 2.0)
    mujoco_trial.RIGID_DAMPING_RATIO = damping_ratio
    failures, tilt, depth = [], 0.0, 0.0
    for scene, config in [*CASES, TILTED]:
        result = mujoco_trial.run_trial(spec_for(scene, *CONFIGS[config]))
        distance, angle = relative_motion(result)
        if (scene, config) == TILTED:
            tilt, depth = angle, result.max_penetration
        limit = (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)
        if result.status != "held" or distance > limit[0] or angle > limit[1]:
            failures.append(f"{scene}/{config} {distance * 1e3:.3f} mm {angle:.2f} deg")
    print(f"impratio {impratio:g}, no-slip {noslip}, solimp {impedance}, damping ratio "
          f"{damping_ratio:g}: flat-face tilt levelled by {tilt:.2f} deg (deepest finger "
          f"contact {depth * 1e3:.2f} mm); {len(failures)} cases outside the limits"
          + "".join(f"\n    {failure}" for failure in failures))


if __name__ == "__main__":
    for argument in sys.argv[1:]:
        ratio, iterations, d0, d1, width, *damping = argument.split(",")
        sweep(float(ratio), int(iterations), (float(d0), float(d1), float(width)),
              *map(float, damping))
