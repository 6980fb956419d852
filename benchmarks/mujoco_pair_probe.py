"""A MuJoCo contact setting that passes every static-hold case, and what else it changes.

MuJoCo's friction is a soft constraint: a contact holding a friction force f at rest
creeps at v = R_f f / B (R_f the friction rows' regularisation, B their reference
damping), which is how MuJoCo levels the disc tilted between flat faces
(docs/decisions.md). This probe gives the fingers without an insert explicit finger–part
contact pairs with their own solref, solimp and ``solreffriction`` (the friction rows'
own damping B) and impratio 5 -- the setting a random search over those parameters found
to pass every static-hold case -- and measures, on MuJoCo only:

- every static-hold case of tests/test_static_hold.py (limits 0.05 mm / 0.2 deg for the
  reference poses, 0.1 mm / 0.5 deg otherwise), with the tilted discs' tilt after the
  close (and pybullet's) and their deepest finger contact;
- with ``--crosscheck``, the crosschecks of docs/crosscheck.md (magnet: the concepts and
  both optima; trapezoid: the concepts), in this process (one worker);
- ``--current`` measures the engine's own setting instead, for comparison; with
  ``--no-stick`` too, without its stick state (MuJoCo's soft friction alone, which the
  fitted setting was meant to correct: it runs without the stick state);
- ``NAME=FACTOR`` scales one of the setting's numbers (d0, d1, width, time_constant,
  damping_ratio, friction_damping, impratio), to see how wide the band is.

The engine itself is not changed: the probe rewrites the MJCF that
``gripopt.sim.mujoco_trial.model_xml`` builds.

    python benchmarks/mujoco_pair_probe.py
    python benchmarks/mujoco_pair_probe.py width=0.85
    python benchmarks/mujoco_pair_probe.py --crosscheck
    python benchmarks/mujoco_pair_probe.py --current
    python benchmarks/mujoco_pair_probe.py --current --no-stick
"""

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from scipy.spatial.transform import Rotation

from gripopt.jobs.crosscheck import crosscheck
from gripopt.sim import mujoco_trial
from gripopt.sim import trial as pybullet_trial
from tests.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

ROOT = Path(__file__).resolve().parents[1]
SETTING = {  # found by the random search (2026-12-21)
    "d0": 0.943, "d1": 0.9845, "width": 1.12e-3,  # solimp of the pairs
    "time_constant": 2.86, "damping_ratio": 1.24,  # solref: time constant in steps
    "friction_damping": 1223.0,  # 1/s, solreffriction's direct damping B
    "impratio": 5.0,
}
TILTED = ("disc-flat", "Ry+5deg")
_model_xml = mujoco_trial.model_xml


def paired_model_xml(setting: dict):
    """``model_xml`` with explicit finger–part pairs for fingers without an insert."""

    def model_xml(spec, timestep):
        xml = _model_xml(spec, timestep)
        if spec.insert_stiffness is not None:
            return xml
        # Name the part's primitive geom; stop the automatic finger-part collision (the
        # fingers keep colliding with the support, whose conaffinity has bit 2).
        xml = re.sub(r'<geom type="(box|cylinder|sphere)"', r'<geom name="object_0" type="\1"', xml)
        automatic = 'contype="2" conaffinity="1"'
        fingers = re.findall(r'<geom name="((?:left|right)_\d+)"', xml)
        parts = re.findall(r'<geom name="(object_\d+)"', xml)
        if xml.count(automatic) != len(fingers) or not parts or "<equality>" not in xml:
            raise RuntimeError("model_xml no longer builds the MJCF this probe rewrites")
        xml = xml.replace(automatic, 'contype="2" conaffinity="0"')
        s = setting
        mu, torsion = float(spec.friction), float(spec.spinning_friction)
        pairs = "".join(
            f'<pair geom1="{f}" geom2="{o}" condim="4" friction="{mu!r} {mu!r} {torsion!r} 0 0" '
            f'solref="{s["time_constant"] * timestep!r} {s["damping_ratio"]!r}" '
            f'solimp="{s["d0"]!r} {s["d1"]!r} {s["width"]!r} 0.5 2" '
            f'solreffriction="0 {-s["friction_damping"]!r}"/>'
            for f in fingers for o in parts)
        return xml.replace("<equality>", f"<contact>{pairs}</contact>\n  <equality>")

    return model_xml


def static_hold() -> None:
    failures = []
    for scene, config in [*CASES, TILTED]:
        spec = spec_for(scene, *CONFIGS[config])
        result = mujoco_trial.run_trial(spec)
        distance, angle = relative_motion(result)
        limit = (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)
        if result.status != "held" or distance > limit[0] or angle > limit[1]:
            failures.append(f"{scene}/{config}")
        if scene.startswith("disc") and config in ("Ry+5deg", "Rx+5deg"):
            placed = Rotation.from_quat(spec.object_pose[3:]).magnitude()
            closed = Rotation.from_quat(result.pose_after_close[3:]).magnitude()
            reference = pybullet_trial.run_trial(spec).pose_after_close
            kept = Rotation.from_quat(reference[3:]).magnitude()
            print(f"  {scene}/{config}: {np.degrees(placed):.2f} deg placed, "
                  f"{np.degrees(closed):.2f} deg after the close (pybullet "
                  f"{np.degrees(kept):.2f} deg), turned "
                  f"{angle:.2f} deg and moved {distance * 1e3:.3f} mm during lift and hold; "
                  f"deepest finger contact {result.max_penetration * 1e3:.2f} mm")
    print(f"{len(CASES) + 1} static-hold cases, {len(failures)} outside the limits"
          + "".join(f"\n    {failure}" for failure in failures))


def crosschecks() -> None:
    runs = [
        ("magnet", ROOT / "tasks/magnet.yaml",
         ["d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg", "d=5mm,w=0mm,alpha1=90deg,alpha2=90deg"]),
        ("trapezoid", ROOT / "tasks/trapezoid_eol.yaml", None),
    ]
    for name, task, designs in runs:
        result = crosscheck(task, designs, concepts=True, jobs=1)
        figures = result.document()
        n = sum(row["n_trials"] for row in figures["designs"])
        print(f"{name}: agreement {figures['total_agreement']:.3f} over {n} trials")
        for row in figures["designs"]:
            p, r = row["position_difference_m"], row["rotation_difference_rad"]
            design = " ".join(f"{k} {v:.4g}" if isinstance(v, float) else str(v)
                              for k, v in row["design"].items())
            print(f"  {design}: agreement {row['agreement']:.3f}, final position difference "
                  f"{p['median'] * 1e3:.3f} / {p['p95'] * 1e3:.3f} mm, rotation "
                  f"{np.degrees(r['median']):.2f} / {np.degrees(r['p95']):.2f} deg "
                  "(median / p95)")


if __name__ == "__main__":
    setting = dict(SETTING)
    for argument in sys.argv[1:]:
        if "=" in argument:
            name, factor = argument.split("=")
            setting[name] *= float(factor)
    if "--current" in sys.argv:
        mujoco_trial.STICK = "--no-stick" not in sys.argv
        print("setting: the engine's own" + ("" if mujoco_trial.STICK else
                                              ", without the stick state"))
    else:
        mujoco_trial.STICK = False
        mujoco_trial.IMPRATIO = setting["impratio"]
        mujoco_trial.model_xml = paired_model_xml(setting)
        print("setting: " + ", ".join(f"{k} {v:g}" for k, v in setting.items()))
    static_hold()
    if "--crosscheck" in sys.argv:
        crosschecks()
