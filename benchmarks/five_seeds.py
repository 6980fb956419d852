"""The auto search's chosen design against the dense grid's best, on five seeds of the magnet.

The claim measured: on each seed S of the magnet task (``evaluation.seed=S``), the
design the default search (``optimizer.method: auto``) chooses scores, on a fresh trial
set, within the bootstrap interval of the dense grid's best design's f on that same
fresh set (or above it).

Per seed S:

- the search: ``run_search`` on seed S's trial set (the search set), which validates
  its chosen design on the fresh set of seed ``validation_seed(S)``;
- the grid best: the 320-design grid (d 2.5-10 mm in 4, w 0-5 mm in 5, α1 and α2
  30-120° in 4 each) is evaluated once, on the grid seed's trial set (seed 1); its
  :data:`N_TOP` best designs are evaluated on seed S's search set, and the best of them
  there is seed S's grid best (the whole grid on every seed would cost 5 min a seed);
- the grid best on the fresh set, with its bootstrap interval of f, and the verdict:
  the chosen design's fresh f is ``inside`` the interval, ``above`` it (passes too) or
  ``below`` it;
- a check: the chosen design re-simulated on the fresh set gives, bit for bit, the f
  that the search's validation stored.

Every evaluation but that check goes through one store, so a design is simulated once
per trial set; a second run with the same ``--store`` simulates only the check.

    python benchmarks/five_seeds.py --out /tmp/five_seeds.json > /tmp/five_seeds.md
    python benchmarks/five_seeds.py --seeds 3 --probe 7.5,2.5,30,30 --probe 5,0,60,60
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from _repository import add_task_overrides
from _scenes import SEARCH_GRIDS, grid_designs

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.search import race
from gripopt.search.run import StoredEvaluations, run_search
from gripopt.search.store import Store
from gripopt.search.validation import validation_seed
from gripopt.task import Task, load_task

ROOT = Path(__file__).resolve().parents[1]
#: Absolute, so the script runs from any directory.
TASK = ROOT / "tasks" / "magnet.yaml"
SEEDS = (1, 2, 3, 4, 5)
#: The seed whose trial set ranks the whole grid.
GRID_SEED = 1
#: The grid designs carried from the grid seed to every seed's search set.
N_TOP = 10
#: Designs per grid chunk: a progress line per chunk, each chunk still one parallel map
#: long enough to keep both workers busy.
GRID_CHUNK = 32


def dense_grid() -> list[dict[str, float]]:
    """The 320-design grid of ``gripopt bench``'s search stage, SI units.

    Returns
    -------
    list of dict
        ``{"d", "w", "alpha1", "alpha2"}`` (m, m, rad, rad), d slowest and α2 fastest.
    """
    # the region the good designs of the magnet lie in (the full box's edges score 0)
    _, grid = SEARCH_GRIDS["magnet"]
    return grid_designs(grid)


def _seed_task(task_path: Path, overrides: Sequence[str], seed: int) -> Task:
    # The seed goes last: it wins over any evaluation.seed among the overrides.
    return load_task(task_path, [*overrides, f"evaluation.seed={seed}"])


def _verdict(f: float, interval: Sequence[float]) -> str:
    low, high = interval
    if f > high:
        return "above"
    return "inside" if f >= low else "below"


def _grid_top(
    task: Task,
    executor: Executor,
    stored: StoredEvaluations,
    grid: Sequence[dict[str, float]],
    n_top: int,
    log: Callable[[str], None],
) -> list[tuple[dict[str, float], float]]:
    """The ``n_top`` best grid designs on the task's trial set, best first, with f."""
    evaluator = Evaluator(task, executor)
    objectives: list[float] = []
    start = time.perf_counter()
    for first in range(0, len(grid), GRID_CHUNK):
        chunk = list(grid[first : first + GRID_CHUNK])
        objectives.extend(f for f, _ in stored.evaluate(evaluator, chunk))
        log(
            f"grid on seed {task.evaluation.seed}: {len(objectives)} of {len(grid)} designs, "
            f"{time.perf_counter() - start:.0f} s"
        )
    # Ties keep the grid's order: a stable sort on f alone.
    order = sorted(range(len(grid)), key=lambda i: -objectives[i])[:n_top]
    return [(dict(grid[i]), objectives[i]) for i in order]


