"""What a trial costs on each engine, step by step, on the magnet scene.

Runs the first 8 trials of the cruise-skip test's magnet scene (the paper's slot, d 1 mm,
w 2.4 mm) on pybullet and MuJoCo, with and without cruise skipping, and prints the wall
time and the steps per trial. Then, on one MuJoCo trial held by its fingers (at the start
of its carry: the close and the settle done, measurement 1 taken), times a step against
the per-step checks the protocol runs after it (blow-up checks, slip), which are Python.

    python benchmarks/engine_step_cost.py
"""

from __future__ import annotations

import argparse
import sys
import time
import timeit
from dataclasses import replace
from pathlib import Path

import mujoco

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES, run_trial, run_trials
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]
N_TRIALS = 8
REPEATS = 3
N_CALLS = 2000


def magnet_specs(n_trials: int = N_TRIALS) -> list:
    """The cruise-skip test's magnet scene (tests/sim/test_cruise_skip.py): the paper's
    slot, its first ``n_trials`` trials."""
    task = load_task(ROOT / "tasks" / "magnet.yaml", ["finger.d=1 mm", "finger.w=2.4 mm"])
    with Executor(n_jobs=1) as executor:
        return Evaluator(task, executor).specs(task.design)[:n_trials]


def trial_costs(specs, repeats: int = REPEATS) -> list[dict]:
    """Per engine and cruise mode: s a trial (best of ``repeats``) and steps a trial."""
    rows = []
    for engine in ENGINES:
        run_trials(specs[:1], engine)  # imports and first-call costs out of the timing
        for skip in (True, False):
            chunk = [replace(s, skip_cruise=skip) for s in specs]
            seconds = []
            for _ in range(repeats):
                start = time.perf_counter()
                results = run_trials(chunk, engine)
                seconds.append((time.perf_counter() - start) / len(chunk))
            rows.append(
                {
                    "engine": engine,
                    "skip_cruise": skip,
                    "seconds": min(seconds),
                    "steps": sum(r.n_steps for r in results) / len(results),
                }
            )
    return rows


class _StepTimer:
    """A watcher that, once the carry starts, times MuJoCo's step and the protocol's
    per-step checks on the attempt's state. The steps it times move the part on (the
    carriages stand still): what follows is no longer the trial, which is not used."""

    def __init__(self, number: int):
        self.number = number
        self.seconds: dict[str, float] = {}

    def __call__(self, attempt) -> None:
        if self.seconds or attempt.phase != "carry":
            return
        model, data = attempt.model, attempt.data
        parts = {
            "mj_step": lambda: mujoco.mj_step(model, data),
            "blow-up checks": attempt.check,
            "slip check": attempt.has_slipped,
        }
        for name, call in parts.items():
            self.seconds[name] = (
                min(timeit.repeat(call, number=self.number, repeat=3)) / self.number
            )


def mujoco_step_costs(spec, number: int = N_CALLS) -> dict[str, float]:
    """s a call of ``mj_step``, of the blow-up checks and of the slip check (best of 3
    repeats of ``number`` calls), on the MuJoCo trial of ``spec`` at the start of its carry."""
    timer = _StepTimer(number)
    run_trial(spec, "mujoco", watch=timer)
    return timer.seconds


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.parse_args(argv)
    specs = magnet_specs()
    for row in trial_costs(specs):
        mode = "cruise skipped" if row["skip_cruise"] else "full cruise"
        sys.stdout.write(
            f"{row['engine']:8s} {mode:14s} {row['seconds'] * 1e3:6.1f} ms/trial "
            f"(best of {REPEATS}), {row['steps']:5.0f} steps/trial\n"
        )
    for name, seconds in mujoco_step_costs(specs[0]).items():
        sys.stdout.write(f"MuJoCo {name:15s} {seconds * 1e6:5.1f} us a step\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
