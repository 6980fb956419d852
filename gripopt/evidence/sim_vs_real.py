"""Sim-vs-real comparison: offset sweeps, outcome fractions, filtered success, agreement.

The cutout paper (§4) validates the simulation by grasping the part with the reference
grasp offset along one axis at a time (y, z, Rx, Ry, Rz), in simulation and on the real
gripper, and comparing the outcome per offset: raw (Fig. 6, stacked bars of success /
misaligned / failure) and after a median filter with windows of 1 mm (linear) and 2°
(angular) (Fig. 7, the probability of success). This module holds the numerics: the
sweep trial set the evaluator simulates, the per-offset outcome table, the real trials
CSV reader (format in ``docs/real_trials.md``), the median filter, the 50 % crossings and
the agreement measures. Pure numpy; everything is SI (m, rad).
"""

from __future__ import annotations

import csv
import difflib
import math
import os
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import AXES, TrialSet
from gripopt.common.units import UNITS
from gripopt.task import TaskError, read_input_text

#: Outcomes of a grasp as the comparison counts them (the real gripper cannot tell an
#: interference from a failure, so simulated ``interference`` counts as ``failure``).
OUTCOMES = ("success", "misaligned", "failure")

#: Simulated trial statuses → comparison outcome; ``invalid`` trials are left out.
OUTCOME_OF_STATUS = {
    "success": "success",
    "misaligned": "misaligned",
    "failure": "failure",
    "interference": "failure",
    "invalid": None,
}

#: The cutout paper's median filter windows (§4.2): 1 mm linear, 2° angular; SI.
PAPER_WINDOWS = {"length": 1e-3, "angle": math.radians(2.0)}

#: Offsets closer than this (m or rad) are the same offset. Offsets read from a CSV in
#: mm and offsets built as step·k differ in the last bits; a nanometre (nanoradian) is far
#: below anything a gripper resolves and far above floating-point noise.
OFFSET_RESOLUTION = 1e-9

#: Bad rows listed in one RealTrialsError before the rest are only counted.
MAX_PROBLEMS = 10

_REQUIRED_COLUMNS = ("axis", "offset", "unit", "outcome")
_OPTIONAL_COLUMNS = ("rotation_error_close", "rotation_error_motion", "trial_id", "notes")
_ANGLE_COLUMNS = ("rotation_error_close", "rotation_error_motion")
_HEADER_UNIT = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[\s*([^\[\]]*?)\s*\])?\s*$")


def axis_dimension(axis: str) -> str:
    """``"length"`` for x, y, z and ``"angle"`` for Rx, Ry, Rz."""
    if axis not in AXES:
        raise ValueError(f"The 'axis' must be one of {', '.join(AXES)}. Got {axis!r} instead.")
    return "length" if axis in AXES[:3] else "angle"


def paper_window(axis: str) -> float:
    """The cutout paper's median filter window for ``axis``: 1 mm or 2°, in m or rad."""
    return PAPER_WINDOWS[axis_dimension(axis)]


# --------------------------------------------------------------------------- sweep set


@dataclass(frozen=True, eq=False)
class SweepTrialSet(TrialSet):
    """A :class:`~gripopt.common.perturb.TrialSet` that remembers which axis each trial sweeps.

    The zero offset of every axis is an all-zero δ, so the axis cannot be read back from
    ``deltas``; it is stored alongside. Being a TrialSet, it goes straight into
    ``Evaluator.specs(design, trials)`` and ``Evaluator.records(trials, results)``.
    """

    axis_of_trial: np.ndarray  # (n,) str, "" for the references
    offsets: np.ndarray  # (n,) float, m or rad, the offset along axis_of_trial


def sweep_offsets(half_range: float, step: float) -> np.ndarray:
    """The offsets of one swept axis: every multiple of ``step`` within ±``half_range``.

    The grid is built from 0 outward (``step·k`` for integer k with ``|step·k| ≤
    half_range``), so it always holds 0 and is symmetric; it holds both ends exactly when
    ``half_range`` is a multiple of ``step``.

    Parameters
    ----------
    half_range : float, m or rad
        Largest offset, ≥ 0.
    step : float, m or rad
        Spacing, > 0.

    Returns
    -------
    (2k + 1,) float, m or rad
        Ascending offsets.
    """
    if not (math.isfinite(half_range) and half_range >= 0):
        raise ValueError(f"The 'half_range' must be a finite float ≥ 0. Got {half_range!r}.")
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"The 'step' must be a finite float > 0. Got {step!r} instead.")
    # the small slack keeps 0.003 / 0.0005 = 5.999999... from dropping the end point
    k = math.floor(half_range / step + 1e-9)
    return step * np.arange(-k, k + 1, dtype=float)


