"""The performance benchmark of ``gripopt bench`` (docs/performance.md), measured side by side.

One run measures, in this order and on this machine,

1. the **bare trial loop** (:func:`gripopt.sim.run_trials` on a design's specs, in this
   process) against the **evaluator's per-trial cost** with one worker (specs, geometry,
   simulation, classification and indices), interleaved and repeated so their ratio —
   the evaluator's overhead — is not noise; on the start design and on the middle of the
   first slice (a design that holds the part on several contacts);
2. **throughput** (trials/s) of one coordinate-search slice evaluated at once with 1 and
   2 workers, the pool warm, and the pool's cold start-up separately;
3. the bundled **optimization end to end** into a fresh temporary store;
4. the **part-shaped fingers**: per-trial cost of the trapezoid's and the bevel gear's
   SMS fingers with the motion sequence against the magnet trial, and the trapezoid's
   stage 2 and baselines end to end, each with and without cruise skipping;
5. **peak memory** of this process and of its worker processes;
6. the **search**: on each cutout task of :data:`SEARCH_GRIDS`, the default auto search
   against the coordinate search (end to end) and against the best of a dense grid on
   the same trial set (the regret).

The result is one JSON-serialisable dict; :data:`MEASUREMENTS` says which of its values
are the rows of the table and which target each is held to. A new figure (e.g. the SMS
stage) is a new entry of :data:`STAGES` writing a section of the result, plus its rows
in :data:`MEASUREMENTS`.

Performance is measured here, never asserted in timed tests.
"""

from __future__ import annotations

import importlib.metadata
import json as json_module
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from gripopt.evaluation.evaluator import Evaluator
from gripopt.evaluation.parallel import Executor, default_jobs
from gripopt.jobs._base import JobResult, Progress, checked_output_file, write_or_rescue
from gripopt.jobs.optimize import run_optimization
from gripopt.search.store import Store
from gripopt.sim import run_trials
from gripopt.task import Task, load_task

__all__ = [
    "MEASUREMENTS",
    "STAGES",
    "TARGETS",
    "BenchResult",
    "Measurement",
    "bench",
    "format_markdown",
    "format_table",
    "measurement_rows",
    "pass_flags",
    "run_bench",
    "first_slice_designs",
    "stage_one_specs",
]

#: Targets on a 2-core machine (docs/performance.md); units of the values in the result.
TARGETS = {
    "overhead_ratio": 1.25,  # evaluator / bare loop, per trial
    "speedup": 1.8,  # throughput with 2 workers / with 1
    "optimization_s": 60.0,  # s, the magnet task's optimization end to end (the auto search)
    "peak_rss_mb": 1024.0,  # MB, this process and its workers together
    "planning_s": 10.0,  # s, grasp planning per part (issue: ≤ 10 s)
    "sms_stage_s": 5.0,  # s, SMS stage 1 (envelope + (B, t) selection) of the trapezoid
    "sms_trial_ratio": 4.0,  # trapezoid SMS trial with motion / magnet trial, same run
    "sms_optimization_s": 90.0,  # s, stage 2 of the trapezoid end to end
    "sms_baselines_s": 60.0,  # s, baselines of the trapezoid end to end
    "engine_ratio": 0.5,  # MuJoCo's per-trial cost / pybullet's on the magnet scene
    "search_regret": 0.01,  # the dense grid's best f - the auto search's chosen f
    "search_time_ratio": 1.5,  # the auto search's wall time / the coordinate search's
    "foreign_part_s": 60.0,  # s, the first evaluation of a 2,500-face part, cold cache
}

#: The part from elsewhere whose first evaluation the bench times: a pybullet_data object
#: nobody here made (2,552 faces: 123 overlapping convex blobs).
FOREIGN_PART = "random_urdfs/123"

#: Its task (a template: ``{family}``, and ``{slot}`` the slot's variables of
#: ``sms_cutout``): the part centred, scaled to a 40 mm largest extent and written as an
#: STL in mm, through part-shaped fingers with a planned grasp; 2 perturbed trials.
FOREIGN_PART_TASK = """\
name: foreign_part
object: {{mesh: part.stl, units: mm, mass: 60 g, friction: 0.5}}
gripper: {{stroke: 60 mm, max_force: 20 N, closing_speed: 50 mm/s, finger_length: 100 mm,
          finger_thickness: 20 mm, tcp_offset: 75 mm}}
grasp: auto
uncertainty:
  generator: sobol
  distribution: uniform
  bounds: {{y: 1 mm, Rx: 2 deg, Ry: 2 deg, Rz: 2 deg}}
finger:
  family: {family}
  B: {{min: 10 mm, max: 40 mm}}
  t: {{min: 0.5 mm, max: 10 mm}}
{slot}  material: {{youngs_modulus: 1.7 GPa, stress_limit: 25 MPa}}
sms: {{holding_force: 20 N, allowable_pressure: 0.1 MPa, insert_youngs_modulus: 5 MPa,
      insert_thickness: 4 mm, stiffness_ratio: 2, safety_offset: 2 mm,
      alignment_tolerance: 2 mm, print_resolution: 0.4 mm, grid_points: 12}}
objective:
  weights: {{S: 0.1, C: 0, A: 1, W: 0.1, R: 0, T: 0.01, V: 0.01, K: 0.1}}
  volume_limit: 200 cm^3
evaluation: {{n_trials: 2, seed: 1, timestep: 1 ms, solver_iterations: 50,
             lift_distance: 50 mm, motion_distance: 0 mm, hold_time: 0.2 s}}
"""


