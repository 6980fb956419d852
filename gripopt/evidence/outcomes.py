"""The per-offset outcome table of a sweep: fractions of success, misaligned and failure.

The cutout paper's Fig. 6 (stacked bars per offset). Simulated statuses map onto the
outcomes a real gripper can tell apart (``OUTCOME_OF_STATUS``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from gripopt.common.perturb import AXES
from gripopt.evidence.sweep_sets import OFFSET_RESOLUTION, SweepTrialSet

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


def offset_keys(offsets: np.ndarray) -> np.ndarray:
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
    keys = offset_keys(offsets)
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
