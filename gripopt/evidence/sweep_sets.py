"""Offset sweeps of the reference grasp: the trial sets the evaluator simulates.

The cutout paper (§4) validates the simulation by grasping the part with the reference
grasp offset along one axis at a time (y, z, Rx, Ry, Rz), in simulation and on the real
gripper. This module builds those sweeps: the offsets of an axis and the trial set of a
sweep (one trial per offset, the rest of the pose as planned). Everything is SI (m, rad).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from gripopt.common.perturb import AXES, TrialSet, for_every_variant

#: The cutout paper's median filter windows (§4.2): 1 mm linear, 2° angular; SI.
PAPER_WINDOWS = {"length": 1e-3, "angle": math.radians(2.0)}

#: Offsets closer than this (m or rad) are the same offset. Offsets read from a CSV in
#: mm and offsets built as step·k differ in the last bits; a nanometre (nanoradian) is far
#: below anything a gripper resolves and far above floating-point noise.
OFFSET_RESOLUTION = 1e-9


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
    return SweepTrialSet(
        **for_every_variant(per_variant, n_variants),
        bounds=bounds,
        distribution="uniform",
        generator="sweep",
        seed=int(seed),
        axis_of_trial=np.tile(np.array(axis_names, dtype=object), n_variants),
        offsets=np.tile(np.array(values), n_variants),
    )
