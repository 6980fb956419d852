"""Parts from elsewhere through the whole job: does the optimization run to its end?

Objects of ``pybullet_data`` that nobody here made, each centred, scaled to a 40 mm
largest extent and written as an STL in mm (``_scenes.foreign_part_task``),
through ``sms`` and ``sms_cutout`` fingers with a planned grasp, on the search a user
would try first (12 trials, the coordinate search, 3 points per slice, one pass), each
end to end into a fresh store and a cold decomposition cache. Prints per part and
family whether the run completed, its wall time, designs simulated and not, the best
design and its f, and why f = 0 where it is (docs/sms.md, "Parts from elsewhere").

    python benchmarks/foreign_parts.py [--part random_urdfs/017 ...] [--family sms ...]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

from _scenes import foreign_part_task

from gripopt.jobs.optimize import optimize

PARTS = ("random_urdfs/017", "random_urdfs/123", "random_urdfs/588", "objects/mug.obj")
FAMILIES = ("sms", "sms_cutout")
#: The first search a user would try: the task of the issue that found the crashes.
SEARCH = (
    "evaluation.n_trials=12",
    "optimizer.method=coordinate",
    "optimizer.n_points=3",
    "optimizer.max_passes=1",
)


def measure(parts=PARTS, families=FAMILIES, overrides=SEARCH) -> list[dict]:
    """One row per part and family: ``completed``, ``seconds``, ``simulated``,
    ``not_simulated``, ``best`` (values, SI), ``f`` and ``why_zero``."""
    rows = []
    cache = os.environ.get("GRIPOPT_CACHE")
    for part in parts:
        for family in families:
            with tempfile.TemporaryDirectory(prefix="gripopt-foreign-") as directory:
                os.environ["GRIPOPT_CACHE"] = str(Path(directory) / "cache")
                try:
                    task = foreign_part_task(part, Path(directory), family)
                    start = time.perf_counter()
                    run = optimize(task, out=Path(directory) / "out", overrides=list(overrides))
                    seconds = time.perf_counter() - start
                finally:
                    if cache is None:
                        os.environ.pop("GRIPOPT_CACHE", None)
                    else:
                        os.environ["GRIPOPT_CACHE"] = cache
            best = run.best_point
            rows.append(
                {
                    "part": part,
                    "family": family,
                    "completed": run.is_completed,
                    "seconds": seconds,
                    "simulated": run.n_designs_simulated,
                    "not_simulated": run.n_designs_infeasible,
                    "best": None if best is None else dict(best.values),
                    "f": None if best is None else float(best.objective),
                    "why_zero": list(run.zero_reasons),
                }
            )
    return rows


def _design_text(values: dict | None) -> str:
    if values is None:
        return "none"
    return ", ".join(
        f"{name} {value * 1e3:.2f} mm"
        if name in ("B", "t", "d", "w")
        else f"{name} {value * 57.29577951308232:.0f}°"
        for name, value in values.items()
    )


def format_rows(rows: list[dict]) -> str:
    lines = []
    for row in rows:
        state = "completed" if row["completed"] else "INTERRUPTED"
        f = "n/a" if row["f"] is None else f"{row['f']:.4f}"
        lines.append(
            f"{row['part']:18s} {row['family']:10s} {state}, {row['seconds']:6.1f} s, "
            f"{row['simulated']} designs simulated, {row['not_simulated']} not; "
            f"best {_design_text(row['best'])}: f {f}"
        )
        lines.extend(f"{'':29s} why f = 0: {why}" for why in row["why_zero"])
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--part",
        action="append",
        help=f"a pybullet_data object, its "
        f"folder or OBJ file (repeatable; default {', '.join(PARTS)})",
    )
    parser.add_argument(
        "--family",
        action="append",
        choices=FAMILIES,
        help="a finger family (repeatable; default both)",
    )
    args = parser.parse_args(argv)
    rows = measure(tuple(args.part or PARTS), tuple(args.family or FAMILIES))
    sys.stdout.write(format_rows(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
