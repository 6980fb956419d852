"""MuJoCo's contact settings against the static-hold cases, one line per setting.

For each setting (impratio, no-slip iterations, and the rigid contacts' solimp: d at
zero penetration, d at the width, the width in m) runs every static-hold case of
``tests/test_static_hold.py`` -- the no-couple configurations and the disc tilted 5 deg
between flat faces -- on MuJoCo, and prints the flat-face tilt the lift levels and the
cases that leave the tests' limits (0.05 mm / 0.2 deg for the reference poses, 0.1 mm /
0.5 deg for the others).

    python docs/mujoco_hold_sweep.py IMPRATIO,NOSLIP,D0,D1,WIDTH ...
    python docs/mujoco_hold_sweep.py 1,0,0.99,0.999,1e-3 1,3,0.99,0.999,1e-3 3,0,0.99,0.999,1e-3
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gripopt.sim import mujoco_trial
from tests.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

TILTED = ("disc-flat", "Ry+5deg")


def sweep(impratio: float, noslip: int, impedance: tuple[float, float, float]) -> None:
    # The module's settings are read when a trial builds its model.
    mujoco_trial.IMPRATIO = impratio
    mujoco_trial.NOSLIP_ITERATIONS = noslip
    mujoco_trial.RIGID_IMPEDANCE = (*impedance, 0.5, 2.0)
    failures, tilt = [], 0.0
    for scene, config in [*CASES, TILTED]:
        result = mujoco_trial.run_trial(spec_for(scene, *CONFIGS[config]))
        distance, angle = relative_motion(result)
        if (scene, config) == TILTED:
            tilt = angle
        limit = (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)
        if result.status != "held" or distance > limit[0] or angle > limit[1]:
            failures.append(f"{scene}/{config} {distance * 1e3:.3f} mm {angle:.2f} deg")
    print(f"impratio {impratio:g}, no-slip {noslip}, solimp {impedance}: flat-face tilt "
          f"levelled by {tilt:.2f} deg; {len(failures)} cases outside the limits"
          + "".join(f"\n    {failure}" for failure in failures))


if __name__ == "__main__":
    for argument in sys.argv[1:]:
        ratio, iterations, d0, d1, width = argument.split(",")
        sweep(float(ratio), int(iterations), (float(d0), float(d1), float(width)))
