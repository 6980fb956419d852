"""The stages of ``gripopt bench``: each measures one figure of docs/performance.md and
returns sections of the result; :data:`STAGES` lists them in the order they run.

1. the **bare trial loop** (:func:`gripopt.sim.run_trials` on a design's specs, in this
   process) against the **evaluator's per-trial cost** with one worker (specs, geometry,
   simulation, classification and indices), interleaved and repeated so their ratio —
   the evaluator's overhead — is not noise; on the start design and on the middle of the
   first slice (a design that holds the part on several contacts);
2. **throughput** (trials/s) of one coordinate-search slice evaluated at once with 1 and
   2 workers, the pool warm, and the pool's cold start-up separately;
3. the bundled **optimization end to end** into a fresh temporary store;
4. **grasp planning** per part and the trapezoid's **SMS stage 1**;
5. the **part-shaped fingers**: per-trial cost of the trapezoid's and the bevel gear's
   SMS fingers with the motion sequence against the magnet trial, and the trapezoid's
   stage 2 and baselines end to end, each with and without cruise skipping;
6. **pybullet against MuJoCo** per trial on the same specs;
7. the **first evaluation of a part from elsewhere**, in a process of its own;
8. the **search**: on each cutout task of :data:`_scenes.SEARCH_GRIDS`, the default auto
   search against the coordinate search (end to end, alternating, the medians of
   :data:`SEARCH_REPEATS` runs each) and against the best of a dense grid on the same
   trial set (the regret).

The stages drive gripopt through its public functions only (the evaluator, the executor,
the optimization and baseline runs, the store); a new stage is a :class:`Stage` here plus
its rows in ``_bench_table.MEASUREMENTS``.
"""

from __future__ import annotations

import json
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from _bench_probes import MB, live_children_peaks_kib, seconds_of, shutdown_worker_pool
from _scenes import (
    FOREIGN_PART,
    GEAR_TASK,
    HYBRID_TASK,
    PART_SHAPED_TASKS,
    PLANNING_PARTS,
    ROOT,
    SEARCH_GRIDS,
    SMS_TASK,
    first_slice_designs,
    foreign_part_task,
    grid_designs,
    resolve_task_path,
    stage_one_specs,
)

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor
from gripopt.jobs.optimize import run_optimization
from gripopt.search.store import Store
from gripopt.sim import run_trials
from gripopt.task import Task, load_task

#: Most trials per repeat of the trapezoid scene in the engine stage (its trials carry the
#: 300 mm motion sequence: ~10x a magnet trial); half the stage's ``n_trials`` below that.
ENGINE_TRAPEZOID_TRIALS = 8

NO_SKIP = ("evaluation.skip_cruise=false",)
"""Override that simulates every cruise in full: the "without cruise skipping" column."""

#: The part-shaped stage's scenes whose per-trial ratio is a target: timed every repeat.
RATIO_SCENES = ("magnet", "trapezoid")
#: End-to-end runs of each method in the search stage, alternating (coordinate, auto,
#: coordinate, auto): one run's wall time moves by up to a quarter between two runs of
#: the same search (the coordinate search's magnet: 28.4 s and 22.2 s in one bench on
#: 2026-12-25; one run each gave the pin 1.52x, the medians of two 1.36x), so the stage
#: compares medians.
SEARCH_REPEATS = 2


@dataclass
class Context:
    """What the stages share: the task, the settings, and what they measured so far."""

    task_path: Path
    task: Task
    n_trials: int
    repeats: int
    with_optimization: bool
    optimization_overrides: tuple[str, ...]
    progress: Callable[[str], None]
    n_part_trials: int = 8
    part_shaped_overrides: tuple[str, ...] = ()
    part_shaped_tasks: dict[str, str] = field(default_factory=lambda: dict(PART_SHAPED_TASKS))
    search_grids: dict[str, tuple] = field(default_factory=lambda: dict(SEARCH_GRIDS))
    foreign_part: str = FOREIGN_PART
    foreign_part_overrides: tuple[str, ...] = ()
    # A candidate trial protocol (task overrides) for the protocol stage; () = no stage.
    protocol_overrides: tuple[str, ...] = ()
    # Per sample, the peak RSS (VmHWM, KiB) of each live worker.
    children_peaks_kib: list[list[int]] = field(default_factory=list)


# ---------------------------------------------------------------------------------------
# Stages: each returns sections of the result