def _measure_seed(
    task_path: Path,
    overrides: Sequence[str],
    seed: int,
    executor: Executor,
    store: Store,
    root: Path,
    top: Sequence[tuple[dict[str, float], float]],
    log: Callable[[str], None],
) -> dict:
    task = _seed_task(task_path, overrides, seed)
    evaluator = Evaluator(task, executor)
    start = time.perf_counter()
    summary = run_search(task, evaluator, store, root)
    search_s = time.perf_counter() - start
    if summary.best_point is None or not summary.validation or not summary.validation["designs"]:
        raise RuntimeError(
            f"seed {seed}: the search ended {summary.status} without a validated design"
        )
    validation = summary.validation
    chosen_row = validation["designs"][0]
    chosen = dict(summary.best_point.values)
    fresh_seed = validation_seed(seed)
    if validation["seed"] != fresh_seed:  # the fresh set below must be the validation's
        raise RuntimeError(
            f"seed {seed}: the validation's fresh set has seed "
            f"{validation['seed']}, not validation_seed({seed}) = {fresh_seed}"
        )

    # Seed S's grid best: the grid seed's top designs ranked again on seed S's search set
    # (for the grid seed itself the store answers without simulating).
    stored = StoredEvaluations(task, store)
    candidates = [f for f, _ in stored.evaluate(evaluator, [values for values, _ in top])]
    best = int(np.argmax(candidates))  # the first of equals: the better on the grid seed
    grid_best = dict(top[best][0])

    fresh = Evaluator(task, executor, seed=fresh_seed)
    # The grid best on the fresh set through the store too: a rerun simulates nothing.
    [(grid_f_fresh, _)] = stored.evaluate(fresh, [grid_best])
    grid_evaluation = stored.evaluation(fresh, task.design.with_values(grid_best))
    # An unsimulated design (infeasible, unbuildable) has f = 0 on every resample.
    grid_interval = (
        (0.0, 0.0)
        if grid_evaluation is None
        else tuple(map(float, fresh.objective_interval(grid_evaluation)))
    )

    # The check, deliberately outside the store: a second simulation of the chosen design
    # on the fresh set with an evaluator of its own (its own fingers) must reproduce the
    # validation's f bit for bit, or the comparison is between unlike numbers.
    again = fresh.evaluate(task.design.with_values(chosen))
    again_interval = tuple(map(float, fresh.objective_interval(again)))

    verdict = _verdict(chosen_row["f_fresh"], grid_interval)
    row = {
        "seed": seed,
        "fresh_seed": fresh_seed,
        "n_trials": task.evaluation.n_trials,
        "chosen_values": chosen,
        "chosen_f_search": summary.best_point.objective,
        "chosen_f_search_interval": chosen_row["f_search_interval"],
        # the search's f of its choice is on the whole search set, as the validation's is
        "chosen_f_search_matches_validation": summary.best_point.objective
        == chosen_row["f_search"],
        "chosen_f_fresh": chosen_row["f_fresh"],
        "chosen_f_fresh_interval": chosen_row["f_fresh_interval"],
        "chosen_f_fresh_reevaluated": again.objective,
        "chosen_f_fresh_interval_reevaluated": list(again_interval),
        "reevaluation_matches": again.objective == chosen_row["f_fresh"],
        "reevaluation_interval_matches": (
            list(again_interval) == list(chosen_row["f_fresh_interval"])
        ),
        "grid_best_values": grid_best,
        "grid_best_rank_on_grid_seed": best + 1,
        "grid_best_f_grid_seed": top[best][1],
        "grid_best_f_search": candidates[best],
        "grid_best_f_fresh": grid_f_fresh,
        "grid_best_f_fresh_interval": list(grid_interval),
        "verdict": verdict,
        "passes": verdict != "below",
        "candidates_f_search": candidates,
        "stop_reason": summary.stop_reason,
        "search_trials_simulated": summary.n_trials_simulated,
        "search_s": search_s,
        "validation_warnings": list(validation.get("warnings", ())),
    }
    log(
        f"seed {seed}: chosen f {row['chosen_f_fresh']:.4f} on the fresh set, grid best "
        f"{grid_f_fresh:.4f} [{grid_interval[0]:.4f}, {grid_interval[1]:.4f}]: {verdict} "
        f"(search {search_s:.0f} s)"
    )
    return row


