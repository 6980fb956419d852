"""A fine-step reference for each engine: do outcomes stop changing as the step shrinks,
and do the two engines converge to each other?

Each bundled scene of the protocol check (``benchmarks/protocol_check.py``: the magnet
at three designs, the trapezoid's four concepts with the motion sequence) is evaluated
on both engines at levels of the timestep, the solver iterations scaled with it
(1 ms and 50 iterations, 0.5 ms and 100, ...). Halving the step also stiffens the rigid
contacts of both engines: MuJoCo's time constant is two steps (``mujoco_world``), and
pybullet's ERP closes the same fraction of a penetration per step. A compliant insert
keeps its own stiffness. Per scene and engine it prints, for every level:

- the per-trial outcome agreement with the finest level (success, misaligned, failure,
  ... trial by trial), and with the other engine at the same level;
- whether its outcome fractions and f agree with the finest level's the way the
  protocol check decides it (Wilson intervals of every outcome fraction; the paired
  bootstrap interval of the difference in f contains 0, or lies within 0.005);
- f, and the mean wall time per trial (the level's cost; the workers share the machine
  with whatever else runs, so compare levels within one run).

A grasp is chaotic (a 0.1 µm nudge moves a final pose by ~0.1 mm), so per-trial
agreement is bounded by that chaos even between two converged runs; the statistical
columns are the ones that say whether a level is converged.

    python benchmarks/converged.py                      # 40 trials a scene, 1 -> 0.125 ms
    python benchmarks/converged.py --trials 20 --steps 1,0.5,0.25 --scenes magnet
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np
from protocol_check import compare, scenes  # the protocol check's scenes and statistics

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.sim import ENGINES
from gripopt.task import load_task

#: Solver iterations at the production step of 1 ms; scaled by 1 ms / step.
BASE_ITERATIONS = 50


def level_overrides(step_ms: float) -> list[str]:
    """Task overrides of one level: the step and the iterations scaled with it."""
    iterations = int(round(BASE_ITERATIONS * 1.0 / step_ms))
    return [f"evaluation.timestep={step_ms!r} ms", f"evaluation.solver_iterations={iterations}"]


def outcomes(evaluation) -> list[str]:
    """The perturbed trials' outcomes, in trial order."""
    return [r.status for r in evaluation.records if not r.is_reference]


def agreement(a: Sequence[str], b: Sequence[str]) -> float:
    """Fraction of trials with the same outcome."""
    return float(np.mean([x == y for x, y in zip(a, b, strict=True)]))


def measure(
    steps_ms: Sequence[float],
    n_trials: int,
    groups: Sequence[str],
    n_jobs: int = 2,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """One row per (scene, engine, level), the finest level last."""
    log = log or (lambda line: None)
    finest = min(steps_ms)
    rows = []
    with Executor(n_jobs=n_jobs) as executor:
        for group, path, overrides, designs_of in scenes(n_trials):
            if group not in groups:
                continue
            evaluated = {}  # (engine, step) -> (evaluator, evaluations by design name)
            for engine in ENGINES:
                for step in steps_ms:
                    task = load_task(
                        path, [*overrides, f"evaluation.engine={engine}", *level_overrides(step)]
                    )
                    evaluator = Evaluator(task, executor)
                    designs = designs_of(task, evaluator)
                    start = time.perf_counter()
                    results = evaluator.evaluate_many(list(designs.values()))
                    log(
                        f"{group}, {engine}, {step:g} ms: {len(designs)} designs, "
                        f"{time.perf_counter() - start:.0f} s"
                    )
                    evaluated[engine, step] = (evaluator, dict(zip(designs, results)))
            for engine in ENGINES:
                other = next(e for e in ENGINES if e != engine)
                reference_evaluator, reference = evaluated[engine, finest]
                for step in steps_ms:
                    evaluator, results = evaluated[engine, step]
                    for seed, (name, evaluation) in enumerate(results.items()):
                        statistics = compare(
                            reference[name], evaluation, reference_evaluator, evaluator, seed
                        )
                        rows.append(
                            {
                                "scene": f"{group}: {name}",
                                "engine": engine,
                                "step_ms": step,
                                "f": evaluation.objective,
                                "with_finest": agreement(
                                    outcomes(evaluation), outcomes(reference[name])
                                ),
                                "with_other_engine": agreement(
                                    outcomes(evaluation), outcomes(evaluated[other, step][1][name])
                                ),
                                "fractions_agree": all(
                                    o["agree"] for o in statistics["outcomes"].values()
                                ),
                                "f_agrees": statistics["f"]["agree"],
                                "f_interval": statistics["f"]["interval"],
                                "trial_ms": statistics["trial_ms_changed"],
                                "n_trials": evaluation.n_trials,
                            }
                        )
    return rows


def markdown_table(rows: Sequence[dict]) -> str:
    """One line per (scene, engine, level)."""
    lines = [
        "| scene | engine | step | f | Δf against the finest, 95 % interval | outcomes "
        "as the finest's, trial by trial | fractions and f agree with the finest | "
        "outcomes as the other engine's | ms per trial |",
        "|---|---|---:|---:|---|---:|---|---:|---:|",
    ]
    for row in rows:
        low, high = row["f_interval"]
        verdict = "yes" if row["fractions_agree"] and row["f_agrees"] else "**no**"
        lines.append(
            f"| {row['scene']} | {row['engine']} | {row['step_ms']:g} ms | {row['f']:.3f} | "
            f"[{low:+.3f}, {high:+.3f}] | {row['with_finest']:.3f} | {verdict} | "
            f"{row['with_other_engine']:.3f} | {row['trial_ms']:.0f} |"
        )
    return "\n".join(lines)


def summary(rows: Sequence[dict]) -> str:
    """Per engine and level: the trial-weighted agreements over all scenes."""
    lines = []
    for engine in ENGINES:
        for step in sorted({r["step_ms"] for r in rows}, reverse=True):
            chosen = [r for r in rows if r["engine"] == engine and r["step_ms"] == step]
            weights = np.array([r["n_trials"] for r in chosen], dtype=float)
            finest = np.average([r["with_finest"] for r in chosen], weights=weights)
            other = np.average([r["with_other_engine"] for r in chosen], weights=weights)
            converged = sum(r["fractions_agree"] and r["f_agrees"] for r in chosen)
            lines.append(
                f"{engine} at {step:g} ms: outcomes as the finest level's {finest:.3f}, "
                f"as the other engine's {other:.3f}; {converged} of {len(chosen)} scenes "
                "agree statistically with the finest"
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--trials", type=int, default=40, help="perturbed trials per scene")
    parser.add_argument(
        "--steps", default="1,0.5,0.25,0.125", help="timesteps in ms, comma-separated"
    )
    parser.add_argument(
        "--scenes",
        default="magnet,trapezoid",
        help="scene groups, comma-separated: magnet, trapezoid",
    )
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    args = parser.parse_args(argv)
    steps = [float(s) for s in args.steps.split(",")]
    rows = measure(
        steps,
        args.trials,
        args.scenes.split(","),
        args.jobs,
        log=lambda line: sys.stderr.write(line + "\n"),
    )
    sys.stdout.write(markdown_table(rows) + "\n\n" + summary(rows) + "\n")


if __name__ == "__main__":
    main()
