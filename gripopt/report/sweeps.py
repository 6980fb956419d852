"""Plots of offset sweeps and of the sim-vs-real comparison (cutout paper, Figs. 6–7).

Each plot has two halves: ``*_data`` computes the numbers that are drawn
from :class:`gripopt.evidence.outcomes.SweepTable` (SI) and converts offsets to the display units
(mm, deg); ``plot_*`` only draws them. Outcome fractions stay fractions in [0, 1]; the
axes show them as percentages.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure
from matplotlib.ticker import PercentFormatter

from gripopt.common.perturb import AXES
from gripopt.evidence.outcomes import OUTCOMES, SweepTable
from gripopt.evidence.success_filter import crossing_50, table_success_probability
from gripopt.evidence.sweep_sets import axis_dimension, paper_window
from gripopt.report.plots import display_unit

#: The cutout paper's Fig. 6 colours: success green, misaligned yellow, failure red.
OUTCOME_COLOURS = {"success": "tab:green", "misaligned": "gold", "failure": "tab:red"}

#: Fig. 7 overlay: real solid black, simulated dashed blue.
SOURCE_STYLES = {
    "real": {"color": "black", "linestyle": "-", "marker": "o"},
    "simulated": {"color": "tab:blue", "linestyle": "--", "marker": "s"},
}

_PANEL_WIDTH = 3.0  # inches per axis; five axes (the paper's sweep) fit a page width


class SweepPanel(NamedTuple):
    """One subplot of the stacked bar figure: the sweep of one axis.

    Parameters
    ----------
    axis : str
        x, y, z, Rx, Ry or Rz.
    unit : str
        Display unit of ``offsets`` and ``width`` (``"mm"`` or ``"deg"``).
    offsets : (m,) float, display unit
        Offsets ascending; empty when the sweep lacks the axis.
    success, misaligned, failure : (m,) float
        Heights of the stacked bars (fractions, summing to 1 per offset; 0 where no
        valid trial, so nothing is drawn there).
    n : (m,) int
        Valid trials per offset.
    width : float, display unit
        Bar width: 0.8 of the smallest spacing between offsets.
    """

    axis: str
    unit: str
    offsets: np.ndarray
    success: np.ndarray
    misaligned: np.ndarray
    failure: np.ndarray
    n: np.ndarray
    width: float


class SweepPlotData(NamedTuple):
    """What :func:`plot_sweep` draws: one panel per axis, x, y, z, Rx, Ry, Rz order."""

    panels: tuple[SweepPanel, ...]


class RawComparisonData(NamedTuple):
    """What :func:`plot_raw_comparison` draws: real above, simulated below (Fig. 6).

    Both hold a panel for every axis in either sweep, in the same order.
    """

    real: SweepPlotData
    simulated: SweepPlotData


class FilteredPanel(NamedTuple):
    """One subplot of the filtered comparison: success probability along one axis.

    Parameters
    ----------
    axis : str
    unit : str
        Display unit of all offsets, the window and the crossings.
    window : float, display unit
        Median filter window (the paper: 1 mm, 2°).
    real_offsets, real_probability : (m,) float
        Filtered success probability of the real sweep (empty when it lacks the axis).
    simulated_offsets, simulated_probability : (k,) float
        The same for the simulated sweep.
    real_crossings, simulated_crossings : (2,) float, display unit
        Negative- and positive-side 50 % crossings; NaN where none (not drawn).
    """

    axis: str
    unit: str
    window: float
    real_offsets: np.ndarray
    real_probability: np.ndarray
    simulated_offsets: np.ndarray
    simulated_probability: np.ndarray
    real_crossings: np.ndarray
    simulated_crossings: np.ndarray


class FilteredComparisonData(NamedTuple):
    """What :func:`plot_filtered_comparison` draws: one panel per axis (Fig. 7)."""

    panels: tuple[FilteredPanel, ...]


def _axis_unit(axis: str) -> tuple[str, float]:
    return display_unit(axis_dimension(axis))


def _panel(table: SweepTable, axis: str) -> SweepPanel:
    unit, factor = _axis_unit(axis)
    rows = table.axis_rows(axis)
    offsets = np.asarray(table.offsets, float)[rows] / factor
    spacing = np.diff(offsets)
    width = 0.8 * float(spacing.min()) if len(spacing) else 0.8
    heights = {
        outcome: np.nan_to_num(np.asarray(getattr(table, outcome), float)[rows], nan=0.0)
        for outcome in OUTCOMES
    }
    return SweepPanel(
        axis=axis,
        unit=unit,
        offsets=offsets,
        n=np.asarray(table.n, int)[rows],
        width=width,
        **heights,
    )


def _axes_of(*tables: SweepTable) -> tuple[str, ...]:
    present = set().union(*(table.axes_present() for table in tables))
    return tuple(axis for axis in AXES if axis in present)


def sweep_plot_data(table: SweepTable) -> SweepPlotData:
    """The stacked bars of a sweep: outcome fractions per offset, per axis (Fig. 6).

    Parameters
    ----------
    table : SweepTable
        From :func:`~gripopt.evidence.outcomes.outcome_fractions`,
        :func:`~gripopt.evidence.outcomes.sweep_table` or
        :meth:`~gripopt.evidence.real_trials.RealTrials.table`.

    Returns
    -------
    SweepPlotData
    """
    return SweepPlotData(panels=tuple(_panel(table, axis) for axis in _axes_of(table)))


def raw_comparison_data(real_table: SweepTable, sim_table: SweepTable) -> RawComparisonData:
    """Real and simulated stacked bars over the same axes (the cutout paper's Fig. 6).

    Parameters
    ----------
    real_table, sim_table : SweepTable

    Returns
    -------
    RawComparisonData
        A panel for every axis of either table on both sides (empty where a side lacks
        the axis), so the two rows line up.
    """
    axes = _axes_of(real_table, sim_table)
    return RawComparisonData(
        real=SweepPlotData(panels=tuple(_panel(real_table, axis) for axis in axes)),
        simulated=SweepPlotData(panels=tuple(_panel(sim_table, axis) for axis in axes)),
    )


def filtered_comparison_data(
    real_table: SweepTable,
    sim_table: SweepTable,
    windows: Mapping[str, float] | None = None,
) -> FilteredComparisonData:
    """Median-filtered success probability, real and simulated, per axis (Fig. 7).

    Parameters
    ----------
    real_table, sim_table : SweepTable
    windows : dict[str, float], optional, m or rad
        Median filter window per axis; default the paper's 1 mm / 2°.

    Returns
    -------
    FilteredComparisonData
        Probabilities from
        :func:`gripopt.evidence.success_filter.table_success_probability`, crossings from
        :func:`gripopt.evidence.success_filter.crossing_50`, offsets in display units.
    """
    windows = dict(windows or {})
    panels = []
    for axis in _axes_of(real_table, sim_table):
        unit, factor = _axis_unit(axis)
        window = windows.get(axis, paper_window(axis))
        curves = []
        for table in (real_table, sim_table):
            if axis in table.axes_present():
                offsets, probability = table_success_probability(table, axis, window)
                crossings = np.array(crossing_50(offsets, probability))
            else:
                offsets, probability, crossings = np.empty(0), np.empty(0), np.full(2, math.nan)
            curves.append((offsets / factor, probability, crossings / factor))
        (real_offsets, real_probability, real_crossings), simulated = curves
        panels.append(
            FilteredPanel(
                axis=axis,
                unit=unit,
                window=window / factor,
                real_offsets=real_offsets,
                real_probability=real_probability,
                simulated_offsets=simulated[0],
                simulated_probability=simulated[1],
                real_crossings=real_crossings,
                simulated_crossings=simulated[2],
            )
        )
    return FilteredComparisonData(panels=tuple(panels))


def _draw_bars(ax: Any, panel: SweepPanel, handles: dict[str, Any]) -> None:
    bottom = np.zeros(len(panel.offsets))
    for outcome in OUTCOMES:
        heights = getattr(panel, outcome)
        bars = ax.bar(
            panel.offsets,
            heights,
            width=panel.width,
            bottom=bottom,
            color=OUTCOME_COLOURS[outcome],
            edgecolor="none",
            label=outcome,
        )
        for bar in bars:
            bar.set_gid(outcome)
        handles.setdefault(outcome, bars)
        bottom = bottom + heights
    if len(panel.offsets) == 0:
        ax.text(0.5, 0.5, "not tested", ha="center", va="center", transform=ax.transAxes)
    # fractions in [0, 1] on every panel, so panels and rows compare at a glance
    ax.set_ylim(0.0, 1.0)
    ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0, decimals=0))
    ax.set_xlabel(f"{panel.axis} offset [{panel.unit}]")


def _legend(fig: Figure, handles: dict[str, Any]) -> None:
    if handles:
        fig.legend(
            list(handles.values()),
            list(handles),
            loc="outside lower center",
            ncols=len(handles),
            fontsize="small",
        )


def _figure(fig: Figure | None, panels, height: float, title: str) -> Figure:
    """The titled figure of a plot with one column per panel; says so when there is none."""
    if fig is None:
        figsize = (_PANEL_WIDTH * max(1, len(panels)), height)
        fig = Figure(figsize=figsize, layout="constrained")
    fig.suptitle(title)
    if not panels:
        fig.text(0.5, 0.5, "no swept axes", ha="center", va="center")
    return fig


def plot_sweep(data: SweepPlotData, fig: Figure | None = None, title: str | None = None) -> Figure:
    """Draw :func:`sweep_plot_data` as stacked bars, one subplot per axis (Fig. 6 form).

    Parameters
    ----------
    data : SweepPlotData
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; by default a new one (made without pyplot, so
        nothing is left open in pyplot's figure list).
    title : str, optional
        Default "Grasp outcome per offset".

    Returns
    -------
    matplotlib.figure.Figure
        With exactly one axes per panel, in a row.
    """
    n = max(1, len(data.panels))
    fig = _figure(fig, data.panels, 3.2, title or "Grasp outcome per offset")
    if not data.panels:
        return fig
    handles: dict[str, Any] = {}
    for position, panel in enumerate(data.panels):
        ax = fig.add_subplot(1, n, position + 1)
        _draw_bars(ax, panel, handles)
        if position == 0:
            ax.set_ylabel("grasps")
    _legend(fig, handles)
    return fig


def plot_raw_comparison(
    data: RawComparisonData, fig: Figure | None = None, title: str | None = None
) -> Figure:
    """Draw :func:`raw_comparison_data`: real bars above, simulated below (Fig. 6).

    Parameters
    ----------
    data : RawComparisonData
    fig : matplotlib.figure.Figure, optional
    title : str, optional
        Default "Real (top) and simulated (bottom) grasp outcomes".

    Returns
    -------
    matplotlib.figure.Figure
        Two rows of one axes per axis; a column shares its x range.
    """
    n = max(1, len(data.real.panels))
    fig = _figure(
        fig, data.real.panels, 5.8, title or "Real (top) and simulated (bottom) grasp outcomes"
    )
    if not data.real.panels:
        return fig
    handles: dict[str, Any] = {}
    for position, (real, simulated) in enumerate(zip(data.real.panels, data.simulated.panels)):
        top = fig.add_subplot(2, n, position + 1)
        bottom = fig.add_subplot(2, n, n + position + 1, sharex=top)
        _draw_bars(top, real, handles)
        _draw_bars(bottom, simulated, handles)
        top.set_title(real.axis)
        if position == 0:
            top.set_ylabel("real")
            bottom.set_ylabel("simulated")
    _legend(fig, handles)
    return fig


def plot_filtered_comparison(
    data: FilteredComparisonData, fig: Figure | None = None, title: str | None = None
) -> Figure:
    """Draw :func:`filtered_comparison_data`: success probability per axis (Fig. 7).

    Real (solid black) and simulated (dashed blue) overlaid; a dotted grey line at
    50 %, and a vertical line in each source's style at each of its 50 % crossings.

    Parameters
    ----------
    data : FilteredComparisonData
    fig : matplotlib.figure.Figure, optional
    title : str, optional
        Default "Success probability after the median filter".

    Returns
    -------
    matplotlib.figure.Figure
        With exactly one axes per panel, in a row.
    """
    n = max(1, len(data.panels))
    fig = _figure(fig, data.panels, 3.4, title or "Success probability after the median filter")
    if not data.panels:
        return fig
    handles: dict[str, Any] = {}
    for position, panel in enumerate(data.panels):
        ax = fig.add_subplot(1, n, position + 1)
        ax.axhline(0.5, color="0.6", linestyle=":", linewidth=1.0, zorder=1)
        sources = (
            ("real", panel.real_offsets, panel.real_probability, panel.real_crossings),
            (
                "simulated",
                panel.simulated_offsets,
                panel.simulated_probability,
                panel.simulated_crossings,
            ),
        )
        for source, offsets, probability, crossings in sources:
            style = SOURCE_STYLES[source]
            if len(offsets):
                (line,) = ax.plot(offsets, probability, markersize=3, zorder=3, **style)
                line.set_gid(source)
                handles.setdefault(source, line)
            for crossing in crossings[np.isfinite(crossings)]:
                marker = ax.axvline(
                    crossing,
                    color=style["color"],
                    linestyle=style["linestyle"],
                    linewidth=1.0,
                    alpha=0.7,
                    zorder=2,
                )
                marker.set_gid(f"{source} 50% crossing")
                handles.setdefault(f"{source} 50 % crossing", marker)
        ax.set_ylim(-0.03, 1.03)
        ax.yaxis.set_major_formatter(PercentFormatter(xmax=1.0, decimals=0))
        ax.set_xlabel(f"{panel.axis} offset [{panel.unit}]")
        ax.set_title(f"window {panel.window:g} {panel.unit}", fontsize="small")
        ax.grid(True, alpha=0.3)
        if position == 0:
            ax.set_ylabel("P(success)")
    _legend(fig, handles)
    return fig


__all__ = [
    "OUTCOME_COLOURS",
    "FilteredComparisonData",
    "FilteredPanel",
    "RawComparisonData",
    "SweepPanel",
    "SweepPlotData",
    "filtered_comparison_data",
    "plot_filtered_comparison",
    "plot_raw_comparison",
    "plot_sweep",
    "raw_comparison_data",
    "sweep_plot_data",
]
