"""How far the trapezoid/magnet trial ratio can fall without changing the physics.

Times the trials `gripopt bench` compares (the magnet's start design, lift only; the
trapezoid's stage-1 SMS fingers with the motion sequence, trials spread over every
variant) in this process, on pybullet, alternating the two scenes, and splits each
trial's wall time into pybullet's ``stepSimulation`` (the physics) and everything else
(world build, per-step checks, skipping rules, results). It prints the ratio as the
bench measures it and the ratio the trapezoid would reach if everything but its physics
cost nothing while the magnet trial stayed as it is (docs/performance.md, "What limits
the ratio").

    python benchmarks/ratio_floor.py            # 8 trapezoid and 40 magnet trials, 3 repeats
    python benchmarks/ratio_floor.py 8 40 5
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.bench import _REPOSITORY, _stage_one_specs
from gripopt.sim import trial, world
from gripopt.task import load_task


def _timed_scene(specs, physics: list[float]) -> tuple[float, float, float]:
    """(wall s, stepSimulation s, steps) per trial of one pass over ``specs``."""
    physics.clear()
    start = time.perf_counter()
    results = trial.run_trials(specs)
    wall = time.perf_counter() - start
    n = len(specs)
    return wall / n, sum(physics) / n, float(np.mean([r.n_steps for r in results]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n_trapezoid", type=int, nargs="?", default=8)
    parser.add_argument("n_magnet", type=int, nargs="?", default=40)
    parser.add_argument("repeats", type=int, nargs="?", default=3)
    args = parser.parse_args()
    magnet_task = load_task(_REPOSITORY / "tasks" / "magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(magnet_task, executor, n_trials=args.n_magnet)
        scenes = {"magnet": evaluator.specs(magnet_task.design)}
    scenes["trapezoid"] = _stage_one_specs("tasks/trapezoid_eol.yaml", args.n_trapezoid)

    physics: list[float] = []
    step = world.step

    def timed_step(client: int) -> None:
        start = time.perf_counter()
        step(client)
        physics.append(time.perf_counter() - start)

    world.step = timed_step
    rows: dict[str, list[tuple[float, float, float]]] = {name: [] for name in scenes}
    for _ in range(args.repeats):
        for name, specs in scenes.items():
            rows[name].append(_timed_scene(specs, physics))
    world.step = step

    best = {name: min(runs) for name, runs in rows.items()}  # the fastest pass
    for name, (wall, stepping, steps) in best.items():
        print(f"{name}: {len(scenes[name])} trials, {1e3 * wall:.1f} ms a trial "
              f"({steps:.0f} steps), stepSimulation {1e3 * stepping:.1f} ms "
              f"({100 * stepping / wall:.0f} %, {1e6 * stepping / steps:.0f} us a step), "
              f"the rest {1e3 * (wall - stepping):.1f} ms")
    ratios = [t[0] / m[0] for t, m in zip(rows["trapezoid"], rows["magnet"])]
    floors = [t[1] / m[0] for t, m in zip(rows["trapezoid"], rows["magnet"])]
    print(f"trapezoid/magnet per trial: {np.median(ratios):.2f}x (repeats "
          + ", ".join(f"{r:.2f}x" for r in ratios) + ")")
    print(f"the trapezoid's stepSimulation alone / the magnet's whole trial: "
          f"{np.median(floors):.2f}x (repeats " + ", ".join(f"{r:.2f}x" for r in floors) + ")")


if __name__ == "__main__":
    main()
