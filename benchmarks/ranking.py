"""Objective and indices of three magnet designs under three seeds (docs/quality.md).

Evaluates the flat fingers, the paper's optimum and the deep V groove on the magnet
task's trial sets of seeds 1, 2 and 3, as ``gripopt evaluate tasks/magnet.yaml --seed S
--design ...`` does, and prints a row per seed and design, then the totals of
docs/quality.md: whether the ranking deep V > paper > flat holds on every seed, the
smallest gap in f between neighbours of the ranking on any seed, and the largest
seed-to-seed spread of one design.

    python benchmarks/ranking.py
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.fingers import FingerBuilder
from gripopt.evaluation.parallel import Executor
from gripopt.task import load_task, parse_design_values

ROOT = Path(__file__).resolve().parents[1]
MAGNET = ROOT / "tasks" / "magnet.yaml"
SEEDS = (1, 2, 3)
#: name -> ``--design``, in the order of the ranking (best first)
DESIGNS = {
    "deepV": "d=5mm,w=0mm,alpha1=90deg,alpha2=90deg",
    "paper": "d=1mm,w=2.4mm,alpha1=90deg,alpha2=110deg",
    "flat": "d=0mm,w=0mm",
}
ROWS = ("flat", "paper", "deepV")  # the order the table lists them in


def measure(
    task_path=MAGNET, seeds=SEEDS, designs=DESIGNS, n_trials: int | None = None, jobs: int = 2
) -> list[dict]:
    """One row per seed and design: f, the indices, successes and perturbed trials."""
    task = load_task(task_path)
    builder = FingerBuilder.of(task)
    rows = []
    with Executor(n_jobs=jobs) as executor:
        for seed in seeds:
            evaluator = Evaluator(task, executor, n_trials=n_trials, seed=seed, fingers=builder)
            for name in [n for n in ROWS if n in designs] + [n for n in designs if n not in ROWS]:
                evaluation = evaluator.evaluate(parse_design_values(designs[name], task))
                rows.append(
                    {
                        "seed": seed,
                        "design": name,
                        "f": evaluation.objective,
                        "indices": dict(evaluation.indices),
                        "success": evaluation.counts["success"],
                        "n_trials": evaluation.n_trials,
                    }
                )
    return rows


def totals(rows: list[dict], order=tuple(DESIGNS)) -> dict:
    """Whether ``order`` (best first) ranks the designs by f on every seed, the smallest
    gap in f between neighbours of it on any seed, and the largest seed-to-seed spread
    of one design's f."""
    f: dict[str, dict[int, float]] = {}
    for row in rows:
        f.setdefault(row["design"], {})[row["seed"]] = row["f"]
    seeds = sorted(f[order[0]])
    pairs = list(zip(order, order[1:]))
    return {
        "holds": all(f[a][s] > f[b][s] for s in seeds for a, b in pairs),
        "gap": min(f[a][s] - f[b][s] for s in seeds for a, b in pairs),
        "spread": max(max(v.values()) - min(v.values()) for v in f.values()),
    }


def format_rows(rows: list[dict], order=tuple(DESIGNS)) -> str:
    lines = []
    for row in rows:
        i = row["indices"]
        lines.append(
            f"seed {row['seed']}  {row['design']:<6} f={row['f']:.3f}  S={i['S']:.3f} "
            f"A={i['A']:.3f} W={i['W']:.3f}  "
            f"success={row['success']}/{row['n_trials']}"
        )
    t = totals(rows, order)
    lines.append(
        f"ranking {' > '.join(order)} on every seed: {t['holds']}; smallest gap in f "
        f"{t['gap']:.3f}; largest seed-to-seed spread of one design {t['spread']:.3f}"
    )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    args = parser.parse_args(argv)
    sys.stdout.write(format_rows(measure(jobs=args.jobs)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