def measure(
    seeds: Sequence[int],
    store_dir: str | Path,
    overrides: Sequence[str] = (),
    *,
    grid: Sequence[dict[str, float]] | None = None,
    n_top: int = N_TOP,
    grid_seed: int = GRID_SEED,
    task_path: str | Path = TASK,
    n_jobs: int = 2,
    log: Callable[[str], None] | None = None,
) -> list[dict]:
    """Compare the auto search's chosen design with the grid best on each seed.

    Parameters
    ----------
    seeds : sequence of int
        The ``evaluation.seed`` of each search set.
    store_dir : str or Path
        The store's directory and the runs' output root, shared by everything.
    overrides : sequence of str
        ``field=value`` task overrides (``evaluation.seed`` is set per seed after them).
    grid : sequence of dict, optional
        Designs (values by name, SI) of the reference grid; default :func:`dense_grid`.
    n_top : int
        Grid designs carried from the grid seed to every seed.
    grid_seed : int
        The seed whose trial set ranks the whole grid.
    task_path : str or Path
        The task file (the magnet).
    n_jobs : int
        Worker processes (1: in this process).
    log : callable, optional
        Called with a progress line.

    Returns
    -------
    list of dict
        One row per seed: ``seed``, ``fresh_seed``, ``chosen_values`` (SI),
        ``chosen_f_search``, ``chosen_f_fresh`` (with ``_interval``),
        ``chosen_f_fresh_reevaluated``, ``reevaluation_matches``, ``grid_best_values``,
        ``grid_best_f_search``, ``grid_best_f_fresh``, ``grid_best_f_fresh_interval``
        (low, high), ``verdict`` ("inside", "above" or "below"), ``passes`` and the
        search's figures.
    """
    if n_top < 1:
        raise ValueError(f"n_top must be at least 1; got {n_top}")
    grid = dense_grid() if grid is None else list(grid)
    if not grid:
        raise ValueError("the grid has no design")
    log = log or (lambda line: None)
    task_path, root = Path(task_path), Path(store_dir)
    rows = []
    with Executor(n_jobs=n_jobs) as executor, Store(root) as store:
        grid_task = _seed_task(task_path, overrides, grid_seed)
        top = _grid_top(grid_task, executor, StoredEvaluations(grid_task, store), grid, n_top, log)
        for seed in seeds:
            rows.append(
                _measure_seed(task_path, overrides, int(seed), executor, store, root, top, log)
            )
    return rows


def _design_text(values: dict[str, float]) -> str:
    """d and w in mm, α1 and α2 in degrees."""
    return (
        f"d {values['d'] * 1e3:.2f} mm, w {values['w'] * 1e3:.2f} mm, "
        f"α1 {math.degrees(values['alpha1']):.1f}°, α2 {math.degrees(values['alpha2']):.1f}°"
    )