#: The search stage's cutout tasks, each with its dense reference grid: per free variable
#: (lower, upper, points) in SI units, 4 x 5 x 4 x 4 = 320 designs over the region the
#: good designs of the magnet lie in (the full box's edges score 0: caging, no slot).
SEARCH_GRIDS = {
    "magnet": (
        "tasks/magnet.yaml",
        {
            "d": (2.5e-3, 10e-3, 4),
            "w": (0.0, 5e-3, 5),
            "alpha1": (np.radians(30), np.radians(120), 4),
            "alpha2": (np.radians(30), np.radians(120), 4),
        },
    ),
    "pin": (
        "tasks/pin.yaml",
        {
            "d": (2.5e-3, 10e-3, 4),
            "w": (0.0, 5e-3, 5),
            "alpha1": (np.radians(30), np.radians(120), 4),
            "alpha2": (np.radians(30), np.radians(120), 4),
        },
    ),
}

#: Most trials per repeat of the trapezoid scene in the engine stage (its trials carry the
#: 300 mm motion sequence: ~10x a magnet trial); half the stage's ``n_trials`` below that.
ENGINE_TRAPEZOID_TRIALS = 8

GEAR_TASK = "tasks/bevel_gear.yaml"

NO_SKIP = ("evaluation.skip_cruise=false",)
"""Override that simulates every cruise in full: the "without cruise skipping" column."""

SMS_TASK = "tasks/trapezoid_eol.yaml"

#: Part-shaped scenes timed trial by trial (key: task); the trapezoid is the one the
#: ratio to the magnet trial is taken of.
PART_SHAPED_TASKS = {"trapezoid": SMS_TASK, "bevel_gear": GEAR_TASK}

#: Parts whose grasp planning is timed: (key, label, path relative to the repository or
#: "pybullet_data:" + path, units, support). The fast automated finger design method
#: publishes 22–122 s per part for its whole design process.
PLANNING_PARTS = (
    ("magnet", "magnet (tasks/)", "tasks/meshes/magnet.stl", "mm", False),
    ("trapezoid", "trapezoid (tasks/)", "tasks/meshes/trapezoid.stl", "mm", True),
    ("bevel_gear", "bevel gear (tasks/)", "tasks/meshes/bevel_gear.stl", "mm", True),
    ("mug", "mug (pybullet_data objects/)", "pybullet_data:objects/mug.urdf", None, False),
    ("lego", "lego brick (pybullet_data lego/)", "pybullet_data:lego/lego.urdf", None, False),
)

DEFAULT_TASK = "tasks/magnet.yaml"
_REPOSITORY = Path(__file__).resolve().parents[2]
_MB = 1024.0  # ru_maxrss and VmHWM are KiB on Linux


@dataclass(frozen=True)
class Measurement:
    """One row of the benchmark table.

    Parameters
    ----------
    name : str
        Row key in ``result["measurements"]``.
    label : str
        What the row measures, for the table.
    path : tuple of str
        Where the value is in the result dict.
    unit : str
        Unit of the displayed value.
    scale : float
        Displayed value = stored (SI) value × scale (e.g. 1000 for s → ms).
    digits : int
        Decimals shown.
    target : str or None
        Key of :data:`TARGETS` the value is held to.
    is_upper_bound : bool
        The value must be ≤ the target (True) or ≥ it (False).
    """

    name: str
    label: str
    path: tuple[str, ...]
    unit: str = ""
    scale: float = 1.0
    digits: int = 2
    target: str | None = None
    is_upper_bound: bool = True