def _stage_overhead(ctx: Context) -> dict:
    """Bare loop vs the evaluator's per-trial cost, 1 worker, interleaved repeats.

    Measured on the start design and on the middle of the first slice: the start design
    of a task (e.g. the magnet's flat fingers) may hold the part on two contacts only, and
    then the wrench index — the costliest index, a 6-D convex hull per held trial — is
    next to free, which would flatter the evaluator.
    """
    task = ctx.task
    designs = first_slice_designs(task)
    with Executor(n_jobs=1) as executor:
        # Warm-up: the first pybullet server and the first evaluation pay one-off imports.
        Evaluator(task, executor, n_trials=1).evaluate(task.design)
        section = {
            "start": _overhead_of(ctx, executor, task.design),
            "slice_middle": _overhead_of(ctx, executor, designs[len(designs) // 2]),
        }
    return {"overhead": section, "overhead_ratio": max(d["ratio"] for d in section.values())}


def _overhead_of(ctx: Context, executor: Executor, design) -> dict:
    specs = Evaluator(ctx.task, executor, n_trials=ctx.n_trials).specs(design)
    bare, evaluated = [], []
    for _ in range(ctx.repeats):
        bare.append(seconds_of(run_trials, specs) / len(specs))
        # A fresh evaluator per repeat, so the design's geometry is built in the timing as
        # it is for every new design of an optimization.
        evaluator = Evaluator(ctx.task, executor, n_trials=ctx.n_trials)
        start = time.perf_counter()
        evaluation = evaluator.evaluate(design)
        evaluated.append((time.perf_counter() - start) / len(specs))
    best_bare, best_evaluated = min(bare), min(evaluated)
    return {
        "design": design.values(),
        "n_trials": len(specs),
        "n_held": evaluation.counts["success"] + evaluation.counts["misaligned"],
        "mean_contacts": float(np.mean([r.n_contacts for r in evaluation.records])),
        "bare_loop": {"seconds_per_trial": best_bare, "repeats": bare},
        "evaluator": {
            "n_jobs": 1,
            "seconds_per_trial": best_evaluated,
            "overhead_seconds_per_trial": best_evaluated - best_bare,
            "repeats": evaluated,
        },
        "ratio": best_evaluated / best_bare,
        "ratio_repeats": [e / b for b, e in zip(bare, evaluated)],
    }


def _stage_throughput(ctx: Context) -> dict:
    """Trials/s of one coordinate-search slice evaluated at once, 1 and 2 workers."""
    task = ctx.task
    designs = first_slice_designs(task)
    section: dict[str, Any] = {
        "n_designs": len(designs),
        "varied": task.free[0].name if task.free else None,
    }
    for n_jobs in (1, 2):
        shutdown_worker_pool()  # a cold pool, so its start-up is measured
        with Executor(n_jobs=n_jobs) as executor:
            warm_up = Evaluator(task, executor, n_trials=max(1, 2 * n_jobs - 1)).specs(task.design)
            # One trial per chunk, so every worker starts and imports pybullet.
            cold = seconds_of(executor.map, run_trials, warm_up)
            warm = seconds_of(executor.map, run_trials, warm_up)
            rates, simulation, n_simulated = [], [], 0
            for _ in range(ctx.repeats):
                evaluator = Evaluator(task, executor, n_trials=ctx.n_trials)
                start = time.perf_counter()
                evaluations = evaluator.evaluate_many(designs)
                seconds = time.perf_counter() - start
                n_simulated = evaluator.n_trials_simulated
                rates.append(n_simulated / seconds)
                simulation.append(sum(r.wall_time for e in evaluations for r in e.records))
            ctx.children_peaks_kib.append(live_children_peaks_kib())
        section[str(n_jobs)] = {
            "n_jobs": n_jobs,
            "n_trials": n_simulated,
            "trials_per_s": max(rates),
            "repeats": rates,
            # Σ of the trials' own wall times: wall time × n_jobs beyond it is coordination
            # (specs, pickling, the indices) and idle workers.
            "simulation_s": simulation,
            "cold_start_s": max(0.0, cold - warm),
            "first_call_s": cold,
        }
    section["speedup"] = section["2"]["trials_per_s"] / section["1"]["trials_per_s"]
    return {"throughput": section}


def _stage_optimization(ctx: Context) -> dict:
    """The task's optimization, end to end, into a fresh temporary store."""
    shutdown_worker_pool()  # end to end includes starting the workers
    start = time.perf_counter()
    task = load_task(ctx.task_path, list(ctx.optimization_overrides))
    with tempfile.TemporaryDirectory(prefix="gripopt-bench-") as directory:
        root = Path(directory)
        with Executor() as executor, Store(root) as store:
            evaluator = Evaluator(task, executor)
            summary = run_optimization(task, evaluator, store, root)
            n_jobs = executor.n_jobs
            trials_per_design = evaluator.trial_count(1)
            ctx.children_peaks_kib.append(live_children_peaks_kib())
    wall_time = time.perf_counter() - start
    return {
        "optimization": {
            "task": task.name,
            "method": task.optimizer.method,
            "overrides": list(ctx.optimization_overrides),
            "n_jobs": n_jobs,
            "status": summary.status,
            "wall_time_s": wall_time,
            "run_wall_time_s": summary.wall_time,
            "n_points": summary.n_points,
            "n_designs_simulated": summary.n_designs_simulated,
            "n_designs_reused": summary.n_designs_reused,
            "n_trials_simulated": summary.n_trials_simulated,
            "trials_per_design": trials_per_design,
            "best_objective": None if summary.best_point is None else summary.best_point.objective,
            "best_values": _values_of(summary),
        }
    }


def _stage_planning(ctx: Context) -> dict:
    """Grasp planning time per part: default gripper, its stroke widened to open around
    the part's thinnest side when needed (the mug), 5 grasps kept."""
    from gripopt.common.perturb import make_rng
    from gripopt.geometry.part_file import load_part
    from gripopt.planning.grasps import plan_grasps
    from gripopt.sim import pybullet_data_path
    from gripopt.task import Gripper

    gripper = Gripper()
    section = {}
    for key, _, where, units, support in PLANNING_PARTS:
        if where.startswith("pybullet_data:"):
            path = Path(pybullet_data_path()) / where.split(":", 1)[1]
        else:
            path = ROOT / where
        mesh = load_part(path, units=units)
        start = time.perf_counter()
        grasps = plan_grasps(
            mesh,
            stroke=max(gripper.stroke, 1.2 * float(mesh.extents.min())),
            finger_width=0.025,
            finger_length=gripper.finger_length,
            finger_thickness=gripper.finger_thickness,
            tcp_offset=gripper.tcp_offset,
            support=support,
            rng=make_rng(0),
        )
        section[key] = {
            "seconds": time.perf_counter() - start,
            "n_grasps": len(grasps),
            "n_faces": len(mesh.faces),
            "part": str(path.name),
        }
    return {"planning": section}


def _stage_sms(ctx: Context) -> dict:
    """SMS stage 1 of the trapezoid task (envelope + selection), then its fingers."""
    from gripopt.evaluation.fingers import FingerBuilder

    task = load_task(ROOT / SMS_TASK)
    builder = FingerBuilder(task)
    start = time.perf_counter()
    stage = builder.stage
    stage_s = time.perf_counter() - start
    design = task.design.with_values({"B": stage.selection.B, "t": stage.selection.t})
    start = time.perf_counter()
    builder.geometry(design)
    return {
        "sms": {
            "task": SMS_TASK,
            "stage_s": stage_s,
            "fingers_s": time.perf_counter() - start,
            "n_poses": stage.n_poses,
            "n_cells": int(stage.selection.grid.B.size),
        }
    }


def _stage_part_shaped(ctx: Context) -> dict:
    """Per-trial cost of part-shaped fingers with the motion sequence against the magnet
    trial, each with and without cruise skipping, in this process (bare trial loop).

    The magnet is timed on the start design with ``n_trials`` trials, the trapezoid and
    the gear on ``n_part_trials`` trials of stage 1's design. The magnet and the
    trapezoid, whose ratio is a target, are timed ``repeats`` times, one after the other
    within each repeat, so a slow spell of the machine hits both alike: the ratio is the
    median of the repeats' ratios, each scene's time its best. The gear is timed once (a
    full trial is most of a second). The modes alternate within each scene.
    """
    with Executor(n_jobs=1) as executor:
        magnet = Evaluator(ctx.task, executor, n_trials=ctx.n_trials).specs(ctx.task.design)
    scenes = {"magnet": magnet}
    for name, task_path in ctx.part_shaped_tasks.items():
        scenes[name] = stage_one_specs(task_path, ctx.n_part_trials)
    runs = {mode: {name: [] for name in scenes} for mode in ("skip", "full")}
    steps: dict[str, dict[str, float]] = {"skip": {}, "full": {}}
    for repeat in range(ctx.repeats):
        for name, specs in scenes.items():
            if repeat > 0 and name not in RATIO_SCENES:
                continue
            for mode in ("skip", "full"):
                chunk = [replace(s, skip_cruise=mode == "skip") for s in specs]
                start = time.perf_counter()
                results = run_trials(chunk)
                runs[mode][name].append((time.perf_counter() - start) / len(chunk))
                steps[mode][name] = float(np.mean([r.n_steps for r in results]))
    section: dict[str, Any] = {"skip": {}, "full": {}}
    for mode, times in section.items():
        for name, specs in scenes.items():
            times[name] = {
                "n_trials": len(specs),
                "seconds_per_trial": min(runs[mode][name]),
                "repeats": runs[mode][name],
                "mean_steps": steps[mode][name],
            }
        ratios = [t / m for t, m in zip(runs[mode]["trapezoid"], runs[mode]["magnet"])]
        times["ratio"] = float(np.median(ratios))
        times["ratio_repeats"] = ratios
    return {"part_shaped": section}


def _stage_part_shaped_end_to_end(ctx: Context) -> dict:
    """Stage 2 and the baselines of the trapezoid, and the magnet's optimization, end to
    end into fresh stores, with and without cruise skipping (all cores)."""
    section: dict[str, Any] = {}
    for mode, skip_overrides in (("skip", ()), ("full", NO_SKIP)):
        trapezoid = (ROOT / SMS_TASK, [*ctx.part_shaped_overrides, *skip_overrides])
        seconds, summary = _end_to_end(run_optimization, *trapezoid)
        section[mode] = {
            "optimization_s": seconds,
            "optimization_best": _values_of(summary),
            "baselines_s": _end_to_end(_baselines, *trapezoid)[0],
        }
    # The magnet's optimization with cruise skipping is the optimization stage's row.
    magnet = (ctx.task_path, [*ctx.optimization_overrides, *NO_SKIP])
    seconds, summary = _end_to_end(run_optimization, *magnet)
    section["full"]["magnet_optimization_s"] = seconds
    section["full"]["magnet_best"] = _values_of(summary)
    return {"part_shaped_end_to_end": section}


def _values_of(summary) -> dict | None:
    """The chosen design's values of a run (None if it was interrupted)."""
    return None if summary.best_point is None else dict(summary.best_point.values)


def _end_to_end(job: Callable, task_path: Path, overrides: Sequence[str]) -> tuple[float, Any]:
    """Wall time (s) and result of ``job(task, evaluator, store, root)`` from loading the
    task, with a cold worker pool (all cores) and a fresh temporary store."""
    shutdown_worker_pool()
    start = time.perf_counter()
    task = load_task(task_path, list(overrides))
    with (
        tempfile.TemporaryDirectory(prefix="gripopt-bench-") as directory,
        Executor() as executor,
        Store(Path(directory)) as store,
    ):
        result = job(task, Evaluator(task, executor), store, Path(directory))
    return time.perf_counter() - start, result


def _stage_foreign_part(ctx: Context) -> dict:
    """The first ``gripopt evaluate`` of a part from elsewhere as a user runs it: a new
    process, from its start to its indices, on a cold decomposition cache (all cores).
    Its own process keeps its memory out of the bench's rows; the largest process
    reaped so far bounds its peak from above."""
    with tempfile.TemporaryDirectory(prefix="gripopt-bench-") as directory:
        task_path = foreign_part_task(ctx.foreign_part, Path(directory))
        environment = {
            **os.environ,
            "GRIPOPT_CACHE": str(Path(directory) / "cache"),
            "PYTHONPATH": os.pathsep.join(p for p in sys.path if p),
        }
        command = [
            sys.executable,
            "-m",
            "gripopt",
            "evaluate",
            str(task_path),
            "--json",
            str(Path(directory) / "evaluation.json"),
            *[a for o in ctx.foreign_part_overrides for a in ("--set", o)],
        ]
        start = time.perf_counter()
        child = subprocess.run(
            command, capture_output=True, text=True, env=environment, check=False
        )
        seconds = time.perf_counter() - start
        if child.returncode != 0:
            raise RuntimeError(
                f"gripopt evaluate of {ctx.foreign_part} failed "
                f"({child.returncode}): {child.stderr.strip()[-2000:]}"
            )
        evaluation = json.loads((Path(directory) / "evaluation.json").read_text())
    return {
        "foreign_part": {
            "part": ctx.foreign_part,
            "first_evaluation_s": seconds,
            "n_trials": evaluation["n_trials"],
            "collision_model": evaluation["collision_model"],
            "largest_process_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / MB,
        }
    }


def _stage_search(ctx: Context) -> dict:
    """The auto search against the coordinate search (end to end, each into a fresh
    store, cold pools, the methods alternating :data:`SEARCH_REPEATS` times; the medians
    are compared) and against the best of a dense grid evaluated on the same trial set
    (kept in ``$GRIPOPT_CACHE/bench-grid``: the grid is the same from one bench to the
    next while the code is)."""
    from gripopt.geometry.part import cache_dir
    from gripopt.search.run import StoredEvaluations

    section = {}
    for key, (task_path, grid) in ctx.search_grids.items():
        path = resolve_task_path(task_path)
        overrides = list(ctx.optimization_overrides)
        row = {}
        runs = {"coordinate": [], "auto": []}
        for _ in range(SEARCH_REPEATS):
            for method, done in runs.items():
                done.append(
                    _end_to_end(run_optimization, path, [*overrides, f"optimizer.method={method}"])
                )
        for method, done in runs.items():
            summaries = [summary for _, summary in done]
            first = summaries[0]
            # A run is a function of its task: every repeat chooses the same design.
            if any(
                (s.best_point.values, s.best_point.objective)
                != (first.best_point.values, first.best_point.objective)
                for s in summaries
            ):
                raise RuntimeError(f"{key}: the {method} search's repeats chose different designs")
            row[f"{method}_repeats_s"] = [seconds for seconds, _ in done]
            row[f"{method}_s"] = statistics.median(row[f"{method}_repeats_s"])
            row[f"{method}_f"] = first.best_point.objective
            row[f"{method}_values"] = dict(first.best_point.values)
            row[f"{method}_trials"] = first.n_trials_simulated
        task = load_task(path, overrides)
        designs = grid_designs(grid)
        root = cache_dir() / "bench-grid"
        root.mkdir(parents=True, exist_ok=True)
        with Executor() as executor, Store(root) as store:
            evaluator = Evaluator(task, executor)
            scored = StoredEvaluations(task, store).evaluate(evaluator, designs)
        objectives = [f for f, _ in scored]
        best = int(np.argmax(objectives))
        row.update(
            {
                "grid_designs": len(designs),
                "grid_best_f": objectives[best],
                "grid_best_values": designs[best],
                "grid_better_than_coordinate": int(
                    sum(f > row["coordinate_f"] for f in objectives)
                ),
                "regret": objectives[best] - row["auto_f"],
                "time_ratio": row["auto_s"] / row["coordinate_s"],
            }
        )
        section[key] = row
    return {"search": section}


def _baselines(task: Task, evaluator: Evaluator, store: Store, root: Path):
    from gripopt.evidence import baselines

    return baselines.run_baselines(
        task, evaluator, store, baselines.baseline_designs(task, evaluator)
    )


def _engine_scenes(ctx: Context, overrides: Sequence[str] = ()) -> dict[str, list]:
    """The specs the engines are timed on: the magnet's slice middle and the trapezoid's
    SMS fingers at stage 1's (B, t), with ``overrides`` on both tasks."""
    from gripopt.evaluation.fingers import FingerBuilder

    magnet_task = load_task(ctx.task_path, list(overrides)) if overrides else ctx.task
    magnet = first_slice_designs(magnet_task)
    scenes = {
        "magnet": Evaluator(magnet_task, Executor(n_jobs=1), n_trials=ctx.n_trials).specs(
            magnet[len(magnet) // 2]
        )
    }
    trapezoid = load_task(ROOT / SMS_TASK, [*ctx.part_shaped_overrides, *overrides])
    selection = FingerBuilder(trapezoid).stage.selection
    design = trapezoid.design.with_values({"B": selection.B, "t": selection.t})
    scenes["trapezoid"] = Evaluator(trapezoid, Executor(n_jobs=1)).specs(design)[
        : max(1, min(ENGINE_TRAPEZOID_TRIALS, ctx.n_trials // 2))
    ]
    return scenes


def _stage_engines(ctx: Context) -> dict:
    """Bare per-trial cost of each engine on the same specs, interleaved, best of the
    repeats: the magnet's slice middle and the trapezoid's SMS fingers."""
    section = {}
    for scene, specs in _engine_scenes(ctx).items():
        times: dict[str, list[float]] = {"pybullet": [], "mujoco": []}
        for _ in range(ctx.repeats):
            for engine in times:
                times[engine].append(seconds_of(run_trials, specs, engine) / len(specs))
        best = {engine: min(values) for engine, values in times.items()}
        section[scene] = {
            **{
                engine: {"seconds_per_trial": best[engine], "repeats": times[engine]}
                for engine in times
            },
            "n_trials": len(specs),
            "ratio": best["mujoco"] / best["pybullet"],
        }
    return {"engines": section}


PROTOCOL_COORDINATE = ("optimizer.method=coordinate",)
"""The protocol stage's magnet optimization: the coordinate search, the method of the
earlier end-to-end figures. Like any search it follows f, so under the candidate
protocol it may evaluate other designs than under today's."""


def _stage_protocol(ctx: Context) -> dict:
    """Today's trial protocol against a candidate (``protocol_overrides``), in one run:
    the magnet's optimization (coordinate search), the trapezoid's stage 2 and
    baselines, the bevel gear's baselines and the six-variable run, end to end into
    fresh stores (all cores), today's and the candidate's run of each job one after the
    other; then
    the steps and the bare cost of a trial on each engine (the engines stage's scenes).
    Nothing to do without a candidate."""
    if not ctx.protocol_overrides:
        return {}
    jobs = {
        "magnet_optimization_s": (
            run_optimization,
            ctx.task_path,
            [*ctx.optimization_overrides, *PROTOCOL_COORDINATE],
        ),
        "sms_optimization_s": (run_optimization, ROOT / SMS_TASK, list(ctx.part_shaped_overrides)),
        "sms_baselines_s": (_baselines, ROOT / SMS_TASK, list(ctx.part_shaped_overrides)),
        "gear_baselines_s": (_baselines, ROOT / GEAR_TASK, list(ctx.part_shaped_overrides)),
        "hybrid_optimization_s": (
            run_optimization,
            ROOT / HYBRID_TASK,
            list(ctx.part_shaped_overrides),
        ),
    }
    modes = {"today": (), "candidate": tuple(ctx.protocol_overrides)}
    section: dict[str, Any] = {mode: {} for mode in modes}
    section["overrides"] = list(ctx.protocol_overrides)
    for name, (job, task_path, overrides) in jobs.items():
        if ctx.part_shaped_tasks != PART_SHAPED_TASKS and name.startswith(("gear", "hybrid")):
            continue  # the tests' shrunk scenes leave the gear and the six variables out
        for mode, extra in modes.items():
            section[mode][name] = _end_to_end(job, task_path, [*overrides, *extra])[0]
        section.setdefault("ratios", {})[name] = section["candidate"][name] / section["today"][name]
    for mode, extra in modes.items():
        scenes = _engine_scenes(ctx, extra)
        for scene, specs in scenes.items():
            for engine in ("pybullet", "mujoco"):
                best, steps = math.inf, 0.0
                for _ in range(ctx.repeats):
                    start = time.perf_counter()
                    results = run_trials(specs, engine)
                    best = min(best, (time.perf_counter() - start) / len(specs))
                    steps = float(np.mean([r.n_steps for r in results]))
                section[mode][f"{scene}_{engine}"] = {"seconds_per_trial": best, "steps": steps}
    return {"protocol": section}


@dataclass(frozen=True)
class Stage:
    """A named part of the benchmark: ``run(context)`` returns sections of the result."""

    name: str
    label: str
    run: Callable[[Context], dict]
    needs_optimization: bool = False


STAGES = (
    Stage("overhead", "bare trial loop vs evaluator, 1 worker", _stage_overhead),
    Stage("throughput", "throughput with 1 and 2 workers", _stage_throughput),
    Stage("optimization", "optimization end to end", _stage_optimization, True),
    Stage("planning", "grasp planning per part", _stage_planning),
    Stage("sms", "SMS stage 1 of the trapezoid", _stage_sms),
    Stage("part_shaped", "part-shaped finger trials, cruise skipped and full", _stage_part_shaped),
    Stage(
        "part_shaped_end_to_end",
        "trapezoid stage 2 and baselines, magnet optimization, cruise skipped and full",
        _stage_part_shaped_end_to_end,
        needs_optimization=True,
    ),
    Stage("engines", "per-trial cost of pybullet and MuJoCo", _stage_engines),
    Stage(
        "foreign_part", "first evaluation of a part from elsewhere, cold cache", _stage_foreign_part
    ),
    Stage(
        "search",
        "auto search vs coordinate search and a dense grid",
        _stage_search,
        needs_optimization=True,
    ),
    Stage(
        "protocol",
        "today's trial protocol vs a candidate (--protocol), end to end and per trial",
        _stage_protocol,
        needs_optimization=True,
    ),
)
