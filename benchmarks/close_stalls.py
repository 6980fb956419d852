"""Does the close end with the fingers at rest? Per finger concept and engine.

The close of a trial ends when the fingers stall (docs/concepts.md); a close that runs to
its time limit means the fingers never came to rest on the part. For flat, nominal_cut and
sms fingers (at stage 1's (B*, t*)) this runs the task's trial set on both
engines in this process and counts, per outcome, the trials whose close ran to the
limit, with the median close time and, for a close that ran out, the fingers' mean speed
over its last 0.3 s (docs/crosscheck.md).

    python benchmarks/close_stalls.py tasks/trapezoid_eol.yaml
"""

from __future__ import annotations

import argparse
import collections
import statistics

import numpy as np

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import mujoco_trial, trial
from gripopt.sim.protocol import close_time
from gripopt.task import Design, load_task

CONCEPTS = ("flat", "nominal_cut", "sms")  # the cutout behaves as flat fingers here
TAIL = 0.3  # s, the end of the close over which the finger speed is averaged


def _finger_speed(engine, state) -> float:
    if engine is trial:
        body, joint = state.gripper.body, state.gripper.finger_joints[0]
        return abs(trial.world.joint_state(state.client, body, joint).velocity)
    return abs(float(state.data.qvel[state.finger_dof]))


def _clock(engine, state) -> float:
    """s of simulated time of a trial's attempt."""
    return state.n_steps * state.timestep if engine is trial else float(state.data.time)


def _instrument(engine, closes: list) -> None:
    """Record (close duration, timestep, finger speeds during the close) of every attempt."""
    close, step = engine._Trial._close, engine._Trial._step

    def timed_close(self):
        self.close_speeds, start = [], _clock(engine, self)
        close(self)
        closes.append((_clock(engine, self) - start, self.timestep, self.close_speeds))
        self.close_speeds = None

    def recorded_step(self):
        step(self)
        if getattr(self, "close_speeds", None) is not None:
            self.close_speeds.append(_finger_speed(engine, self))

    engine._Trial._close, engine._Trial._step = timed_close, recorded_step


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("task")
    args = parser.parse_args()
    task = load_task(args.task)
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage1_design(task.design)
        specs = {family: evaluator.specs(Design(family, B=selection.B, t=selection.t))
                 for family in CONCEPTS}
    for name, engine in (("pybullet", trial), ("mujoco", mujoco_trial)):
        closes: list = []
        _instrument(engine, closes)
        for family, family_specs in specs.items():
            limit = close_time(family_specs[0])
            counts, durations, tail_speeds = collections.Counter(), [], []
            for spec in family_specs:
                result = engine.run_trial(spec)
                duration, timestep, speeds = closes[-1]  # the attempt that counted
                ran_out = duration >= limit - 2 * timestep
                counts[(result.status, "ran to the limit" if ran_out else "stalled")] += 1
                durations.append(duration)
                if ran_out:
                    n_tail = max(1, int(round(TAIL / timestep)))
                    tail_speeds.append(float(np.mean(speeds[-n_tail:])))
            chatter = (f"; the fingers of those that ran to it moved at a median "
                       f"{1e3 * statistics.median(tail_speeds):.1f} mm/s over its last {TAIL} s"
                       if tail_speeds else "")
            print(f"{name} {family}: {dict(counts)}; close median "
                  f"{statistics.median(durations):.3f} s (limit {limit:.2f} s){chatter}")


if __name__ == "__main__":
    main()