def sweep_trial_set(
    axes: Sequence[str],
    ranges: Mapping[str, float],
    steps: Mapping[str, float],
    n_variants: int = 1,
    seed: int = 0,
) -> SweepTrialSet:
    """One-axis-at-a-time offset sweep, as the cutout paper's §4 experiments.

    Parameters
    ----------
    axes : sequence of str
        Swept axes, each one of x, y, z, Rx, Ry, Rz (the paper: y, z, Rx, Ry, Rz).
    ranges : dict[str, float], m or rad
        Half-range per swept axis.
    steps : dict[str, float], m or rad
        Step per swept axis.
    n_variants : int, default 1
        Part variants; every variant gets the same offsets (docs/concepts.md).
    seed : int, default 0
        Recorded in the trial set (the sweep itself is deterministic).

    Returns
    -------
    SweepTrialSet
        Per variant: its reference first, then the offsets of each axis in ``axes``
        order, ascending (:func:`sweep_offsets`).
    """
    missing = [
        f"{name}[{axis!r}]"
        for axis in axes
        for name, table in (("ranges", ranges), ("steps", steps))
        if axis not in table
    ]
    if missing:
        raise ValueError(
            f"Every swept axis needs a range and a step; missing {', '.join(missing)}."
        )
    offsets_by_axis = {axis: sweep_offsets(ranges[axis], steps[axis]) for axis in axes}
    return sweep_trial_set_from_offsets(offsets_by_axis, n_variants=n_variants, seed=seed)


def sweep_trial_set_from_offsets(
    offsets_by_axis: Mapping[str, Sequence[float]], n_variants: int = 1, seed: int = 0
) -> SweepTrialSet:
    """A sweep over given offsets per axis — e.g. exactly those of a real experiment.

    Parameters
    ----------
    offsets_by_axis : dict[str, sequence of float], m or rad
        Offsets per axis (any order; duplicates kept). See
        :meth:`RealTrials.offsets_by_axis`.
    n_variants : int, default 1
    seed : int, default 0

    Returns
    -------
    SweepTrialSet
        Per variant: its reference first, then the offsets axis by axis.
    """
    if not (isinstance(n_variants, (int, np.integer)) and n_variants >= 1):
        raise ValueError(f"The 'n_variants' must be an int ≥ 1. Got {n_variants!r} instead.")
    axis_names = [""]
    values = [0.0]
    bounds = np.zeros(6)
    for axis, offsets in offsets_by_axis.items():
        column = AXES.index(axis) if axis in AXES else None
        if column is None:
            raise ValueError(
                f"The swept axes must each be one of {', '.join(AXES)}. Got {axis!r} instead."
            )
        offsets = np.asarray(offsets, float).ravel()
        if not np.all(np.isfinite(offsets)):
            raise ValueError(f"The offsets of axis {axis!r} must be finite.")
        axis_names += [axis] * len(offsets)
        values += offsets.tolist()
        bounds[column] = max(bounds[column], float(np.max(np.abs(offsets), initial=0.0)))
    per_variant = np.zeros((len(values), 6))
    for row, (axis, value) in enumerate(zip(axis_names, values)):
        if axis:
            per_variant[row, AXES.index(axis)] = value
    n = len(values)
    return SweepTrialSet(
        variants=np.repeat(np.arange(n_variants), n),
        deltas=np.tile(per_variant, (n_variants, 1)),
        is_reference=np.tile(np.arange(n) == 0, n_variants),
        bounds=bounds,
        distribution="uniform",
        generator="sweep",
        seed=int(seed),
        axis_of_trial=np.tile(np.array(axis_names, dtype=object), n_variants),
        offsets=np.tile(np.array(values), n_variants),
    )


# --------------------------------------------------------------------------- outcome table


class SweepTable(NamedTuple):
    """Outcome fractions per (axis, offset): the numbers of the paper's Fig. 6.

    Rows are grouped by axis (x, y, z, Rx, Ry, Rz order, only the axes present), offsets
    ascending within an axis.

    Parameters
    ----------
    axes : (k,) str
    offsets : (k,) float, m or rad
    success, misaligned, failure : (k,) float
        Fractions of the valid trials at that offset (sum to 1; NaN when n = 0).
        Simulated ``interference`` counts as failure.
    n : (k,) int
        Valid trials at that offset.
    n_invalid : (k,) int
        Trials left out as ``invalid`` (the simulation could not run them).
    """

    axes: np.ndarray
    offsets: np.ndarray
    success: np.ndarray
    misaligned: np.ndarray
    failure: np.ndarray
    n: np.ndarray
    n_invalid: np.ndarray

    def axis_rows(self, axis: str) -> np.ndarray:
        """(m,) int: the row indices of ``axis``, offsets ascending."""
        return np.flatnonzero(np.asarray(self.axes) == axis)

    def axes_present(self) -> tuple[str, ...]:
        """The axes with at least one row, in x, y, z, Rx, Ry, Rz order."""
        present = set(np.asarray(self.axes).tolist())
        return tuple(axis for axis in AXES if axis in present)


