"""The probability of success along a sweep: the cutout paper's median filter and the
50 % crossings (Fig. 7), with windows of 1 mm (linear) and 2° (angular).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gripopt.evidence.outcomes import SweepTable, offset_keys, outcome_fractions
from gripopt.evidence.sweep_sets import OFFSET_RESOLUTION, paper_window


def _along_offsets(offsets, values, name: str, function: str) -> tuple[np.ndarray, np.ndarray]:
    """``offsets`` and the ``values`` given at them as flat float arrays of one length."""
    offsets = np.asarray(offsets, float).ravel()
    values = np.asarray(values, float).ravel()
    if len(offsets) != len(values):
        raise ValueError(
            f"The 'offsets' and '{name}' of {function} must have the same length. "
            f"Got {len(offsets)} and {len(values)}."
        )
    return offsets, values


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
    offsets, values = _along_offsets(offsets, values, "values", "median_filter")
    if not (math.isfinite(window) and window >= 0):
        raise ValueError(f"The 'window' of median_filter must be a float ≥ 0. Got {window!r}.")
    keys = offset_keys(offsets)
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
    offsets, probability = _along_offsets(offsets, probability, "probability", "crossing_50")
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
