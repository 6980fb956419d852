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
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np
from _scenes import SMS_TASK, stage_one_specs

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import trial, world
from gripopt.task import load_task

ROOT = Path(__file__).resolve().parents[1]


def bench_scenes(n_trapezoid: int = 8, n_magnet: int = 40) -> dict[str, list]:
    """The bench's two scenes: the magnet's start design (``n_magnet`` perturbed trials a
    variant and the reference) and the trapezoid's stage-1 SMS fingers (``n_trapezoid``
    trials spread over its set)."""
    magnet_task = load_task(ROOT / "tasks" / "magnet.yaml")
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(magnet_task, executor, n_trials=n_magnet)
        magnet = evaluator.specs(magnet_task.design)
    return {"magnet": magnet, "trapezoid": stage_one_specs(ROOT / SMS_TASK, n_trapezoid)}


def measure(scenes: dict[str, list], repeats: int = 3) -> dict[str, list[tuple]]:
    """Per scene, per repeat (the scenes alternating): (wall s, ``stepSimulation`` s,
    steps) per trial of one pass over its specs on the kept server."""
    physics: list[float] = []
    step = world.step

    def timed_step(client: int) -> None:
        start = time.perf_counter()
        step(client)
        physics.append(time.perf_counter() - start)

    rows: dict[str, list[tuple[float, float, float]]] = {name: [] for name in scenes}
    # Every trial steps through world.step: timed there, for these passes only.
    with mock.patch.object(world, "step", timed_step):
        for _ in range(repeats):
            for name, specs in scenes.items():
                physics.clear()
                start = time.perf_counter()
                results = trial.run_trials(specs)
                wall = time.perf_counter() - start
                n = len(specs)
                rows[name].append(
                    (wall / n, sum(physics) / n, float(np.mean([r.n_steps for r in results])))
                )
    return rows


def format_rows(rows: dict[str, list[tuple]], sizes: dict[str, int]) -> str:
    lines = []
    best = {name: min(runs) for name, runs in rows.items()}  # the fastest pass
    for name, (wall, stepping, steps) in best.items():
        lines.append(
            f"{name}: {sizes[name]} trials, {1e3 * wall:.1f} ms a trial "
            f"({steps:.0f} steps), stepSimulation {1e3 * stepping:.1f} ms "
            f"({100 * stepping / wall:.0f} %, {1e6 * stepping / steps:.0f} us a step), "
            f"the rest {1e3 * (wall - stepping):.1f} ms"
        )
    ratios, floors = ratios_of(rows)
    lines.append(
        f"trapezoid/magnet per trial: {np.median(ratios):.2f}x (repeats "
        + ", ".join(f"{r:.2f}x" for r in ratios)
        + ")"
    )
    lines.append(
        "the trapezoid's stepSimulation alone / the magnet's whole trial: "
        f"{np.median(floors):.2f}x (repeats " + ", ".join(f"{r:.2f}x" for r in floors) + ")"
    )
    return "\n".join(lines) + "\n"


def ratios_of(rows: dict[str, list[tuple]]) -> tuple[list[float], list[float]]:
    """Per repeat, the trapezoid's trial over the magnet's, and the trapezoid's
    ``stepSimulation`` alone over the magnet's whole trial."""
    pairs = list(zip(rows["trapezoid"], rows["magnet"]))
    return [t[0] / m[0] for t, m in pairs], [t[1] / m[0] for t, m in pairs]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("n_trapezoid", type=int, nargs="?", default=8)
    parser.add_argument("n_magnet", type=int, nargs="?", default=40)
    parser.add_argument("repeats", type=int, nargs="?", default=3)
    args = parser.parse_args(argv)
    scenes = bench_scenes(args.n_trapezoid, args.n_magnet)
    rows = measure(scenes, args.repeats)
    sys.stdout.write(format_rows(rows, {name: len(specs) for name, specs in scenes.items()}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