def markdown_table(rows: Sequence[dict]) -> str:
    """A line per seed: both designs, their f on the search and the fresh set, verdict."""
    lines = [
        "| seed | chosen design | chosen f search | chosen f fresh | grid best design "
        "| grid best f search | grid best f fresh [95% interval] | chosen vs interval |",
        "|---:|---|---:|---:|---|---:|---:|---|",
    ]
    for row in rows:
        low, high = row["grid_best_f_fresh_interval"]
        check = "" if row["reevaluation_matches"] else " (re-evaluation differs)"
        lines.append(
            f"| {row['seed']} | {_design_text(row['chosen_values'])} | "
            f"{row['chosen_f_search']:.4f} | {row['chosen_f_fresh']:.4f}{check} | "
            f"{_design_text(row['grid_best_values'])} | {row['grid_best_f_search']:.4f} | "
            f"{row['grid_best_f_fresh']:.4f} [{low:.4f}, {high:.4f}] | {row['verdict']} |"
        )
    passed = sum(row["passes"] for row in rows)
    lines.append("")
    lines.append(f"{passed} of {len(rows)} seeds pass (inside or above the interval).")
    return "\n".join(lines) + "\n"


def probe(
    designs: Sequence[dict[str, float]],
    seeds: Sequence[int],
    store_dir: str | Path,
    overrides: Sequence[str] = (),
    *,
    task_path: str | Path = TASK,
    n_jobs: int = 2,
) -> list[dict]:
    """f of given designs on each seed's search set and fresh set, no search: where the
    good designs lie, seed by seed (the same store as :func:`measure`).

    Returns
    -------
    list of dict
        Per seed and design: ``seed``, ``values`` (SI), ``f_search``, ``f_fresh`` and
        ``f_fresh_interval`` (the bootstrap interval on the fresh set; (0, 0) for a design
        never simulated).
    """
    rows = []
    with Executor(n_jobs=n_jobs) as executor, Store(Path(store_dir)) as store:
        for seed in seeds:
            task = _seed_task(Path(task_path), overrides, int(seed))
            stored = StoredEvaluations(task, store)
            search = [f for f, _ in stored.evaluate(Evaluator(task, executor), list(designs))]
            fresh_evaluator = Evaluator(task, executor, seed=validation_seed(int(seed)))
            fresh = [f for f, _ in stored.evaluate(fresh_evaluator, list(designs))]
            for values, f_search, f_fresh in zip(designs, search, fresh):
                evaluation = stored.evaluation(fresh_evaluator, task.design.with_values(values))
                interval = (
                    (0.0, 0.0)
                    if evaluation is None
                    else tuple(map(float, fresh_evaluator.objective_interval(evaluation)))
                )
                rows.append(
                    {
                        "seed": int(seed),
                        "values": dict(values),
                        "f_search": f_search,
                        "f_fresh": f_fresh,
                        "f_fresh_interval": list(interval),
                    }
                )
    return rows


def probe_table(rows: Sequence[dict]) -> str:
    """A line per seed and probed design."""
    lines = [
        "| seed | design | f search | f fresh [95% interval] |",
        "|---:|---|---:|---:|",
    ]
    for row in rows:
        low, high = row["f_fresh_interval"]
        lines.append(
            f"| {row['seed']} | {_design_text(row['values'])} | {row['f_search']:.4f} | "
            f"{row['f_fresh']:.4f} [{low:.4f}, {high:.4f}] |"
        )
    return "\n".join(lines) + "\n"


def _probe_design(text: str) -> dict[str, float]:
    """'d,w,alpha1,alpha2' in mm and degrees → SI values."""
    try:
        d, w, alpha1, alpha2 = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected d,w,alpha1,alpha2 in mm and degrees (e.g. 7.5,2.5,30,30); got {text!r}"
        ) from None
    return {
        "d": d * 1e-3,
        "w": w * 1e-3,
        "alpha1": math.radians(alpha1),
        "alpha2": math.radians(alpha2),
    }


#: The race's settings a variant may change (gripopt.search.race's module constants).
RACE_SETTINGS = (
    "N_LOCAL",
    "MIN_LOCAL",
    "LOCAL_WIDTH",
    "SHRINK",
    "SCREEN_SHARE",
    "ETA",
    "MIN_KEPT",
    "MIN_PAIRED_TRIALS",
)


