"""Finger concepts side by side: rotation error per variant (SMS paper, Fig. 7 form)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from matplotlib.figure import Figure

CONCEPT_COLOURS = {
    "flat": "tab:gray",
    "cutout": "tab:blue",
    "nominal_cut": "tab:orange",
    "sms": "tab:green",
}


class RotationErrorData(NamedTuple):
    """What the rotation-error figure draws (degrees)."""

    variants: tuple[str, ...]  # x tick labels
    concepts: tuple[str, ...]
    close: np.ndarray  # (n_concepts, n_variants, 3): 25 %, median, 75 % after closure
    motion: np.ndarray  # the same after the motion sequence


def rotation_error_data(rows: Sequence, variant_names: Sequence[str]) -> RotationErrorData:
    """From :class:`gripopt.evidence.sweeps.BaselineRow` rows (rad) to the drawn numbers (deg)."""
    concepts = tuple(dict.fromkeys(r.concept for r in rows))
    n_variants = len(variant_names)
    close = np.full((len(concepts), n_variants, 3), np.nan)
    motion = np.full_like(close, np.nan)
    for r in rows:
        i = concepts.index(r.concept)
        close[i, r.variant] = np.degrees(r.rotation_close)
        motion[i, r.variant] = np.degrees(r.rotation_motion)
    return RotationErrorData(tuple(variant_names), concepts, close, motion)


def plot_rotation_error(data: RotationErrorData, fig: Figure | None = None) -> Figure:
    """Median rotation error per variant and concept: solid after closure, dashed after
    motion, error bars the interquartile range (SMS paper, Fig. 7)."""
    fig = fig or Figure(figsize=(8, 4.5), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(data.variants))
    width = 0.8 / max(1, len(data.concepts))
    for i, concept in enumerate(data.concepts):
        colour = CONCEPT_COLOURS.get(concept, f"C{i}")
        offset = (i - (len(data.concepts) - 1) / 2) * width / 2
        for values, style, label in (
            (data.close[i], "-", "after closure"),
            (data.motion[i], "--", "after motion"),
        ):
            median = values[:, 1]
            errors = np.vstack([median - values[:, 0], values[:, 2] - median])
            ax.errorbar(
                x + offset,
                median,
                yerr=np.where(np.isfinite(errors), errors, 0),
                color=colour,
                linestyle=style,
                marker="o",
                capsize=3,
                label=f"{concept}, {label}",
            )
    ax.set_xticks(x, data.variants)
    ax.set_ylabel("rotation error [deg]")
    ax.set_ylim(bottom=0)
    ax.grid(alpha=0.3)
    ax.set_title("Rotation error per part variant (median, IQR)")
    ax.legend(fontsize="small", ncols=2)
    return fig


def increase_ranking(data: RotationErrorData) -> list[tuple[str, float]]:
    """Concepts by their mean increase of the median rotation error from closure to
    motion over the variants (deg), smallest first — the SMS paper's finding."""
    with warnings.catch_warnings():
        # A concept that held no trial on any variant has no increase: NaN, said so in
        # the table, not numpy's "Mean of empty slice" on the user's terminal.
        warnings.simplefilter("ignore", RuntimeWarning)
        increases = np.nanmean(data.motion[:, :, 1] - data.close[:, :, 1], axis=1)
    order = np.argsort(np.where(np.isfinite(increases), increases, math.inf))
    return [(data.concepts[i], float(increases[i])) for i in order]
