"""How far a nudge of every trial's start moves the reference design's f.

A grasp is chaotic: the last bits of a trial's start, which another machine's
floating-point arithmetic changes, act like a nudge of the start pose. This script
evaluates the committed reference design of the magnet (``results/reference/magnet``)
on its own trial set and on 12 nudged copies of it: every perturbed trial's start moved
by ±0.1 µm along x, y and z and by ±1 µrad about each axis. It prints each move of f and
the largest; ``tests/test_reference.py`` runs it and holds the reference's tolerance
(0.025) to it.

    python benchmarks/reference_nudges.py
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import re
import sys
from pathlib import Path

import yaml

from gripopt.common.units import to_si
from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.task import DESIGN_VARIABLES, load_task

REPOSITORY = Path(__file__).resolve().parents[1]
MAGNET = REPOSITORY / "tasks" / "magnet.yaml"
#: Nudges of every perturbed trial's start: position (m) along x, y, z, then rotation
#: (rad) about x, y, z; each is applied with both signs.
NUDGES = (1e-7, 1e-7, 1e-7, 1e-6, 1e-6, 1e-6)
AXES = ("x", "y", "z", "Rx", "Ry", "Rz")


def reference(root: Path = REPOSITORY / "results" / "reference" / "magnet"):
    """The committed reference run: (its directory, family, values in SI, f to 4 digits)."""
    (run_dir,) = root.iterdir()
    text = (run_dir / "best.yaml").read_text()
    finger = yaml.safe_load(text)["finger"]
    values = {
        name: to_si(value, DESIGN_VARIABLES[name].dimension)
        for name, value in finger.items()
        if name != "family"
    }
    f = float(re.search(r"^# objective f = ([0-9.]+)$", text, re.M).group(1))
    return run_dir, finger["family"], values, f


def measure(
    values: dict[str, float], task_path: Path = MAGNET, n_jobs: int = 2
) -> tuple[float, list[dict]]:
    """f of the design ``values`` (SI) on the task's trial set, and one row per nudge:
    its axis, signed size and the move of f."""
    task = load_task(task_path)
    design = task.design.with_values(values)
    rows = []
    with Executor(n_jobs=n_jobs) as executor:
        evaluator = Evaluator(task, executor)
        f = evaluator.evaluate(design).objective
        perturbed = ~evaluator.trials.is_reference
        for axis, size in enumerate(NUDGES):
            for sign in (1.0, -1.0):
                deltas = evaluator.trials.deltas.copy()
                deltas[perturbed, axis] += sign * size
                nudged = copy.copy(evaluator)
                nudged.trials = dataclasses.replace(evaluator.trials, deltas=deltas)
                rows.append(
                    {
                        "axis": AXES[axis],
                        "nudge": sign * size,
                        "shift": nudged.evaluate(design).objective - f,
                    }
                )
    return f, rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    args = parser.parse_args(argv)
    run_dir, _, values, _ = reference()
    f, rows = measure(values, n_jobs=args.jobs)
    lines = [f"reference {run_dir.name}: f {f:.4f} on its trial set"]
    for row in rows:
        unit = "µm" if row["axis"] in AXES[:3] else "µrad"  # both 1e-6 of m or rad
        lines.append(
            f"  nudge {row['axis']:>2} {row['nudge'] * 1e6:+.1f} {unit}: "
            f"f moves {row['shift']:+.4f}"
        )
    shifts = [abs(row["shift"]) for row in rows]
    lines.append(
        f"largest move of f: {max(shifts):.4f} (smallest {min(shifts):.4f}) over {len(rows)} nudges"
    )
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