def _offset_keys(offsets: np.ndarray) -> np.ndarray:
    return np.round(np.asarray(offsets, float) / OFFSET_RESOLUTION).astype(np.int64)


def outcome_fractions(
    axis_of_trial: Sequence[str], offsets: Sequence[float], statuses: Sequence[str]
) -> SweepTable:
    """Fractions of success / misaligned / failure per (axis, offset).

    Parameters
    ----------
    axis_of_trial : (n,) str
        Swept axis of each trial.
    offsets : (n,) float, m or rad
        Offset of each trial along its axis.
    statuses : (n,) str
        Each one of success, misaligned, failure, interference (→ failure) or invalid
        (left out, counted in ``n_invalid``).

    Returns
    -------
    SweepTable
    """
    axis_of_trial = np.asarray(axis_of_trial, dtype=object).ravel()
    offsets = np.asarray(offsets, float).ravel()
    statuses = np.asarray(statuses, dtype=object).ravel()
    if not len(axis_of_trial) == len(offsets) == len(statuses):
        raise ValueError(
            "The 'axis_of_trial', 'offsets' and 'statuses' of outcome_fractions must have one "
            f"entry per trial. Got {len(axis_of_trial)}, {len(offsets)} and {len(statuses)}."
        )
    unknown_axes = sorted(set(axis_of_trial.tolist()) - set(AXES))
    if unknown_axes:
        raise ValueError(
            f"The 'axis_of_trial' of outcome_fractions must each be one of {', '.join(AXES)}. "
            f"Got {unknown_axes} instead."
        )
    unknown = sorted(set(statuses.tolist()) - set(OUTCOME_OF_STATUS))
    if unknown:
        raise ValueError(
            "The 'statuses' of outcome_fractions must each be one of "
            f"{', '.join(OUTCOME_OF_STATUS)}. Got {unknown} instead."
        )
    outcomes = np.array([OUTCOME_OF_STATUS[s] or "" for s in statuses.tolist()], dtype=object)
    keys = _offset_keys(offsets)
    rows: dict[str, list] = {name: [] for name in SweepTable._fields}
    for axis in AXES:
        on_axis = axis_of_trial == axis
        for key in np.unique(keys[on_axis]):
            here = on_axis & (keys == key)
            counts = {o: int(np.count_nonzero(outcomes[here] == o)) for o in OUTCOMES}
            n_valid = sum(counts.values())
            rows["axes"].append(axis)
            rows["offsets"].append(float(offsets[here][0]))
            for outcome in OUTCOMES:
                rows[outcome].append(counts[outcome] / n_valid if n_valid else math.nan)
            rows["n"].append(n_valid)
            rows["n_invalid"].append(int(np.count_nonzero(outcomes[here] == "")))
    return SweepTable(
        axes=np.array(rows["axes"], dtype=object),
        offsets=np.array(rows["offsets"], float),
        success=np.array(rows["success"], float),
        misaligned=np.array(rows["misaligned"], float),
        failure=np.array(rows["failure"], float),
        n=np.array(rows["n"], int),
        n_invalid=np.array(rows["n_invalid"], int),
    )


def sweep_table(trials: SweepTrialSet, records: Sequence[Any]) -> SweepTable:
    """The outcome table of a simulated sweep, references left out.

    Parameters
    ----------
    trials : SweepTrialSet
        The simulated sweep.
    records : sequence of TrialRecord, dict or str
        One per trial of ``trials`` (``Evaluator.records(trials, results)``), or their
        statuses.
    """
    if len(records) != len(trials):
        raise ValueError(
            f"The 'records' of sweep_table must hold one entry per trial ({len(trials)}). "
            f"Got {len(records)} instead."
        )
    statuses = [_status(record) for record in records]
    keep = ~np.asarray(trials.is_reference, bool)
    return outcome_fractions(
        trials.axis_of_trial[keep], trials.offsets[keep], np.array(statuses, dtype=object)[keep]
    )


def _status(record: Any) -> str:
    if isinstance(record, str):
        return record
    if isinstance(record, Mapping):
        return record["status"]
    return record.status


