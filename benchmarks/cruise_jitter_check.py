"""Skipping the cruises of a part that jitters in place, against running them whole.

Runs every trial of the trapezoid task in SMS fingers of width B (stage 1's thickness)
twice in this process, on pybullet, with the motion sequence: with the jitter rule
(``cruise.jitters_in_place``) and without it, and prints the mean steps per trial,
the wall time, how many trials changed and the largest change of the final pose
(docs/decisions.md, "Cruise skipping"). ``angle=full`` lets the poses lie within the
whole angle drift budget of their mean instead of half of it. ``trace=N`` instead
follows trial N without the rule through each cruise: how far its pose moves between
samples and how far from the cruise's first sample it gets.

    python benchmarks/cruise_jitter_check.py              # B = 30 mm
    python benchmarks/cruise_jitter_check.py 20 angle=full
    python benchmarks/cruise_jitter_check.py trace=60
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np

from gripopt.common.poses import rotation_angle_between
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import cruise, protocol, trial
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
TRAPEZOID = ROOT / "tasks" / "trapezoid_eol.yaml"
WIDTH = 0.030  # m


def _never(poses, skipped_time, rest_time) -> bool:
    return False


def wide_specs(task, width: float = WIDTH) -> list:
    """The task's trial specs in SMS fingers ``width`` wide (m), stage 1's thickness."""
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        thickness = evaluator.fingers.stage.selection.t
        return evaluator.specs(task.design.with_values({"B": width, "t": thickness}))


def measure(specs, angle_full: bool = False) -> dict:
    """The trials of ``specs`` without the jitter rule and with it (the protocol's rule;
    with ``angle_full`` its angle band the whole drift budget): the results and seconds
    of both runs and how often the rule fired. The protocol's rule is restored after."""
    fired = 0
    rule = protocol.jitters_in_place

    def counted(poses, skipped_time, rest_time):
        nonlocal fired
        does = rule(poses, skipped_time, rest_time)
        fired += does
        return does

    band = cruise.CRUISE_DRIFT_ANGLE if angle_full else cruise.JITTER_ANGLE
    runs = {}
    # The protocol's carry calls its module's functions: a rule swapped there is the one
    # the trials use, for this block only.
    with mock.patch.object(cruise, "JITTER_ANGLE", band):
        for name, swapped in (("without", _never), ("with", counted)):
            with mock.patch.object(protocol, "jitters_in_place", swapped):
                start = time.perf_counter()
                runs[name] = (trial.run_trials(specs), time.perf_counter() - start)
    (full, full_s), (skipped, skipped_s) = runs["without"], runs["with"]
    return {
        "full": full,
        "skipped": skipped,
        "full_s": full_s,
        "skipped_s": skipped_s,
        "fired": fired,
        "angle_band": band,
    }


def format_measurement(m: dict, width: float) -> str:
    full, skipped = m["full"], m["skipped"]
    changed = [(a, b) for a, b in zip(full, skipped) if a.n_steps != b.n_steps]
    lines = [
        f"trapezoid, SMS B = {1e3 * width:.1f} mm, jitter band "
        f"{1e6 * cruise.CRUISE_DRIFT_POSITION:.0f} um and "
        f"{math.degrees(m['angle_band']):.4f} deg: {len(full)} trials, "
        f"{np.mean([r.n_steps for r in full]):.0f} steps a trial without the rule, "
        f"{np.mean([r.n_steps for r in skipped]):.0f} with it ({m['full_s']:.1f} s "
        f"against {m['skipped_s']:.1f} s); the rule fired {m['fired']} times, in "
        f"{len(changed)} trials; the same status in "
        f"{sum(a.status == b.status for a, b in zip(full, skipped))}"
    ]
    if changed:
        shifts = [
            1e3 * math.dist(a.pose_after_motion[:3], b.pose_after_motion[:3]) for a, b in changed
        ]
        turns = [
            math.degrees(rotation_angle_between(a.pose_after_motion, b.pose_after_motion))
            for a, b in changed
        ]
        lines.append(
            f"  final pose changed by at most {max(shifts):.4f} mm and "
            f"{max(turns):.4f} deg (median {np.median(shifts):.4f} mm, "
            f"{np.median(turns):.4f} deg)"
        )
    return "\n".join(lines) + "\n"


def trace(spec) -> tuple[trial.TrialResult, list[list[np.ndarray]]]:
    """The trial of ``spec`` without the jitter rule, and its poses at each cruise's
    samples (one list per cruise), as cruise skipping sampled them."""
    cruises: list[list[np.ndarray]] = []
    settled_cycle = protocol.settled_cycle

    def recorded(poses, skipped_time, rest_time):
        if len(poses) == 1:
            cruises.append([])
        cruises[-1].append(poses[-1])
        return settled_cycle(poses, skipped_time, rest_time)

    with mock.patch.multiple(protocol, settled_cycle=recorded, jitters_in_place=_never):
        (result,) = trial.run_trials([spec])
    return result, cruises


def format_trace(result, cruises) -> str:
    lines = []
    for k, poses in enumerate(cruises):
        steps = [
            (1e6 * math.dist(a[:3], b[:3]), math.degrees(rotation_angle_between(a, b)))
            for a, b in zip(poses[:-1], poses[1:])
        ]
        away = [
            (
                1e6 * math.dist(poses[0][:3], p[:3]),
                math.degrees(rotation_angle_between(poses[0], p)),
            )
            for p in poses
        ]
        if steps:
            shifts, turns = np.array(steps).T
            lines.append(
                f"cruise {k + 1}: {len(poses)} samples; between samples "
                f"{shifts.min():.1f}-{shifts.max():.1f} um and {turns.min():.4f}-"
                f"{turns.max():.4f} deg; at most {max(a for a, _ in away):.1f} um "
                f"and {max(t for _, t in away):.4f} deg from its first sample"
            )
    lines.append(f"{result.status}, {result.n_steps} steps")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "arguments",
        nargs="*",
        metavar="[WIDTH_MM] [angle=full] [trace=N]",
        help="the fingers' width in mm (default 30); angle=full; trace=N",
    )
    args = parser.parse_args(argv)
    width, angle_full, traced = WIDTH, False, None
    for argument in args.arguments:
        if argument == "angle=full":
            angle_full = True
        elif argument.startswith("trace="):
            traced = int(argument.split("=", 1)[1])
        elif "=" not in argument:
            width = 1e-3 * float(argument)
        else:
            parser.error(f"unknown argument {argument!r}")
    specs = wide_specs(load_task(TRAPEZOID), width)
    if traced is not None:
        sys.stdout.write(format_trace(*trace(specs[traced])))
        return 0
    sys.stdout.write(format_measurement(measure(specs, angle_full), width))
    return 0


if __name__ == "__main__":
    sys.exit(main())
