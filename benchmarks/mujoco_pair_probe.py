"""A MuJoCo contact setting that passes every static-hold case, and what else it changes.

MuJoCo's friction is a soft constraint: a contact holding a friction force f at rest
creeps at v = R_f f / B (R_f the friction rows' regularisation, B their reference
damping), which is how MuJoCo levels the disc tilted between flat faces
(docs/decisions.md). This probe gives the fingers without an insert explicit finger–part
contact pairs with their own solref, solimp and ``solreffriction`` (the friction rows'
own damping B) and impratio 5 -- the setting a random search over those parameters found
to pass every static-hold case -- and measures, on MuJoCo only:

- every static-hold case of tests/sim/test_static_hold.py (limits 0.05 mm / 0.2 deg for the
  reference poses, 0.1 mm / 0.5 deg otherwise), with the tilted discs' tilt after the
  close (and pybullet's) and their deepest finger contact;
- with ``--crosscheck``, the crosschecks of docs/crosscheck.md (magnet: the concepts and
  both optima; trapezoid: the concepts), in this process (the setting is this
  process's: a worker would build the engine's own models);
- ``--current`` measures the engine's own setting instead, for comparison; with
  ``--no-stick`` too, without its stick state (MuJoCo's soft friction alone, which the
  fitted setting was meant to correct: it runs without the stick state);
- ``NAME=FACTOR`` scales one of the setting's numbers (d0, d1, width, time_constant,
  damping_ratio, friction_damping, impratio), to see how wide the band is.

The engine itself is not changed: the probe rewrites the MJCF that
``gripopt.sim.mujoco_world.model_xml`` builds, in place of the ``model_xml`` through
which ``gripopt.sim.mujoco_trial`` builds a trial's model, for its own trials only (the
engine's settings come back when it is done).

    python benchmarks/mujoco_pair_probe.py
    python benchmarks/mujoco_pair_probe.py width=0.85
    python benchmarks/mujoco_pair_probe.py --crosscheck
    python benchmarks/mujoco_pair_probe.py --current
    python benchmarks/mujoco_pair_probe.py --current --no-stick
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from unittest import mock

# The scenes are the repository's tests' (tests/sim/test_static_hold.py): import them by name.
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np
from scipy.spatial.transform import Rotation

from gripopt.evaluation.parallel import Executor
from gripopt.evidence.crosscheck import crosscheck
from gripopt.sim import mujoco_trial, mujoco_world, run_trial
from gripopt.task import load_task, parse_design_values
from tests.sim.test_static_hold import CASES, CONFIGS, relative_motion, spec_for

ROOT = Path(__file__).resolve().parents[1]

SETTING = {  # found by the random search (2026-12-21)
    "d0": 0.943,
    "d1": 0.9845,
    "width": 1.12e-3,  # solimp of the pairs
    "time_constant": 2.86,
    "damping_ratio": 1.24,  # solref: time constant in steps
    "friction_damping": 1223.0,  # 1/s, solreffriction's direct damping B
    "impratio": 5.0,
}
TILTED = ("disc-flat", "Ry+5deg")
#: The crosschecks: (name, task, designs; None = the concepts alone).
CROSSCHECKS = (
    (
        "magnet",
        ROOT / "tasks/magnet.yaml",
        ("d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg", "d=5mm,w=0mm,alpha1=90deg,alpha2=90deg"),
    ),
    ("trapezoid", ROOT / "tasks/trapezoid_eol.yaml", None),
)


class PairedModel:
    """``model_xml`` with explicit finger–part pairs for fingers without an insert; counts
    the models it rewrote (``rewritten``)."""

    def __init__(self, setting: dict, model_xml=mujoco_trial.model_xml):
        self.setting, self.model_xml, self.rewritten = setting, model_xml, 0

    def __call__(self, spec, timestep):
        xml = self.model_xml(spec, timestep)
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
        s = self.setting
        mu, torsion = float(spec.friction), float(spec.spinning_friction)
        pairs = "".join(
            f'<pair geom1="{f}" geom2="{o}" condim="4" friction="{mu!r} {mu!r} {torsion!r} 0 0" '
            f'solref="{s["time_constant"] * timestep!r} {s["damping_ratio"]!r}" '
            f'solimp="{s["d0"]!r} {s["d1"]!r} {s["width"]!r} 0.5 2" '
            f'solreffriction="0 {-s["friction_damping"]!r}"/>'
            for f in fingers
            for o in parts
        )
        self.rewritten += 1
        return xml.replace("<equality>", f"<contact>{pairs}</contact>\n  <equality>")


@contextmanager
def probed(setting: dict | None, stick: bool = True) -> Iterator[None]:
    """The context of the probe's MuJoCo trials: ``setting``'s pairs and impratio without
    the stick state, or (None) the engine's own setting, with or without the stick state.
    The engine reads these when a trial builds its model; they come back on exit."""
    if setting is None:
        with mock.patch.object(mujoco_trial, "STICK", stick):
            yield
        return
    with (
        mock.patch.multiple(mujoco_trial, STICK=False, model_xml=PairedModel(setting)),
        mock.patch.object(mujoco_world, "IMPRATIO", setting["impratio"]),
    ):
        yield


def static_hold(cases=(*CASES, TILTED)) -> dict:
    """Every case on MuJoCo in the running setting: the cases outside the tests' limits
    and, for the discs tilted 5°, their tilt placed, after the close (and pybullet's),
    their turn and move in lift and hold and their deepest contact."""
    failures, tilted = [], []
    for scene, config in cases:
        spec = spec_for(scene, *CONFIGS[config])
        result = mujoco_trial.run_trial(spec)
        distance, angle = relative_motion(result)
        limit = (0.05e-3, 0.2) if config == "reference" else (0.1e-3, 0.5)
        if result.status != "held" or distance > limit[0] or angle > limit[1]:
            failures.append(f"{scene}/{config}")
        if scene.startswith("disc") and config in ("Ry+5deg", "Rx+5deg"):
            reference = run_trial(spec, "pybullet").pose_after_close
            tilted.append(
                {
                    "case": f"{scene}/{config}",
                    "placed": Rotation.from_quat(spec.object_pose[3:]).magnitude(),
                    "closed": Rotation.from_quat(result.pose_after_close[3:]).magnitude(),
                    "pybullet_closed": Rotation.from_quat(reference[3:]).magnitude(),
                    "turn": angle,
                    "move": distance,
                    "depth": result.max_penetration,
                }
            )
    return {"n_cases": len(cases), "failures": failures, "tilted": tilted}


def format_static_hold(m: dict) -> str:
    lines = [
        f"  {t['case']}: {np.degrees(t['placed']):.2f} deg placed, "
        f"{np.degrees(t['closed']):.2f} deg after the close (pybullet "
        f"{np.degrees(t['pybullet_closed']):.2f} deg), turned {t['turn']:.2f} deg and "
        f"moved {t['move'] * 1e3:.3f} mm during lift and hold; deepest finger contact "
        f"{t['depth'] * 1e3:.2f} mm"
        for t in m["tilted"]
    ]
    lines.append(
        f"{m['n_cases']} static-hold cases, {len(m['failures'])} outside the limits"
        + "".join(f"\n    {failure}" for failure in m["failures"])
    )
    return "\n".join(lines) + "\n"


def crosschecks(runs=CROSSCHECKS, n_trials: int | None = None) -> list[tuple[str, dict]]:
    """Each crosscheck's figures (``gripopt crosscheck --json``'s document), run in this
    process: one worker of the pool would build the engine's own models."""
    documents = []
    for name, task_path, designs in runs:
        task = load_task(task_path)
        chosen = [parse_design_values(text, task) for text in designs or ()]
        with Executor(n_jobs=1) as executor:
            result = crosscheck(task, chosen, executor, n_trials=n_trials, with_concepts=True)
        documents.append((name, result.document()))
    return documents


