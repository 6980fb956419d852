"""Real trials: the CSV an engineer records at the gripper, read and checked.

The format is in ``docs/real_trials.md``: one row per real grasp, its axis, offset, unit
and outcome, optionally its rotation errors. Bad rows are reported at once, with line
and column (up to ``MAX_PROBLEMS``).
"""

from __future__ import annotations

import csv
import difflib
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import AXES
from gripopt.common.units import UNITS
from gripopt.evidence.outcomes import (
    OUTCOME_OF_STATUS,
    OUTCOMES,
    SweepTable,
    offset_keys,
    outcome_fractions,
)
from gripopt.evidence.sweep_sets import axis_dimension
from gripopt.task import TaskError, read_input_text

#: Bad rows listed in one RealTrialsError before the rest are only counted.
MAX_PROBLEMS = 10

_REQUIRED_COLUMNS = ("axis", "offset", "unit", "outcome")
_OPTIONAL_COLUMNS = ("rotation_error_close", "rotation_error_motion", "trial_id", "notes")
_ANGLE_COLUMNS = ("rotation_error_close", "rotation_error_motion")
_HEADER_UNIT = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[\s*([^\[\]]*?)\s*\])?\s*$")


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
                _, first = np.unique(offset_keys(on_axis), return_index=True)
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