def _power_of_two(n: int) -> bool:
    return n > 0 and n & (n - 1) == 0


#: What each setting accepts: a Sobol round has 2^m designs (race.sobol), so its sizes
#: are powers of two.
RACE_RANGES = {
    "N_LOCAL": (_power_of_two, "a power of two"),
    "MIN_LOCAL": (_power_of_two, "a power of two"),
    "LOCAL_WIDTH": (lambda x: 0 < x <= 0.5, "in (0, 0.5]"),
    "SHRINK": (lambda x: x >= 1, "at least 1"),
    "SCREEN_SHARE": (lambda x: 0 < x <= 1, "in (0, 1]"),
    "ETA": (lambda n: n >= 2, "at least 2"),
    "MIN_KEPT": (lambda n: n >= 1, "at least 1"),
    "MIN_PAIRED_TRIALS": (lambda n: n >= 1, "at least 1"),
}


def set_race_setting(setting: str, parser: argparse.ArgumentParser) -> None:
    """Apply ``NAME=VALUE`` to the race for this process (its type kept)."""
    name, _, value = setting.partition("=")
    if name not in RACE_SETTINGS or not value:
        parser.error(
            f"--race {setting!r}: expected NAME=VALUE with NAME one of {', '.join(RACE_SETTINGS)}"
        )
    kind = type(getattr(race, name))
    try:
        number = kind(value)
    except ValueError:
        parser.error(f"--race {setting!r}: {value!r} is not a {kind.__name__}")
    valid, accepted = RACE_RANGES[name]
    if not valid(number):
        parser.error(f"--race {setting!r}: {name} must be {accepted}")
    setattr(race, name, number)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    parser.add_argument(
        "--store", help="store directory kept between runs (default: a temporary one)"
    )
    parser.add_argument("--out", help="write the rows and settings as JSON here")
    add_task_overrides(parser)
    parser.add_argument("--jobs", type=int, default=2, help="worker processes")
    parser.add_argument(
        "--race",
        dest="race_settings",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="a setting of the auto search's race, one of "
        f"{', '.join(RACE_SETTINGS)} (repeatable; a variant to compare)",
    )
    parser.add_argument(
        "--probe",
        action="append",
        default=[],
        type=_probe_design,
        metavar="D,W,A1,A2",
        help="no search: f of this design (mm, degrees) on each seed's search and fresh "
        "sets (repeatable)",
    )
    arguments = parser.parse_args(argv)
    for setting in arguments.race_settings:
        set_race_setting(setting, parser)
    if arguments.probe:
        with tempfile.TemporaryDirectory(prefix="five-seeds-") as scratch:
            rows = probe(
                arguments.probe,
                arguments.seeds,
                arguments.store or scratch,
                arguments.overrides,
                n_jobs=arguments.jobs,
            )
        sys.stdout.write(probe_table(rows))
        return
    start = time.perf_counter()

    def log(line: str) -> None:
        sys.stderr.write(line + "\n")

    with tempfile.TemporaryDirectory(prefix="five-seeds-") as scratch:
        store_dir = arguments.store or scratch
        rows = measure(
            arguments.seeds, store_dir, arguments.overrides, n_jobs=arguments.jobs, log=log
        )
    table = markdown_table(rows)
    sys.stdout.write(table)
    if arguments.out:
        document = {
            "task": str(TASK),
            "seeds": arguments.seeds,
            "overrides": arguments.overrides,
            "race": {name: getattr(race, name) for name in RACE_SETTINGS},
            "grid_seed": GRID_SEED,
            "grid_designs": len(dense_grid()),
            "n_top": N_TOP,
            "store": arguments.store,
            "jobs": arguments.jobs,
            "command": " ".join(["python", *sys.argv]),
            "wall_time_s": time.perf_counter() - start,
            "rows": rows,
            "table": table,
        }
        Path(arguments.out).write_text(json.dumps(document, indent=2) + "\n")


if __name__ == "__main__":
    main()
