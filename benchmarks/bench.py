"""The performance benchmark behind ``gripopt bench`` (docs/performance.md): the figures
of this machine, now, measured side by side in one run.

:func:`run_bench` runs the stages of ``_bench_stages.py`` in order (the bare trial loop
against the evaluator, throughput on 1 and 2 workers, the magnet's optimization end to
end, grasp planning, SMS stage 1, part-shaped trials with and without cruise skipping,
pybullet against MuJoCo, a part from elsewhere, the search against a dense grid), then
peak memory (``_bench_probes.py``), and returns one JSON-serialisable dict;
``_bench_table.py`` holds its rows, their targets and the tables. What the stages run on
(tasks, parts, grids) is in ``_scenes.py``, which the other scripts share.

The command line is ``gripopt bench``'s (its flags: ``gripopt bench --help``): the job
``gripopt/jobs/bench.py`` finds this script in the source checkout, checks the settings,
runs :func:`run_bench` and prints the table. Performance is measured here, never
asserted in timed tests.

    python benchmarks/bench.py --no-optimization --markdown
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from _bench_probes import cpu_seconds, load_average, machine, peak_rss_mb
from _bench_stages import STAGES, Context
from _bench_table import (
    MEASUREMENTS,
    TARGETS,
    format_markdown,
    format_table,
    measurement_rows,
    pass_flags,
)
from _scenes import (
    DEFAULT_TASK,
    FOREIGN_PART,
    PART_SHAPED_TASKS,
    SEARCH_GRIDS,
    resolve_task_path,
)

from gripopt.task import load_task

__all__ = [
    "DEFAULT_TASK",
    "MEASUREMENTS",
    "STAGES",
    "TARGETS",
    "format_markdown",
    "format_table",
    "main",
    "measurement_rows",
    "pass_flags",
    "resolve_task_path",
    "run_bench",
]


def run_bench(
    task_path: str | Path = DEFAULT_TASK,
    *,
    n_trials: int = 40,
    repeats: int = 3,
    with_optimization: bool = True,
    optimization_overrides: Sequence[str] = (),
    progress: Callable[[str], None] | None = None,
    n_part_trials: int = 8,
    part_shaped_overrides: Sequence[str] = (),
    part_shaped_tasks: dict[str, str] | None = None,
    search_grids: dict[str, tuple] | None = None,
    foreign_part: str = FOREIGN_PART,
    foreign_part_overrides: Sequence[str] = (),
    protocol_overrides: Sequence[str] = (),
    stages: Sequence[str] | None = None,
) -> dict:
    """Measure the figures of docs/performance.md side by side in one run.

    Parameters
    ----------
    task_path : str or Path
        The task; a relative path not found from the working directory is looked up in
        the repository (the bundled ``tasks/magnet.yaml``).
    n_trials : int
        Perturbed trials per design for the overhead and throughput stages.
    repeats : int
        Repeats of each timed measurement (the best is reported, all are recorded).
    with_optimization : bool
        Also run the task's optimization end to end (the longest stage).
    optimization_overrides : sequence of str
        ``dotted.key=value`` overrides (like ``--set``) for the optimization only.
    progress : callable, optional
        Called with the label of each stage as it starts.
    n_part_trials : int
        Trials of the trapezoid and of the bevel gear timed per cruise mode.
    part_shaped_overrides : sequence of str
        Overrides for the trapezoid's stage 2 and baselines end to end and for its trials
        in the engines stage (tests shrink them).
    part_shaped_tasks : dict or None
        The part-shaped scenes timed per trial (key → task path); None =
        :data:`PART_SHAPED_TASKS`. Must include "trapezoid".
    search_grids : dict or None
        The search stage's tasks and reference grids (:data:`SEARCH_GRIDS`, the
        default); the optimization overrides apply to them too.
    foreign_part : str
        The ``pybullet_data`` object whose first evaluation is timed (:data:`FOREIGN_PART`).
    foreign_part_overrides : sequence of str
        Overrides for its task (tests shrink it).
    protocol_overrides : sequence of str
        A candidate trial protocol (``evaluation.*`` overrides, e.g.
        ``evaluation.rest_time=20 ms``) that the protocol stage compares with today's,
        end to end; empty: no protocol stage.
    stages : sequence of str or None
        Run only these stages (names of :data:`STAGES`); None: all of them.

    Returns
    -------
    dict
        JSON-serialisable: ``machine``, ``settings``, the stages' sections
        (``overhead`` with ``start`` and ``slice_middle``, each ``bare_loop``,
        ``evaluator`` and their ``ratio``; ``overhead_ratio``, the worse ratio;
        ``throughput`` with ``1``, ``2`` and ``speedup``; ``optimization``),
        ``peak_rss_mb``, ``stages`` (wall time of each), ``measurements`` (the table's
        rows), ``targets``, ``pass`` (a flag per target measured) and ``all_pass``.
        Times in s, rates in trials/s, memory in MB.
    """
    for name, value in (
        ("n_trials", n_trials),
        ("repeats", repeats),
        ("n_part_trials", n_part_trials),
    ):
        if value < 1:
            raise ValueError(f"The '{name}' parameter of run_bench must be ≥ 1. Got {value}.")
    unknown = sorted(set(stages or ()) - {stage.name for stage in STAGES})
    if unknown:
        raise ValueError(
            f"The 'stages' parameter of run_bench must name stages of "
            f"{[stage.name for stage in STAGES]}. Got {unknown}."
        )
    path = resolve_task_path(task_path)
    ctx = Context(
        task_path=path,
        task=load_task(path),
        n_trials=n_trials,
        repeats=repeats,
        with_optimization=with_optimization,
        optimization_overrides=tuple(optimization_overrides),
        progress=progress or (lambda message: None),
        n_part_trials=n_part_trials,
        part_shaped_overrides=tuple(part_shaped_overrides),
        part_shaped_tasks=dict(
            PART_SHAPED_TASKS if part_shaped_tasks is None else part_shaped_tasks
        ),
        search_grids=dict(SEARCH_GRIDS if search_grids is None else search_grids),
        foreign_part=foreign_part,
        foreign_part_overrides=tuple(foreign_part_overrides),
        protocol_overrides=tuple(protocol_overrides),
    )
    result: dict[str, Any] = {
        "machine": machine(),
        "settings": {
            "task": str(path),
            "n_trials": n_trials,
            "repeats": repeats,
            "with_optimization": with_optimization,
            "optimization_overrides": list(optimization_overrides),
            "n_part_trials": n_part_trials,
            "part_shaped_overrides": list(part_shaped_overrides),
            "part_shaped_tasks": dict(ctx.part_shaped_tasks),
            "search_tasks": {key: path for key, (path, _) in ctx.search_grids.items()},
            "foreign_part": foreign_part,
            "foreign_part_overrides": list(foreign_part_overrides),
            "protocol_overrides": list(protocol_overrides),
            "stages": None if stages is None else list(stages),
        },
        "stages": [],
    }
    for stage in STAGES:
        if stage.needs_optimization and not with_optimization:
            continue
        if stages is not None and stage.name not in stages:
            continue
        ctx.progress(stage.label)
        start, cpu_start = time.perf_counter(), cpu_seconds()
        result.update(stage.run(ctx))
        result["stages"].append(
            {
                "name": stage.name,
                "label": stage.label,
                "seconds": time.perf_counter() - start,
                # CPU time of this (coordinating) process: with workers, what does not
                # run in parallel.
                "process_cpu_s": cpu_seconds() - cpu_start,
            }
        )
    ctx.progress("peak memory")
    result["peak_rss_mb"] = peak_rss_mb(ctx.children_peaks_kib)
    result["machine"]["load_average_end"] = load_average()
    result["targets"] = dict(TARGETS)
    result["measurements"] = measurement_rows(result)
    result["pass"] = pass_flags(result["measurements"])
    result["all_pass"] = all(result["pass"].values())
    return result


def main(argv: list[str] | None = None) -> int:
    """``gripopt bench`` with these arguments (``python benchmarks/bench.py --help``)."""
    from gripopt.cli import main as gripopt_main

    return gripopt_main(["bench", *(sys.argv[1:] if argv is None else argv)])


if __name__ == "__main__":
    sys.exit(main())