def majority_outcomes(table: SweepTable) -> np.ndarray:
    """(k,) str: the most frequent outcome per row; "" where n = 0.

    A tie goes to the worse outcome (failure before misaligned before success): an
    offset that fails half the time is not one the gripper handles.
    """
    fractions = np.column_stack([table.success, table.misaligned, table.failure])
    # reversed so argmax, which takes the first maximum, picks the worse outcome of a tie
    worst_first = np.nan_to_num(fractions[:, ::-1], nan=-1.0)
    picks = np.array(OUTCOMES[::-1], dtype=object)[np.argmax(worst_first, axis=1)]
    return np.where(np.asarray(table.n) > 0, picks, "").astype(object)


# --------------------------------------------------------------------------- real trials


class RealTrialsError(GripoptError, ValueError):
    """A real trials CSV could not be read; ``problems`` lists every bad row found."""

    def __init__(self, problems: Sequence[str], n_more: int = 0):
        self.problems = list(problems)
        self.n_more = n_more
        lines = list(self.problems)
        if n_more:
            lines.append(f"... and {n_more} more bad rows")
        message = lines[0] if len(lines) == 1 else "\n".join(lines)
        super().__init__(message)


@dataclass(frozen=True, eq=False)
class RealTrials:
    """Grasps done on the real gripper, one row of the CSV each; SI units.

    Attributes
    ----------
    path : str
        The file read.
    axes : (n,) str
        Swept axis of each trial, one of x, y, z, Rx, Ry, Rz.
    offsets : (n,) float, m or rad
    outcomes : (n,) str
        success, misaligned or failure.
    rotation_error_close, rotation_error_motion : (n,) float, rad
        NaN where not given.
    trial_ids, notes : (n,) str
        "" where not given.
    lines : (n,) int
        Line of the file each trial came from (1-based, as an editor counts).
    """

    path: str
    axes: np.ndarray
    offsets: np.ndarray
    outcomes: np.ndarray
    rotation_error_close: np.ndarray
    rotation_error_motion: np.ndarray
    trial_ids: np.ndarray
    notes: np.ndarray
    lines: np.ndarray

    def __len__(self) -> int:
        return len(self.axes)

    def table(self) -> SweepTable:
        """The outcome fractions per (axis, offset)."""
        return outcome_fractions(self.axes, self.offsets, self.outcomes)

    def offsets_by_axis(self) -> dict[str, np.ndarray]:
        """The distinct offsets of each axis, ascending — to simulate the same sweep."""
        result = {}
        for axis in AXES:
            on_axis = self.offsets[self.axes == axis]
            if len(on_axis):
                _, first = np.unique(_offset_keys(on_axis), return_index=True)
                result[axis] = np.sort(on_axis[first])
        return result


def _suggest(value: str, choices: Sequence[str]) -> str:
    lowered = {choice.lower(): choice for choice in choices}
    close = difflib.get_close_matches(value.lower(), list(lowered), n=1, cutoff=0.6)
    return f" — did you mean {lowered[close[0]]!r}?" if close else ""


def _parse_header(
    fields: list[str], where: str
) -> tuple[dict[str, int], dict[str, float], list[str]]:
    """Column name → index, angle column → factor to rad, and the header's problems."""
    columns: dict[str, int] = {}
    factors: dict[str, float] = {}
    problems = []
    known = _REQUIRED_COLUMNS + _OPTIONAL_COLUMNS
    for index, field in enumerate(fields):
        match = _HEADER_UNIT.match(field)
        name, unit = (match.group(1), match.group(2)) if match else (field.strip(), None)
        name = name.lower()
        if name not in known:
            problems.append(
                f"{where}, column {field.strip()!r}: not a column of a real trials file; "
                f"expected {', '.join(known)}{_suggest(name, known)}"
            )
            continue
        if name in columns:
            problems.append(f"{where}, column {name!r}: appears twice")
            continue
        if name in _ANGLE_COLUMNS:
            angle_units = UNITS["angle"]
            if unit is None or unit not in angle_units:
                problems.append(
                    f"{where}, column {field.strip()!r}: needs an angle unit in brackets, "
                    f"one of {', '.join(angle_units)} (e.g. '{name} [deg]')"
                )
                continue
            factors[name] = angle_units[unit]
        elif unit is not None:
            hint = (
                " (the unit of each offset goes in the 'unit' column)" if name == "offset" else ""
            )
            problems.append(f"{where}, column {field.strip()!r}: takes no unit{hint}")
            continue
        columns[name] = index
    for name in _REQUIRED_COLUMNS:
        if name not in columns and not any(f"column {name!r}" in p for p in problems):
            problems.append(
                f"{where}: missing column {name!r}; required columns are "
                f"{', '.join(_REQUIRED_COLUMNS)}"
            )
    return columns, factors, problems


def _parse_number(text: str) -> float | None:
    try:
        number = float(text)
    except ValueError:
        return None
    return number if math.isfinite(number) else None


