"""What a trial costs on each engine, step by step, on the magnet scene.

Runs the first 8 trials of the cruise-skip test's magnet scene (the paper's slot, d 1 mm,
w 2.4 mm) on pybullet and MuJoCo, with and without cruise skipping, and prints the wall
time and the steps per trial. Then, on one MuJoCo trial held at the end of its close,
times a step against the per-step checks the protocol runs after it (blow-up checks,
slip), which are Python.

    python benchmarks/engine_step_cost.py
"""

import sys
import time
import timeit
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import mujoco

from gripopt.sim import ENGINES, mujoco_trial, run_trials
from tests.test_sim_cruise_skip import _magnet_specs

N_TRIALS = 8
REPEATS = 3


def trial_costs(specs) -> None:
    for engine in ENGINES:
        run_trials(specs[:1], engine)  # imports and first-call costs out of the timing
        for skip in (True, False):
            chunk = [replace(s, skip_cruise=skip) for s in specs]
            seconds = []
            for _ in range(REPEATS):
                start = time.perf_counter()
                results = run_trials(chunk, engine)
                seconds.append((time.perf_counter() - start) / len(chunk))
            steps = sum(r.n_steps for r in results) / len(results)
            mode = "cruise skipped" if skip else "full cruise"
            print(f"{engine:8s} {mode:14s} {min(seconds) * 1e3:6.1f} ms/trial (best of "
                  f"{REPEATS}), {steps:5.0f} steps/trial")


def mujoco_step_costs(spec) -> None:
    attempt = mujoco_trial._Trial(spec, spec.timestep)
    attempt._start_closing()
    for _ in range(200):  # the fingers have closed on the disc: contacts to check
        mujoco.mj_step(attempt.model, attempt.data)
    attempt.pose_after_close = attempt._object_in_tcp()
    number = 2000
    parts = {
        "mj_step": lambda: mujoco.mj_step(attempt.model, attempt.data),
        "blow-up checks": attempt._check,
        "slip check": attempt._has_slipped,
    }
    for name, call in parts.items():
        seconds = min(timeit.repeat(call, number=number, repeat=3)) / number
        print(f"MuJoCo {name:15s} {seconds * 1e6:5.1f} us a step")


if __name__ == "__main__":
    specs, _ = _magnet_specs()
    trial_costs(specs[:N_TRIALS])
    mujoco_step_costs(specs[0])
