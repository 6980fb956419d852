"""How well the simulation agrees with the real trials: Cohen's κ of the majority
outcomes and the per-axis agreement measures.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import NamedTuple

import numpy as np

from gripopt.common.perturb import AXES
from gripopt.evidence.outcomes import OUTCOMES, SweepTable, majority_outcomes, offset_keys
from gripopt.evidence.real_trials import RealTrials
from gripopt.evidence.success_filter import crossing_50, table_success_probability
from gripopt.evidence.sweep_sets import paper_window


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
        real_keys = offset_keys(real_table.offsets[real_rows])
        simulated_keys = offset_keys(simulated.offsets[simulated_rows])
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