MEASUREMENTS = (
    Measurement(
        "bare_start",
        "bare trial loop, start design",
        ("overhead", "start", "bare_loop", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "evaluator_start",
        "evaluator (1 worker), start design",
        ("overhead", "start", "evaluator", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "overhead_start",
        "evaluator overhead, start design",
        ("overhead", "start", "ratio"),
        "×",
        1.0,
        3,
        "overhead_ratio",
    ),
    Measurement(
        "bare_middle",
        "bare trial loop, slice middle",
        ("overhead", "slice_middle", "bare_loop", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "evaluator_middle",
        "evaluator (1 worker), slice middle",
        ("overhead", "slice_middle", "evaluator", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "overhead_middle",
        "evaluator overhead, slice middle",
        ("overhead", "slice_middle", "ratio"),
        "×",
        1.0,
        3,
        "overhead_ratio",
    ),
    Measurement(
        "throughput_1",
        "throughput, 1 worker",
        ("throughput", "1", "trials_per_s"),
        "trials/s",
        1.0,
        1,
    ),
    Measurement(
        "throughput_2",
        "throughput, 2 workers",
        ("throughput", "2", "trials_per_s"),
        "trials/s",
        1.0,
        1,
    ),
    Measurement(
        "speedup",
        "speed-up, 2 workers / 1",
        ("throughput", "speedup"),
        "×",
        1.0,
        2,
        "speedup",
        is_upper_bound=False,
    ),
    Measurement(
        "pool_start",
        "worker pool cold start (2 workers)",
        ("throughput", "2", "cold_start_s"),
        "s",
        1.0,
        2,
    ),
    Measurement(
        "optimization",
        "optimization end to end",
        ("optimization", "wall_time_s"),
        "s",
        1.0,
        1,
        "optimization_s",
    ),
    Measurement(
        "optimization_points",
        "optimization: evaluations (points)",
        ("optimization", "n_points"),
        "",
        1.0,
        0,
    ),
    Measurement(
        "optimization_designs",
        "optimization: designs simulated",
        ("optimization", "n_designs_simulated"),
        "",
        1.0,
        0,
    ),
    Measurement(
        "optimization_trials",
        "optimization: trials simulated",
        ("optimization", "n_trials_simulated"),
        "",
        1.0,
        0,
    ),
    Measurement("rss_process", "peak RSS, this process", ("peak_rss_mb", "process"), "MB", 1.0, 0),
    Measurement(
        "rss_worker", "peak RSS, largest worker", ("peak_rss_mb", "largest_child"), "MB", 1.0, 0
    ),
    Measurement(
        "rss_total",
        "peak RSS, process + workers",
        ("peak_rss_mb", "total"),
        "MB",
        1.0,
        0,
        "peak_rss_mb",
    ),
    Measurement(
        "planning_magnet",
        "grasp planning, magnet (tasks/)",
        ("planning", "magnet", "seconds"),
        "s",
        1.0,
        2,
        "planning_s",
    ),
    Measurement(
        "planning_trapezoid",
        "grasp planning, trapezoid (tasks/)",
        ("planning", "trapezoid", "seconds"),
        "s",
        1.0,
        2,
        "planning_s",
    ),
    Measurement(
        "planning_bevel_gear",
        "grasp planning, bevel gear (tasks/)",
        ("planning", "bevel_gear", "seconds"),
        "s",
        1.0,
        2,
        "planning_s",
    ),
    Measurement(
        "planning_mug",
        "grasp planning, mug (pybullet_data objects/)",
        ("planning", "mug", "seconds"),
        "s",
        1.0,
        2,
        "planning_s",
    ),
    Measurement(
        "planning_lego",
        "grasp planning, lego brick (pybullet_data lego/)",
        ("planning", "lego", "seconds"),
        "s",
        1.0,
        2,
        "planning_s",
    ),
    Measurement(
        "sms_stage",
        "SMS stage 1 (envelope + selection), trapezoid",
        ("sms", "stage_s"),
        "s",
        1.0,
        2,
        "sms_stage_s",
    ),
    Measurement(
        "sms_fingers",
        "SMS base + insert geometry, trapezoid",
        ("sms", "fingers_s"),
        "s",
        1.0,
        2,
    ),
    Measurement(
        "magnet_trial_skip",
        "magnet trial (lift, hold), cruise skipped",
        ("part_shaped", "skip", "magnet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "magnet_trial_full",
        "magnet trial (lift, hold), full cruise",
        ("part_shaped", "full", "magnet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "sms_trial_skip",
        "trapezoid SMS trial with motion, cruise skipped",
        ("part_shaped", "skip", "trapezoid", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "sms_trial_full",
        "trapezoid SMS trial with motion, full cruise",
        ("part_shaped", "full", "trapezoid", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "sms_trial_ratio_skip",
        "trapezoid SMS trial / magnet trial, cruise skipped",
        ("part_shaped", "skip", "ratio"),
        "×",
        1.0,
        2,
        "sms_trial_ratio",
    ),
    Measurement(
        "sms_trial_ratio_full",
        "trapezoid SMS trial / magnet trial, full cruise",
        ("part_shaped", "full", "ratio"),
        "×",
        1.0,
        2,
    ),
    Measurement(
        "gear_trial_skip",
        "bevel gear SMS trial with motion, cruise skipped",
        ("part_shaped", "skip", "bevel_gear", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "gear_trial_full",
        "bevel gear SMS trial with motion, full cruise",
        ("part_shaped", "full", "bevel_gear", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "sms_optimization_skip",
        "trapezoid stage 2 end to end, cruise skipped",
        ("part_shaped_end_to_end", "skip", "optimization_s"),
        "s",
        1.0,
        1,
        "sms_optimization_s",
    ),
    Measurement(
        "sms_optimization_full",
        "trapezoid stage 2 end to end, full cruise",
        ("part_shaped_end_to_end", "full", "optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "sms_baselines_skip",
        "trapezoid baselines end to end, cruise skipped",
        ("part_shaped_end_to_end", "skip", "baselines_s"),
        "s",
        1.0,
        1,
        "sms_baselines_s",
    ),
    Measurement(
        "sms_baselines_full",
        "trapezoid baselines end to end, full cruise",
        ("part_shaped_end_to_end", "full", "baselines_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "optimization_full",
        "magnet optimization end to end, full cruise",
        ("part_shaped_end_to_end", "full", "magnet_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "engine_magnet_pybullet",
        "pybullet per trial, magnet slice middle",
        ("engines", "magnet", "pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "engine_magnet_mujoco",
        "MuJoCo per trial, magnet slice middle",
        ("engines", "magnet", "mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "engine_magnet_ratio",
        "MuJoCo / pybullet per trial, magnet",
        ("engines", "magnet", "ratio"),
        "×",
        1.0,
        2,
        "engine_ratio",
    ),
    *(
        row
        for key in SEARCH_GRIDS
        for row in (
            Measurement(
                f"search_{key}_auto",
                f"{key}: auto search end to end",
                ("search", key, "auto_s"),
                "s",
                1.0,
                1,
            ),
            Measurement(
                f"search_{key}_coordinate",
                f"{key}: coordinate search end to end",
                ("search", key, "coordinate_s"),
                "s",
                1.0,
                1,
            ),
            Measurement(
                f"search_{key}_ratio",
                f"{key}: auto / coordinate wall time",
                ("search", key, "time_ratio"),
                "×",
                1.0,
                2,
                "search_time_ratio",
            ),
            Measurement(
                f"search_{key}_grid",
                f"{key}: best f of the 320-design grid",
                ("search", key, "grid_best_f"),
                "",
                1.0,
                4,
            ),
            Measurement(
                f"search_{key}_grid_above_coordinate",
                f"{key}: grid designs above the coordinate search's f",
                ("search", key, "grid_better_than_coordinate"),
                "",
                1.0,
                0,
            ),
            Measurement(
                f"search_{key}_chosen",
                f"{key}: auto search's chosen f",
                ("search", key, "auto_f"),
                "",
                1.0,
                4,
            ),
            Measurement(
                f"search_{key}_regret",
                f"{key}: regret (grid best - chosen)",
                ("search", key, "regret"),
                "",
                1.0,
                4,
                "search_regret",
            ),
        )
    ),
    Measurement(
        "engine_trapezoid_pybullet",
        "pybullet per trial, trapezoid SMS fingers",
        ("engines", "trapezoid", "pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "engine_trapezoid_mujoco",
        "MuJoCo per trial, trapezoid SMS fingers",
        ("engines", "trapezoid", "mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "engine_trapezoid_ratio",
        "MuJoCo / pybullet per trial, trapezoid",
        ("engines", "trapezoid", "ratio"),
        "×",
        1.0,
        2,
    ),
    Measurement(
        "foreign_part_first_evaluation",
        f"first evaluation of {FOREIGN_PART}, cold cache",
        ("foreign_part", "first_evaluation_s"),
        "s",
        1.0,
        1,
        "foreign_part_s",
    ),
    Measurement(
        "foreign_part_memory",
        "its largest process (an upper bound)",
        ("foreign_part", "largest_process_mb"),
        "MB",
        1.0,
        0,
    ),
)


@dataclass
class _Context:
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
    # Per sample, the peak RSS (VmHWM, KiB) of each live worker.
    children_peaks_kib: list[list[int]] = field(default_factory=list)


# ---------------------------------------------------------------------------------------
# Stages: each returns sections of the result


def _stage_overhead(ctx: _Context) -> dict:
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


def _overhead_of(ctx: _Context, executor: Executor, design) -> dict:
    specs = Evaluator(ctx.task, executor, n_trials=ctx.n_trials).specs(design)
    bare, evaluated = [], []
    for _ in range(ctx.repeats):
        bare.append(_seconds(run_trials, specs) / len(specs))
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


def _stage_throughput(ctx: _Context) -> dict:
    """Trials/s of one coordinate-search slice evaluated at once, 1 and 2 workers."""
    task = ctx.task
    designs = first_slice_designs(task)
    section: dict[str, Any] = {
        "n_designs": len(designs),
        "varied": task.free[0].name if task.free else None,
    }
    for n_jobs in (1, 2):
        _shutdown_worker_pool()  # a cold pool, so its start-up is measured
        with Executor(n_jobs=n_jobs) as executor:
            warm_up = Evaluator(task, executor, n_trials=max(1, 2 * n_jobs - 1)).specs(task.design)
            # One trial per chunk, so every worker starts and imports pybullet.
            cold = _seconds(executor.map, run_trials, warm_up)
            warm = _seconds(executor.map, run_trials, warm_up)
            rates, simulation, n_simulated = [], [], 0
            for _ in range(ctx.repeats):
                evaluator = Evaluator(task, executor, n_trials=ctx.n_trials)
                start = time.perf_counter()
                evaluations = evaluator.evaluate_many(designs)
                seconds = time.perf_counter() - start
                n_simulated = evaluator.n_trials_simulated
                rates.append(n_simulated / seconds)
                simulation.append(sum(r.wall_time for e in evaluations for r in e.records))
            ctx.children_peaks_kib.append(_live_children_peaks_kib())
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


def _stage_optimization(ctx: _Context) -> dict:
    """The task's optimization, end to end, into a fresh temporary store."""
    _shutdown_worker_pool()  # end to end includes starting the workers
    start = time.perf_counter()
    task = load_task(ctx.task_path, list(ctx.optimization_overrides))
    with tempfile.TemporaryDirectory(prefix="gripopt-bench-") as directory:
        root = Path(directory)
        with Executor() as executor, Store(root) as store:
            evaluator = Evaluator(task, executor)
            summary = run_optimization(task, evaluator, store, root)
            n_jobs = executor.n_jobs
            trials_per_design = evaluator.trial_count(1)
            ctx.children_peaks_kib.append(_live_children_peaks_kib())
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


def _stage_planning(ctx: _Context) -> dict:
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
            path = _REPOSITORY / where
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


def _stage_sms(ctx: _Context) -> dict:
    """SMS stage 1 of the trapezoid task (envelope + selection), then its fingers."""
    from gripopt.evaluation.fingers import FingerBuilder

    task = load_task(_REPOSITORY / SMS_TASK)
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


#: The part-shaped stage's scenes whose per-trial ratio is a target: timed every repeat.
RATIO_SCENES = ("magnet", "trapezoid")


def stage_one_specs(task_path: str | Path, n_trials: int, overrides: Sequence[str] = ()) -> list:
    """Trial specs of stage 1's SMS design (B*, t*) of a task: ``n_trials`` spread evenly
    over its trial set (every variant), as the part-shaped stage times them.

    Parameters
    ----------
    task_path : str or Path
        The task's YAML file; a relative path is the repository's (``tasks/...``).
    n_trials : int
        How many specs; all of them when the set has fewer.
    overrides : sequence of str
        Task field overrides, e.g. ``["finger.family=nominal_cut"]``.

    Returns
    -------
    list of TrialSpec
        In the trial set's order (the measurement scripts of ``benchmarks/`` use them).
    """
    task = load_task(_REPOSITORY / task_path, list(overrides))
    with Executor(n_jobs=1) as executor:
        evaluator = Evaluator(task, executor)
        selection = evaluator.fingers.stage.selection
        specs = evaluator.specs(task.design.with_values({"B": selection.B, "t": selection.t}))
    picks = np.unique(np.linspace(0, len(specs) - 1, min(n_trials, len(specs))).round())
    return [specs[int(i)] for i in picks]


def _stage_part_shaped(ctx: _Context) -> dict:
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


def _stage_part_shaped_end_to_end(ctx: _Context) -> dict:
    """Stage 2 and the baselines of the trapezoid, and the magnet's optimization, end to
    end into fresh stores, with and without cruise skipping (all cores)."""
    section: dict[str, Any] = {}
    for mode, skip_overrides in (("skip", ()), ("full", NO_SKIP)):
        trapezoid = (_REPOSITORY / SMS_TASK, [*ctx.part_shaped_overrides, *skip_overrides])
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
    _shutdown_worker_pool()
    start = time.perf_counter()
    task = load_task(task_path, list(overrides))
    with (
        tempfile.TemporaryDirectory(prefix="gripopt-bench-") as directory,
        Executor() as executor,
        Store(Path(directory)) as store,
    ):
        result = job(task, Evaluator(task, executor), store, Path(directory))
    return time.perf_counter() - start, result


#: The slot's variables of ``sms_cutout`` in :data:`FOREIGN_PART_TASK`.
FOREIGN_PART_SLOT = """\
  d: {min: 0 mm, max: 4 mm, start: 1 mm}
  w: {min: 0 mm, max: 4 mm, start: 0 mm}
  alpha1: {min: 0 deg, max: 180 deg, start: 90 deg}
  alpha2: {min: 0 deg, max: 180 deg, start: 90 deg}
"""


def foreign_part_task(name: str, directory: Path, family: str = "sms_cutout") -> Path:
    """Write ``pybullet_data``'s object ``name`` ("random_urdfs/123", the folder of an
    object and its OBJ, or an OBJ file such as "objects/mug.obj") as ``part.stl``
    (centred, largest extent 40 mm, in mm) and :data:`FOREIGN_PART_TASK` for ``family``
    ("sms" or "sms_cutout") beside it into ``directory``; return the task's path."""
    from gripopt.sim import pybullet_data_path

    data = Path(pybullet_data_path())
    path = data / name if name.endswith(".obj") else data / name / f"{Path(name).name}.obj"
    mesh = trimesh.load(path, force="mesh")
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    mesh.apply_scale(40.0 / mesh.extents.max())
    mesh.export(directory / "part.stl")
    task_path = directory / f"foreign_part_{family}.yaml"
    slot = FOREIGN_PART_SLOT if family == "sms_cutout" else ""
    task_path.write_text(FOREIGN_PART_TASK.format(family=family, slot=slot))
    return task_path


def _stage_foreign_part(ctx: _Context) -> dict:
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
        evaluation = json_module.loads((Path(directory) / "evaluation.json").read_text())
    return {
        "foreign_part": {
            "part": ctx.foreign_part,
            "first_evaluation_s": seconds,
            "n_trials": evaluation["n_trials"],
            "collision_model": evaluation["collision_model"],
            "largest_process_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / _MB,
        }
    }


def _stage_search(ctx: _Context) -> dict:
    """The auto search against the coordinate search (end to end, each into a fresh
    store, cold pools, alternately) and against the best of a dense grid evaluated on
    the same trial set (kept in ``$GRIPOPT_CACHE/bench-grid``: the grid is the same from
    one bench to the next while the code is)."""
    import itertools

    from gripopt.geometry.part import cache_dir
    from gripopt.jobs.optimize import run_optimization
    from gripopt.search.run import StoredEvaluations

    section = {}
    for key, (task_path, grid) in ctx.search_grids.items():
        path = _resolve_task_path(task_path)
        overrides = list(ctx.optimization_overrides)
        row = {}
        for method in ("coordinate", "auto"):
            seconds, summary = _end_to_end(
                run_optimization, path, [*overrides, f"optimizer.method={method}"]
            )
            row[f"{method}_s"] = seconds
            row[f"{method}_f"] = summary.best_point.objective
            row[f"{method}_values"] = dict(summary.best_point.values)
            row[f"{method}_trials"] = summary.n_trials_simulated
        task = load_task(path, overrides)
        names = list(grid)
        axes = [np.linspace(low, high, n) for low, high, n in grid.values()]
        designs = [dict(zip(names, map(float, values))) for values in itertools.product(*axes)]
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


def _stage_engines(ctx: _Context) -> dict:
    """Bare per-trial cost of each engine on the same specs, interleaved, best of the
    repeats: the magnet's slice middle and the trapezoid's SMS fingers."""
    from gripopt.evaluation.fingers import FingerBuilder

    magnet = first_slice_designs(ctx.task)
    scenes = {
        "magnet": Evaluator(ctx.task, Executor(n_jobs=1), n_trials=ctx.n_trials).specs(
            magnet[len(magnet) // 2]
        )
    }
    trapezoid = load_task(_REPOSITORY / SMS_TASK, list(ctx.part_shaped_overrides))
    selection = FingerBuilder(trapezoid).stage.selection
    design = trapezoid.design.with_values({"B": selection.B, "t": selection.t})
    scenes["trapezoid"] = Evaluator(trapezoid, Executor(n_jobs=1)).specs(design)[
        : max(1, min(ENGINE_TRAPEZOID_TRIALS, ctx.n_trials // 2))
    ]
    section = {}
    for scene, specs in scenes.items():
        times: dict[str, list[float]] = {"pybullet": [], "mujoco": []}
        for _ in range(ctx.repeats):
            for engine in times:
                times[engine].append(_seconds(run_trials, specs, engine) / len(specs))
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


@dataclass(frozen=True)
class Stage:
    """A named part of the benchmark: ``run(context)`` returns sections of the result."""

    name: str
    label: str
    run: Callable[[_Context], dict]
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
)


# ---------------------------------------------------------------------------------------
# The benchmark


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
    if n_trials < 1:
        raise ValueError(f"The 'n_trials' parameter of run_bench must be ≥ 1. Got {n_trials}.")
    if repeats < 1:
        raise ValueError(f"The 'repeats' parameter of run_bench must be ≥ 1. Got {repeats}.")
    if n_part_trials < 1:
        raise ValueError(
            f"The 'n_part_trials' parameter of run_bench must be ≥ 1. Got {n_part_trials}."
        )
    unknown = sorted(set(stages or ()) - {stage.name for stage in STAGES})
    if unknown:
        raise ValueError(
            f"The 'stages' parameter of run_bench must name stages of "
            f"{[stage.name for stage in STAGES]}. Got {unknown}."
        )
    path = _resolve_task_path(task_path)
    ctx = _Context(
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
        start, cpu_start = time.perf_counter(), _cpu_seconds()
        result.update(stage.run(ctx))
        result["stages"].append(
            {
                "name": stage.name,
                "label": stage.label,
                "seconds": time.perf_counter() - start,
                # CPU time of this (coordinating) process: with workers, what does not
                # run in parallel.
                "process_cpu_s": _cpu_seconds() - cpu_start,
            }
        )
    ctx.progress("peak memory")
    result["peak_rss_mb"] = peak_rss_mb(ctx.children_peaks_kib)
    result["machine"]["load_average_end"] = _load_average()
    result["targets"] = dict(TARGETS)
    result["measurements"] = measurement_rows(result)
    result["pass"] = pass_flags(result["measurements"])
    result["all_pass"] = all(result["pass"].values())
    return result


@dataclass(frozen=True, repr=False)
class BenchResult(JobResult):
    """The figures of one benchmark run (docs/performance.md) and the files written."""

    figures: dict  # the JSON-serialisable result of run_bench
    files: tuple[Path, ...] = ()

    @property
    def measurements(self) -> list[dict]:
        """The table's rows: name, label, value (SI: s, trials/s, MB, ratios), unit,
        display, target, ok."""
        return self.figures["measurements"]

    @property
    def passed(self) -> dict[str, bool]:
        """A flag per target measured (:data:`TARGETS`): True when every row held to it
        meets it."""
        return self.figures["pass"]

    @property
    def all_pass(self) -> bool:
        """Every target measured is met."""
        return self.figures["all_pass"]

    def json_text(self) -> str:
        """The figures as JSON (``--json``)."""
        return json_module.dumps(self.figures, indent=1) + "\n"

    def markdown(self) -> str:
        """The measurements as a markdown table (``--markdown``), for docs/performance.md."""
        return format_markdown(self.figures)

    def summary(self, markdown: bool = False) -> str:
        """The measurements as a plain-text table (a markdown table with ``markdown``)."""
        return self.markdown() if markdown else format_table(self.figures)

    def write(self, out) -> list[Path]:
        """Write the figures as JSON to ``out`` (a ``.md`` path: the markdown table);
        when the write fails, the text is kept in a temporary file and the error says
        where. Returns the path."""
        path = checked_output_file(out, "--json")
        text = self.markdown() if path.suffix.lower() == ".md" else self.json_text()
        write_or_rescue(path, text, "--json")
        return [path]

    def tables(self) -> dict[str, list[dict]]:
        """``measurements``: the table's rows; ``stages``: wall and CPU time of each
        stage, s."""
        return {"measurements": list(self.measurements), "stages": list(self.figures["stages"])}


class _StageProgress:
    """run_bench's ``progress(label)`` at the start of each stage as the jobs'
    ``progress(label, 0, 1)`` at its start and ``progress(label, 1, 1)`` at its end."""

    def __init__(self, progress: Progress):
        self.progress, self.current = progress, None

    def __call__(self, label: str) -> None:
        self.finish()
        self.current = label
        self.progress(label, 0, 1)

    def finish(self) -> None:
        if self.current is not None:
            self.progress(self.current, 1, 1)
            self.current = None


def bench(
    task=DEFAULT_TASK,
    *,
    trials: int = 40,
    part_trials: int = 8,
    with_optimization: bool = True,
    json=None,
    repeats: int = 3,
    optimization_overrides: Sequence[str] = (),
    part_shaped_overrides: Sequence[str] = (),
    part_shaped_tasks: dict[str, str] | None = None,
    search_grids: dict[str, tuple] | None = None,
    stages: Sequence[str] | None = None,
    progress: Progress | None = None,
) -> BenchResult:
    """Measure the performance figures of docs/performance.md side by side in one run.

    The bare trial loop against the evaluator's per-trial cost, throughput on 1 and 2
    workers, the task's optimization end to end, grasp planning per part, SMS stage 1,
    part-shaped finger trials and the trapezoid's stage 2 and baselines with and without
    cruise skipping, pybullet against MuJoCo, and peak memory. Takes minutes; timings
    are of this machine, now.

    Parameters
    ----------
    task : path
        The task to measure on; a relative path not found from the working directory is
        looked up in the repository (default the bundled ``tasks/magnet.yaml``).
    trials : int
        Perturbed trials per measurement (``--trials``), 1 to 100000.
    part_trials : int
        Trapezoid and bevel-gear trials timed per cruise mode (``--part-trials``).
    with_optimization : bool
        Also run the end-to-end stages (optimizations, baselines); False is
        ``--no-optimization``.
    json : path, optional
        Write the figures as JSON (``--json``), or as the markdown table of
        ``docs/performance.md`` when the path ends in ``.md``; checked before the work.
    repeats : int
        Repeats of each timed measurement (the best is reported).
    optimization_overrides, part_shaped_overrides : sequence of str
        ``dotted.key=value`` overrides of the magnet optimization and of the trapezoid's
        end-to-end runs (the tests shrink them).
    part_shaped_tasks : dict, optional
        The part-shaped scenes timed per trial (key -> task path), default
        :data:`PART_SHAPED_TASKS`; must include "trapezoid".
    search_grids : dict, optional
        The search stage's cutout tasks and their reference grids, default
        :data:`SEARCH_GRIDS` (key -> (task path, {variable: (lower, upper, points)})).
    stages : sequence of str, optional
        Run only these stages (``--stage``, names of :data:`STAGES`); default all.
    progress : callable, optional
        ``progress(stage, 0, 1)`` as each stage starts, ``progress(stage, 1, 1)`` as it
        ends (``stage`` its label).

    Returns
    -------
    BenchResult
        ``figures`` (times in s, rates in trials/s, memory in MB), ``measurements``,
        ``all_pass``; ``summary()`` the table, ``write(out)`` the JSON.

    Examples
    --------
    >>> import gripopt
    >>> figures = gripopt.bench(trials=20, with_optimization=False, json="bench.json")
    >>> figures.passed
    """
    from gripopt.task import (
        Evaluation,
        choice,
        declared_field,
        integer,
        option_value,
        read_input_text,
    )

    option_value("--trials", trials, declared_field(Evaluation, "n_trials"))
    names = [stage.name for stage in STAGES]
    for name in stages or ():
        option_value("--stage", name, choice(names[0], names))
    option_value("--part-trials", part_trials, integer(8, 1))
    json_path = checked_output_file(json, "--json")
    read_input_text(_resolve_task_path(task), "task file")  # a missing task fails now
    progress_lines = _StageProgress(progress or (lambda what, done, total: None))
    figures = run_bench(
        task,
        n_trials=trials,
        repeats=repeats,
        with_optimization=with_optimization,
        optimization_overrides=optimization_overrides,
        progress=progress_lines,
        n_part_trials=part_trials,
        part_shaped_overrides=part_shaped_overrides,
        part_shaped_tasks=part_shaped_tasks,
        search_grids=search_grids,
        stages=stages,
    )
    progress_lines.finish()
    result = BenchResult(figures)
    if json_path is None:
        return result
    return BenchResult(figures, tuple(result.write(json_path)))


def first_slice_designs(task: Task) -> list:
    """One slice of the coordinate search: the first free variable over its grid."""
    if not task.free:
        return [task.design]
    bound = task.free[0]
    grid = np.linspace(bound.lower, bound.upper, task.optimizer.n_points)
    return [task.design.with_values({bound.name: float(value)}) for value in grid]


def machine() -> dict:
    """Where the benchmark ran: cores, platform, versions, date, load."""
    return {
        "cpu_count": os.cpu_count(),
        "usable_cores": default_jobs(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "implementation": sys.implementation.name,
        "pybullet": _version("pybullet"),
        "numpy": np.__version__,
        "joblib": _version("joblib"),
        "date": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "load_average_start": _load_average(),
    }


def peak_rss_mb(children_peaks_kib: Sequence[Sequence[int]] = ()) -> dict:
    """Peak resident memory (MB) of this process and of its worker processes.

    ``children_peaks_kib`` holds samples taken while the workers ran, each the live
    workers' own peaks (``VmHWM``, KiB): the largest worker is the largest of them, the
    workers' total the largest sum of one sample. Where ``/proc`` is missing (no
    samples), both come from ``ru_maxrss`` of RUSAGE_CHILDREN, the largest child reaped
    so far (the worker pool is shut down first), once per usable core for the total.
    That is an upper bound: a forked child's ``ru_maxrss`` counts the parent's memory it
    held before it executed the worker, so every worker reads at least as large as this
    process was when the pool started.
    """
    _shutdown_worker_pool()
    process = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / _MB
    largest_child = max((max(sample, default=0) for sample in children_peaks_kib), default=0) / _MB
    workers = max((sum(sample) for sample in children_peaks_kib), default=0) / _MB
    if workers == 0.0:
        largest_child = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / _MB
        workers = largest_child * default_jobs()
    return {
        "process": process,
        "largest_child": largest_child,
        "workers": workers,
        "total": process + workers,
    }


def measurement_rows(result: dict) -> list[dict]:
    """The table's rows: every :data:`MEASUREMENTS` entry whose value the result holds."""
    rows = []
    for m in MEASUREMENTS:
        value = _lookup(result, m.path)
        if value is None:
            continue
        target = None if m.target is None else result.get("targets", TARGETS)[m.target]
        ok = None
        if target is not None:
            ok = bool(value <= target) if m.is_upper_bound else bool(value >= target)
        rows.append(
            {
                "name": m.name,
                "label": m.label,
                "value": value,
                "unit": m.unit,
                "display": _display(value, m),
                "target_name": m.target,
                "target": target,
                "target_display": _target_display(target, m),
                "ok": ok,
            }
        )
    return rows


def pass_flags(rows: Sequence[dict]) -> dict[str, bool]:
    """A flag per target measured: True when every row held to it meets it."""
    flags: dict[str, bool] = {}
    for row in rows:
        if row["ok"] is not None:
            flags[row["target_name"]] = flags.get(row["target_name"], True) and row["ok"]
    return flags


# ---------------------------------------------------------------------------------------
# Tables


def format_table(result: dict) -> str:
    """The measurements as a plain-text table (measurement, value, target, ok)."""
    header = ("measurement", "value", "target", "ok")
    lines = [header] + [_cells(row) for row in _rows(result)]
    widths = [max(len(line[i]) for line in lines) for i in range(len(header))]
    text = [_caption(result), ""]
    for i, line in enumerate(lines):
        text.append(
            "  ".join(
                cell.rjust(width) if column == 1 else cell.ljust(width)
                for column, (cell, width) in enumerate(zip(line, widths))
            ).rstrip()
        )
        if i == 0:
            text.append("  ".join("-" * width for width in widths))
    return "\n".join(text) + "\n"


def format_markdown(result: dict) -> str:
    """The measurements as a markdown table, for ``docs/performance.md``."""
    text = [_caption(result), "", "| measurement | value | target | ok |", "|---|---:|---|---|"]
    text += ["| " + " | ".join(_cells(row)) + " |" for row in _rows(result)]
    return "\n".join(text) + "\n"


def _rows(result: dict) -> list[dict]:
    return result.get("measurements") or measurement_rows(result)


def _cells(row: dict) -> tuple[str, str, str, str]:
    ok = "" if row["ok"] is None else ("yes" if row["ok"] else "NO")
    return row["label"], row["display"], row["target_display"], ok


def _caption(result: dict) -> str:
    m = result.get("machine", {})
    load = m.get("load_average_start")
    load_text = "" if load is None else f", load {load[0]:.2f}"
    return (
        f"gripopt bench, {m.get('date', '?')}: {m.get('cpu_count', '?')} cores, "
        f"{m.get('platform', '?')}, Python {m.get('python', '?')}, "
        f"pybullet {m.get('pybullet', '?')}, numpy {m.get('numpy', '?')}{load_text}"
    )


def _display(value: float, m: Measurement) -> str:
    number = f"{value * m.scale:,.{m.digits}f}"
    return f"{number} {m.unit}".strip() if m.unit not in ("", "×") else number + m.unit


def _target_display(target: float | None, m: Measurement) -> str:
    if target is None:
        return ""
    sign = "≤" if m.is_upper_bound else "≥"
    number = f"{target * m.scale:g}"
    return f"{sign} {number}{m.unit}" if m.unit == "×" else f"{sign} {number} {m.unit}"


# ---------------------------------------------------------------------------------------
# Helpers


def _seconds(function: Callable, *args) -> float:
    """Wall time (s) of one call."""
    start = time.perf_counter()
    function(*args)
    return time.perf_counter() - start


def _cpu_seconds() -> float:
    """User + system CPU time (s) of this process so far."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def _lookup(document: dict, path: tuple[str, ...]) -> Any:
    for key in path:
        if not isinstance(document, dict) or key not in document:
            return None
        document = document[key]
    return document


def _resolve_task_path(task_path: str | Path) -> Path:
    path = Path(task_path)
    if not path.exists() and not path.is_absolute() and (_REPOSITORY / path).exists():
        return _REPOSITORY / path
    return path


def _version(distribution: str) -> str | None:
    try:
        return importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return None


def _load_average() -> list[float] | None:
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except OSError:
        return None


def _shutdown_worker_pool() -> None:
    """Stop joblib's reusable loky workers (and reap them, for RUSAGE_CHILDREN)."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)


def _live_children_peaks_kib() -> list[int]:
    """The peak RSS (VmHWM, KiB) of each of this process's live children; none without
    /proc."""
    peaks = []
    for pid in _children_pids():
        try:
            status = Path(f"/proc/{pid}/status").read_text()
        except OSError:  # exited meanwhile
            continue
        peaks += [int(line.split()[1]) for line in status.splitlines() if line.startswith("VmHWM:")]
    return peaks


def _children_pids() -> list[int]:
    pids: list[int] = []
    try:
        for task in Path("/proc/self/task").iterdir():
            pids += [int(p) for p in (task / "children").read_text().split()]
    except OSError:
        return []
    return pids