def format_crosscheck(name: str, figures: dict) -> str:
    n = sum(row["n_trials"] for row in figures["designs"])
    lines = [f"{name}: agreement {figures['total_agreement']:.3f} over {n} trials"]
    for row in figures["designs"]:
        p, r = row["position_difference_m"], row["rotation_difference_rad"]
        design = " ".join(
            f"{k} {v:.4g}" if isinstance(v, float) else str(v) for k, v in row["design"].items()
        )
        lines.append(
            f"  {design}: agreement {row['agreement']:.3f}, final position difference "
            f"{p['median'] * 1e3:.3f} / {p['p95'] * 1e3:.3f} mm, rotation "
            f"{np.degrees(r['median']):.2f} / {np.degrees(r['p95']):.2f} deg "
            "(median / p95)"
        )
    return "\n".join(lines) + "\n"


def _factor(text: str) -> tuple[str, float]:
    name, _, factor = text.partition("=")
    if name not in SETTING or not factor:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected NAME=FACTOR, NAME one of {', '.join(SETTING)}"
        )
    return name, float(factor)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "factors",
        nargs="*",
        type=_factor,
        metavar="NAME=FACTOR",
        help="scale one of the setting's numbers",
    )
    parser.add_argument(
        "--crosscheck", action="store_true", help="also the crosschecks of docs/crosscheck.md"
    )
    parser.add_argument("--current", action="store_true", help="the engine's own setting")
    parser.add_argument(
        "--no-stick", action="store_true", help="with --current: without the stick state"
    )
    args = parser.parse_args(argv)
    setting = dict(SETTING)
    for name, factor in args.factors:
        setting[name] *= factor
    if args.current:
        context = probed(None, stick=not args.no_stick)
        sys.stdout.write(
            "setting: the engine's own"
            + (", without the stick state" if args.no_stick else "")
            + "\n"
        )
    else:
        context = probed(setting)
        sys.stdout.write("setting: " + ", ".join(f"{k} {v:g}" for k, v in setting.items()) + "\n")
    with context:
        sys.stdout.write(format_static_hold(static_hold()))
        if args.crosscheck:
            for name, figures in crosschecks():
                sys.stdout.write(format_crosscheck(name, figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