def _parse_row(
    values: dict[str, str], factors: dict[str, float], where: str
) -> tuple[dict[str, Any], list[str]]:
    """One data row of a real trials file in SI, and its problems (all of them)."""
    problems = []
    axis_text = values["axis"]
    axis = {a.lower(): a for a in AXES}.get(axis_text.lower())
    if axis is None:
        problems.append(
            f"{where}, column 'axis': {axis_text!r} is not one of {', '.join(AXES)}"
            f"{_suggest(axis_text, AXES)}"
        )
    offset = _parse_number(values["offset"])
    if offset is None:
        problems.append(f"{where}, column 'offset': {values['offset']!r} is not a finite number")
    unit = values["unit"]
    factor = math.nan
    if axis is not None:
        dimension = axis_dimension(axis)
        table = UNITS[dimension]
        if unit in table:
            factor = table[unit]
        else:
            units = ", ".join(table)
            if unit:
                problems.append(
                    f"{where}, column 'unit': {unit!r} is not one of {units} (the {dimension} "
                    f"units, axis {axis!r}){_suggest(unit, list(table))}"
                )
            else:
                problems.append(
                    f"{where}, column 'unit': empty; axis {axis!r} needs a {dimension} unit, "
                    f"one of {units}"
                )
    outcome = values["outcome"].lower()
    if outcome not in OUTCOMES:
        problems.append(
            f"{where}, column 'outcome': {values['outcome']!r} is not one of "
            f"{', '.join(OUTCOMES)}{_suggest(values['outcome'], OUTCOMES)}"
        )
    row: dict[str, Any] = {
        "axes": axis,
        "offsets": (offset or 0.0) * factor,
        "outcomes": outcome,
        "trial_ids": values.get("trial_id", ""),
        "notes": values.get("notes", ""),
    }
    for column in _ANGLE_COLUMNS:
        raw = values.get(column, "")
        number = _parse_number(raw) if raw else math.nan
        if number is None:
            problems.append(
                f"{where}, column {column!r}: {raw!r} is not a finite number "
                "(leave it empty when not measured)"
            )
        else:
            row[column] = number * factors[column] if raw else math.nan
    return row, problems


