"""The benchmark's table: its rows (where each value is in the result, its unit, the
target it is held to), the targets, the pass flags, and the table as plain text and as
markdown (``docs/performance.md``).

A new figure of ``gripopt bench`` is a stage writing a section of the result
(``_bench_stages.py``) plus its rows in :data:`MEASUREMENTS` here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from _scenes import FOREIGN_PART, SEARCH_GRIDS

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
    "protocol_ratio": 0.6,  # a candidate protocol's end-to-end time / today's, same run
}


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
    Measurement(
        "protocol_magnet_optimization_today",
        "magnet optimization end to end (coordinate search), today's protocol",
        ("protocol", "today", "magnet_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_magnet_optimization_candidate",
        "magnet optimization end to end (coordinate search), candidate protocol",
        ("protocol", "candidate", "magnet_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_magnet_optimization_ratio",
        "magnet optimization end to end (coordinate search), candidate / today",
        ("protocol", "ratios", "magnet_optimization_s"),
        "×",
        1.0,
        2,
        "protocol_ratio",
    ),
    Measurement(
        "protocol_sms_optimization_today",
        "trapezoid stage 2 end to end, today's protocol",
        ("protocol", "today", "sms_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_sms_optimization_candidate",
        "trapezoid stage 2 end to end, candidate protocol",
        ("protocol", "candidate", "sms_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_sms_optimization_ratio",
        "trapezoid stage 2 end to end, candidate / today",
        ("protocol", "ratios", "sms_optimization_s"),
        "×",
        1.0,
        2,
        "protocol_ratio",
    ),
    Measurement(
        "protocol_sms_baselines_today",
        "trapezoid baselines end to end, today's protocol",
        ("protocol", "today", "sms_baselines_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_sms_baselines_candidate",
        "trapezoid baselines end to end, candidate protocol",
        ("protocol", "candidate", "sms_baselines_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_sms_baselines_ratio",
        "trapezoid baselines end to end, candidate / today",
        ("protocol", "ratios", "sms_baselines_s"),
        "×",
        1.0,
        2,
        "protocol_ratio",
    ),
    Measurement(
        "protocol_gear_baselines_today",
        "bevel gear baselines end to end, today's protocol",
        ("protocol", "today", "gear_baselines_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_gear_baselines_candidate",
        "bevel gear baselines end to end, candidate protocol",
        ("protocol", "candidate", "gear_baselines_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_gear_baselines_ratio",
        "bevel gear baselines end to end, candidate / today",
        ("protocol", "ratios", "gear_baselines_s"),
        "×",
        1.0,
        2,
        None,
    ),
    Measurement(
        "protocol_hybrid_optimization_today",
        "six-variable run (trapezoid, sms_cutout) end to end, today's protocol",
        ("protocol", "today", "hybrid_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_hybrid_optimization_candidate",
        "six-variable run (trapezoid, sms_cutout) end to end, candidate protocol",
        ("protocol", "candidate", "hybrid_optimization_s"),
        "s",
        1.0,
        1,
    ),
    Measurement(
        "protocol_hybrid_optimization_ratio",
        "six-variable run (trapezoid, sms_cutout) end to end, candidate / today",
        ("protocol", "ratios", "hybrid_optimization_s"),
        "×",
        1.0,
        2,
        None,
    ),
    Measurement(
        "protocol_magnet_pybullet_today_steps",
        "pybullet steps per trial, magnet, today's protocol",
        ("protocol", "today", "magnet_pybullet", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_magnet_pybullet_today_ms",
        "pybullet per trial, magnet, today's protocol",
        ("protocol", "today", "magnet_pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_magnet_pybullet_candidate_steps",
        "pybullet steps per trial, magnet, candidate protocol",
        ("protocol", "candidate", "magnet_pybullet", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_magnet_pybullet_candidate_ms",
        "pybullet per trial, magnet, candidate protocol",
        ("protocol", "candidate", "magnet_pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_magnet_mujoco_today_steps",
        "MuJoCo steps per trial, magnet, today's protocol",
        ("protocol", "today", "magnet_mujoco", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_magnet_mujoco_today_ms",
        "MuJoCo per trial, magnet, today's protocol",
        ("protocol", "today", "magnet_mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_magnet_mujoco_candidate_steps",
        "MuJoCo steps per trial, magnet, candidate protocol",
        ("protocol", "candidate", "magnet_mujoco", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_magnet_mujoco_candidate_ms",
        "MuJoCo per trial, magnet, candidate protocol",
        ("protocol", "candidate", "magnet_mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_trapezoid_pybullet_today_steps",
        "pybullet steps per trial, trapezoid, today's protocol",
        ("protocol", "today", "trapezoid_pybullet", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_trapezoid_pybullet_today_ms",
        "pybullet per trial, trapezoid, today's protocol",
        ("protocol", "today", "trapezoid_pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_trapezoid_pybullet_candidate_steps",
        "pybullet steps per trial, trapezoid, candidate protocol",
        ("protocol", "candidate", "trapezoid_pybullet", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_trapezoid_pybullet_candidate_ms",
        "pybullet per trial, trapezoid, candidate protocol",
        ("protocol", "candidate", "trapezoid_pybullet", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_trapezoid_mujoco_today_steps",
        "MuJoCo steps per trial, trapezoid, today's protocol",
        ("protocol", "today", "trapezoid_mujoco", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_trapezoid_mujoco_today_ms",
        "MuJoCo per trial, trapezoid, today's protocol",
        ("protocol", "today", "trapezoid_mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
    Measurement(
        "protocol_trapezoid_mujoco_candidate_steps",
        "MuJoCo steps per trial, trapezoid, candidate protocol",
        ("protocol", "candidate", "trapezoid_mujoco", "steps"),
        "steps",
        1.0,
        0,
    ),
    Measurement(
        "protocol_trapezoid_mujoco_candidate_ms",
        "MuJoCo per trial, trapezoid, candidate protocol",
        ("protocol", "candidate", "trapezoid_mujoco", "seconds_per_trial"),
        "ms/trial",
        1000.0,
        1,
    ),
)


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


def _lookup(document: dict, path: tuple[str, ...]) -> Any:
    for key in path:
        if not isinstance(document, dict) or key not in document:
            return None
        document = document[key]
    return document
