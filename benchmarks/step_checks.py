"""What pybullet's per-step reads cost: keyword against positional arguments, per call.

After every step a trial reads the part's pose and velocity and its contact points with
the fingers (the blow-up and penetration checks), and during the carry the TCP's pose
(the slip check). This script runs one magnet trial in the middle of its first slice
(d = 5 mm: a groove, five contacts) and, in its final state, times each read with
keyword arguments (``physicsClientId=...``) and with positional ones, and the trial's
whole per-step checks as they run (best of 3 repeats of 20,000 calls each), through
the trial's watcher. Run with the code of another commit on ``PYTHONPATH`` (one whose
trials take a ``watch``) it times that code's checks.

    python benchmarks/step_checks.py
"""

from __future__ import annotations

import argparse
import sys
import timeit
from pathlib import Path

import pybullet

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import bodies, trial, world
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
N_CALLS = 20_000


def _microseconds(function, n_calls: int) -> float:
    return 1e6 * min(timeit.repeat(function, number=n_calls, repeat=3)) / n_calls


def _reads(c: int, part: int, gripper: int) -> dict:
    """Each per-step read, with keyword arguments and with positional ones."""
    return {
        "part pose": (
            lambda: pybullet.getBasePositionAndOrientation(part, physicsClientId=c),
            lambda: pybullet.getBasePositionAndOrientation(part, c),
        ),
        "part velocity": (
            lambda: pybullet.getBaseVelocity(part, physicsClientId=c),
            lambda: pybullet.getBaseVelocity(part, c),
        ),
        "contact points": (
            lambda: pybullet.getContactPoints(bodyA=part, bodyB=gripper, physicsClientId=c),
            lambda: pybullet.getContactPoints(part, gripper, -2, -2, c),
        ),
        "TCP pose": (
            lambda: pybullet.getLinkState(
                gripper, bodies.TCP_LINK, computeForwardKinematics=1, physicsClientId=c
            ),
            lambda: pybullet.getLinkState(gripper, bodies.TCP_LINK, 0, 1, c),
        ),
    }


def measure(spec, n_calls: int = N_CALLS) -> dict:
    """The trial of ``spec`` and, in its final state, µs a call of each read (keyword,
    positional), of the checks after a step and of the slip check."""
    timed: dict = {}

    def watch(attempt) -> None:  # times in the final state; changes nothing
        if attempt.phase != "end":
            return
        c, part, gripper = attempt.client, attempt.object, attempt.gripper.body
        timed["contact_points"] = len(pybullet.getContactPoints(part, gripper, -2, -2, c))
        timed["reads"] = {
            name: (_microseconds(keyword, n_calls), _microseconds(positional, n_calls))
            for name, (keyword, positional) in _reads(c, part, gripper).items()
        }
        timed["checks"] = _microseconds(attempt.check, n_calls)
        timed["slip_check"] = _microseconds(attempt.has_slipped, n_calls)

    result = trial.simulate(spec, spec.timestep, client=world.kept_client(), watch=watch)
    return {"status": result.status, "n_steps": result.n_steps, **timed}


def slice_middle_spec():
    """The magnet's first trial at d = 5 mm."""
    task = load_task(ROOT / "tasks" / "magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        return evaluator.specs(task.design.with_values({"d": 5e-3}))[0]


def format_measurement(m: dict) -> str:
    lines = [
        f"{m['status']}, {m['n_steps']} steps, {m['contact_points']} contact points at "
        "the end; microseconds a call, keyword / positional arguments:"
    ]
    lines += [
        f"  {name}: {keyword:.2f} / {positional:.2f}"
        for name, (keyword, positional) in m["reads"].items()
    ]
    lines.append(
        f"  the checks after a step: {m['checks']:.2f}; the slip check: {m['slip_check']:.2f}"
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    sys.stdout.write(format_measurement(measure(slice_middle_spec())))
    return 0


if __name__ == "__main__":
    sys.exit(main())