def read_real_trials(path: str | os.PathLike) -> RealTrials:
    """Read the outcomes of real grasps from a CSV (format: ``docs/real_trials.md``).

    Lines starting with ``#`` and blank lines are skipped. The first other line is the
    header: ``axis, offset, unit, outcome`` (any order), optionally
    ``rotation_error_close [deg]``, ``rotation_error_motion [deg]`` (or ``[rad]``),
    ``trial_id`` and ``notes``. Each row is one grasp; ``unit`` is the unit of its
    offset (mm, m, cm, um for x, y, z; deg, rad for Rx, Ry, Rz). Axis and outcome are
    matched without regard to case. A field cannot span lines.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    RealTrials
        Offsets and rotation errors in SI (m, rad).

    Raises
    ------
    RealTrialsError
        Naming the file, the line, the column and the expected values, for every bad
        row found (the first :data:`MAX_PROBLEMS`, then a count of the rest).
    """
    name = str(path)
    # checked like every input file (not a FIFO, at most 10 MB, UTF-8); a BOM is dropped
    try:
        text = read_input_text(path, "real-trials CSV")
    except TaskError as error:
        raise RealTrialsError([str(error)]) from None
    problems: list[str] = []
    header: tuple[dict[str, int], dict[str, float]] | None = None
    rows: dict[str, list] = {
        field: []
        for field in (
            "axes",
            "offsets",
            "outcomes",
            "rotation_error_close",
            "rotation_error_motion",
            "trial_ids",
            "notes",
            "lines",
        )
    }
    for line_number, line in enumerate(text.splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [field.strip() for field in next(csv.reader([line], skipinitialspace=True))]
        where = f"{name}, line {line_number}"
        if header is None:
            columns, factors, header_problems = _parse_header(fields, where)
            if header_problems:
                raise RealTrialsError(header_problems)
            header = (columns, factors)
            n_columns = len(fields)
            continue
        columns, factors = header
        if len(fields) != n_columns:
            problems.append(f"{where}: has {len(fields)} fields, the header has {n_columns}")
            continue
        values = {column: fields[index] for column, index in columns.items()}
        row, row_problems = _parse_row(values, factors, where)
        if row_problems:
            problems.extend(row_problems)
            continue
        for field, item in row.items():
            rows[field].append(item)
        rows["lines"].append(line_number)
    if header is None:
        raise RealTrialsError(
            [f"{name}: no header line; expected columns {', '.join(_REQUIRED_COLUMNS)}"]
        )
    if problems:
        raise RealTrialsError(problems[:MAX_PROBLEMS], n_more=max(0, len(problems) - MAX_PROBLEMS))
    if not rows["axes"]:
        raise RealTrialsError([f"{name}: the header is followed by no trials"])
    return RealTrials(
        path=name,
        axes=np.array(rows["axes"], dtype=object),
        offsets=np.array(rows["offsets"], float),
        outcomes=np.array(rows["outcomes"], dtype=object),
        rotation_error_close=np.array(rows["rotation_error_close"], float),
        rotation_error_motion=np.array(rows["rotation_error_motion"], float),
        trial_ids=np.array(rows["trial_ids"], dtype=object),
        notes=np.array(rows["notes"], dtype=object),
        lines=np.array(rows["lines"], int),
    )


def real_trials_csv(
    axis_of_trial: Sequence[str],
    offsets: Sequence[float],
    statuses: Sequence[str],
    comment: str | None = None,
) -> str:
    """Write trials in the real trials CSV format (offsets in mm and deg).

    Simulated outcomes written this way can be read back with :func:`read_real_trials`
    and compared like real ones; ``interference`` is written as failure and ``invalid``
    trials are left out.

    Parameters
    ----------
    axis_of_trial : (n,) str
    offsets : (n,) float, m or rad
    statuses : (n,) str
    comment : str, optional
        Written first as ``#`` lines.
    """
    lines = [f"# {line}" for line in (comment.splitlines() if comment else [])]
    lines.append("axis,offset,unit,outcome")
    for axis, offset, status in zip(axis_of_trial, offsets, statuses):
        outcome = OUTCOME_OF_STATUS[status]
        if outcome is None:
            continue
        unit = "mm" if axis_dimension(axis) == "length" else "deg"
        shown = offset / UNITS[axis_dimension(axis)][unit]
        lines.append(f"{axis},{shown:.12g},{unit},{outcome}")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- filtering


def median_filter(
    offsets: Sequence[float], values: Sequence[float], window: float
) -> tuple[np.ndarray, np.ndarray]:
    """The cutout paper's median filter (§4.2) over a window of width ``window``.

    For each distinct offset c (the centres), the filtered value is the median of all
    values whose offsets lie in the closed interval [c − window/2, c + window/2]. The
    window is closed so that a 1 mm window over a 0.5 mm grid is a three-point median;
    near the ends of the sweep it holds fewer points (it is not padded). NaN values are
    ignored; a centre whose window holds none gives NaN.

    Parameters
    ----------
    offsets : (n,) float, m or rad
    values : (n,) float
        E.g. success fractions per offset or 0/1 success indicators.
    window : float, m or rad
        Full width, ≥ 0 (0 = no filtering, only pooling of equal offsets); the paper
        uses 1 mm and 2° (:data:`PAPER_WINDOWS`).

    Returns
    -------
    centres : (m,) float, m or rad
        The distinct offsets, ascending.
    filtered : (m,) float
    """
    offsets = np.asarray(offsets, float).ravel()
    values = np.asarray(values, float).ravel()
    if len(offsets) != len(values):
        raise ValueError(
            "The 'offsets' and 'values' of median_filter must have the same length. "
            f"Got {len(offsets)} and {len(values)}."
        )
    if not (math.isfinite(window) and window >= 0):
        raise ValueError(f"The 'window' of median_filter must be a float ≥ 0. Got {window!r}.")
    keys = _offset_keys(offsets)
    _, first = np.unique(keys, return_index=True)
    centres = offsets[first]  # np.unique sorts, so ascending
    half = window / 2 + OFFSET_RESOLUTION  # closed window, robust to rounding of the grid
    filtered = np.full(len(centres), math.nan)
    for i, centre in enumerate(centres):
        inside = values[(np.abs(offsets - centre) <= half) & np.isfinite(values)]
        if len(inside):
            filtered[i] = float(np.median(inside))
    return centres, filtered


def success_probability(
    offsets: Sequence[float], outcomes: Sequence[str], window: float
) -> tuple[np.ndarray, np.ndarray]:
    """Filtered probability of success per offset (the cutout paper's Fig. 7).

    First the success fraction of the valid trials at each distinct offset, then
    :func:`median_filter` over those fractions. Each offset counts once, however many
    trials it holds: the real experiment repeats few offsets many times, the simulation
    samples many offsets once (the "disparity in the sample coverage" of §4.2), and
    filtering fractions rather than raw trials keeps the filter from being dominated by
    the most repeated offset.

    Parameters
    ----------
    offsets : (n,) float, m or rad
    outcomes : (n,) str
        Outcomes or simulated statuses (interference = failure, invalid left out).
    window : float, m or rad

    Returns
    -------
    centres : (m,) float, m or rad
    probability : (m,) float in [0, 1]
    """
    offsets = np.asarray(offsets, float).ravel()
    table = outcome_fractions(np.full(len(offsets), "x", dtype=object), offsets, outcomes)
    return median_filter(table.offsets, table.success, window)


def table_success_probability(
    table: SweepTable, axis: str, window: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`success_probability` of one axis of a :class:`SweepTable`.

    ``window`` defaults to the paper's (:func:`paper_window`).
    """
    rows = table.axis_rows(axis)
    window = paper_window(axis) if window is None else window
    return median_filter(table.offsets[rows], table.success[rows], window)


def crossing_50(offsets: Sequence[float], probability: Sequence[float]) -> tuple[float, float]:
    """Where the success probability first falls below 50 %, going outward from 0.

    Starting at the offset nearest 0 and walking outward on each side, the first offset
    with probability < 0.5 and the one before it bracket the crossing, which is
    interpolated linearly between them. If the probability at the start is already
    below 0.5, both crossings are the start offset (no offset succeeds). NaN
    probabilities are skipped.

    Parameters
    ----------
    offsets : (n,) float, m or rad
    probability : (n,) float in [0, 1]

    Returns
    -------
    negative_side, positive_side : float, m or rad
        NaN on a side where the probability never falls below 0.5.
    """
    offsets = np.asarray(offsets, float).ravel()
    probability = np.asarray(probability, float).ravel()
    if len(offsets) != len(probability):
        raise ValueError(
            "The 'offsets' and 'probability' of crossing_50 must have the same length. "
            f"Got {len(offsets)} and {len(probability)}."
        )
    keep = np.isfinite(probability) & np.isfinite(offsets)
    order = np.argsort(offsets[keep], kind="stable")
    offsets, probability = offsets[keep][order], probability[keep][order]
    if len(offsets) == 0:
        return math.nan, math.nan
    start = int(np.argmin(np.abs(offsets)))
    if probability[start] < 0.5:
        return float(offsets[start]), float(offsets[start])

    def walk(indices: range) -> float:
        previous = start
        for i in indices:
            if probability[i] < 0.5:
                o0, o1 = offsets[previous], offsets[i]
                p0, p1 = probability[previous], probability[i]
                return float(o0 + (0.5 - p0) * (o1 - o0) / (p1 - p0))
            previous = i
        return math.nan

    return walk(range(start - 1, -1, -1)), walk(range(start + 1, len(offsets)))


# --------------------------------------------------------------------------- agreement


def cohens_kappa(
    labels_a: Sequence[str], labels_b: Sequence[str], categories: Sequence[str]
) -> float:
    """Cohen's κ between two labellings of the same items.

    κ = (p_o − p_e) / (1 − p_e), p_o the observed agreement, p_e the agreement expected
    by chance from the two marginal distributions (Cohen 1960). When both labellings put
    every item in one and the same category, p_e = 1 and the formula is 0/0; κ is then
    defined as 1, since the observed agreement is perfect. In general κ = 1 whenever
    p_o = 1.

    Parameters
    ----------
    labels_a, labels_b : (n,) str
    categories : sequence of str
        Every label must be one of them.

    Returns
    -------
    float
        In [−1, 1]; NaN for no items.
    """
    labels_a = np.asarray(labels_a, dtype=object).ravel()
    labels_b = np.asarray(labels_b, dtype=object).ravel()
    if len(labels_a) != len(labels_b):
        raise ValueError(
            "The 'labels_a' and 'labels_b' of cohens_kappa must have the same length. "
            f"Got {len(labels_a)} and {len(labels_b)}."
        )
    categories = list(categories)
    unknown = sorted((set(labels_a.tolist()) | set(labels_b.tolist())) - set(categories))
    if unknown:
        raise ValueError(
            f"The labels of cohens_kappa must each be one of {categories}. Got {unknown} instead."
        )
    n = len(labels_a)
    if n == 0:
        return math.nan
    index = {category: i for i, category in enumerate(categories)}
    confusion = np.zeros((len(categories), len(categories)))
    np.add.at(confusion, ([index[a] for a in labels_a], [index[b] for b in labels_b]), 1.0)
    observed = np.trace(confusion) / n
    expected = float(confusion.sum(axis=1) @ confusion.sum(axis=0)) / n**2
    if observed == 1.0:
        return 1.0
    return float((observed - expected) / (1.0 - expected))


class AxisAgreement(NamedTuple):
    """How well the simulated sweep of one axis matches the real one.

    Parameters
    ----------
    axis : str
    offsets : (m,) float, m or rad
        The offsets tested in both, ascending (matched within 1 nm / 1 nrad).
    real_majority, simulated_majority : (m,) str
        Majority outcome at each matched offset (:func:`majority_outcomes`).
    real_crossings, simulated_crossings : (2,) float, m or rad
        Negative- and positive-side 50 % crossings of the filtered success probability,
        each from its own full sweep (:func:`crossing_50`); NaN where none.
    crossing_difference : (2,) float, m or rad
        Simulated minus real crossing per side (negative side: > 0 means the
        simulation is more conservative; positive side: < 0 means it is).
    majority_agreement : float in [0, 1]
        Fraction of matched offsets whose majority outcomes agree; NaN if none match.
    kappa : float
        Cohen's κ of the majority outcomes over the matched offsets.
    window : float, m or rad
        The median filter window used.
    """

    axis: str
    offsets: np.ndarray
    real_majority: np.ndarray
    simulated_majority: np.ndarray
    real_crossings: np.ndarray
    simulated_crossings: np.ndarray
    crossing_difference: np.ndarray
    majority_agreement: float
    kappa: float
    window: float


def agreement(
    real: RealTrials | SweepTable,
    simulated: SweepTable,
    windows: Mapping[str, float] | None = None,
) -> dict[str, AxisAgreement]:
    """Compare a real sweep with the simulated one, axis by axis (cutout paper, §4).

    Parameters
    ----------
    real : RealTrials or SweepTable
        The real grasps (:func:`read_real_trials`) or their outcome table.
    simulated : SweepTable
        The simulated sweep (:func:`sweep_table`), ideally at the real offsets
        (:func:`sweep_trial_set_from_offsets` with :meth:`RealTrials.offsets_by_axis`).
    windows : dict[str, float], optional, m or rad
        Median filter window per axis; default the paper's 1 mm / 2°.

    Returns
    -------
    dict[str, AxisAgreement]
        One entry per axis present in either sweep, in x, y, z, Rx, Ry, Rz order; an axis
        missing from one side has NaN crossings on that side and no matched offsets.
    """
    real_table = real.table() if isinstance(real, RealTrials) else real
    windows = dict(windows or {})
    present = set(real_table.axes_present()) | set(simulated.axes_present())
    result = {}
    real_majority_all = majority_outcomes(real_table)
    simulated_majority_all = majority_outcomes(simulated)
    for axis in (a for a in AXES if a in present):
        window = windows.get(axis, paper_window(axis))
        real_rows = real_table.axis_rows(axis)
        simulated_rows = simulated.axis_rows(axis)
        real_keys = _offset_keys(real_table.offsets[real_rows])
        simulated_keys = _offset_keys(simulated.offsets[simulated_rows])
        _, real_at, simulated_at = np.intersect1d(
            real_keys, simulated_keys, assume_unique=True, return_indices=True
        )
        real_majority = real_majority_all[real_rows[real_at]]
        simulated_majority = simulated_majority_all[simulated_rows[simulated_at]]
        # offsets with no valid trial on either side have no outcome to agree on
        both = (real_majority != "") & (simulated_majority != "")
        real_majority, simulated_majority = real_majority[both], simulated_majority[both]
        offsets = real_table.offsets[real_rows[real_at]][both]
        crossings = []
        for table in (real_table, simulated):
            if axis in table.axes_present():
                crossings.append(
                    np.array(crossing_50(*table_success_probability(table, axis, window)))
                )
            else:
                crossings.append(np.full(2, math.nan))
        n_matched = len(offsets)
        result[axis] = AxisAgreement(
            axis=axis,
            offsets=offsets,
            real_majority=real_majority,
            simulated_majority=simulated_majority,
            real_crossings=crossings[0],
            simulated_crossings=crossings[1],
            crossing_difference=crossings[1] - crossings[0],
            majority_agreement=(
                float(np.mean(real_majority == simulated_majority)) if n_matched else math.nan
            ),
            kappa=cohens_kappa(real_majority, simulated_majority, OUTCOMES),
            window=window,
        )
    return result


__all__ = [
    "OUTCOMES",
    "OUTCOME_OF_STATUS",
    "PAPER_WINDOWS",
    "AxisAgreement",
    "RealTrials",
    "RealTrialsError",
    "SweepTable",
    "SweepTrialSet",
    "agreement",
    "axis_dimension",
    "cohens_kappa",
    "crossing_50",
    "majority_outcomes",
    "median_filter",
    "outcome_fractions",
    "paper_window",
    "read_real_trials",
    "real_trials_csv",
    "success_probability",
    "sweep_offsets",
    "sweep_table",
    "sweep_trial_set",
    "sweep_trial_set_from_offsets",
    "table_success_probability",
]
