"""Plots of an optimization history: slices of the design space and progress.

Each plot has two halves: ``*_data`` computes the numbers that are drawn
from the stored history — plain point dicts, SI units — and is tested on those numbers;
``plot_*`` only draws them. Units are converted to the display units (mm, deg) here, at
the edge, and nowhere else.
"""

from __future__ import annotations

import io
import math
import os
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from gripopt.common.files import write_bytes_atomic
from gripopt.common.units import SI_UNIT, UNITS

#: The unit each dimension is shown in on plot axes.
DISPLAY_UNITS = {"length": "mm", "angle": "deg"}

#: Canonical order of the quality indices (SMS paper; cutout paper, eq. 2), then K.
INDEX_ORDER = ("S", "C", "A", "W", "R", "T", "V", "K")

#: Colours of the cutout paper, Fig. 4 (S green, A orange, W blue, f solid black); the
#: other indices get colours of their own and are drawn dashed to set them apart.
INDEX_COLOURS = {
    "S": "tab:green",
    "A": "tab:orange",
    "W": "tab:blue",
    "f": "black",
    "C": "tab:purple",
    "R": "tab:red",
    "T": "tab:brown",
    "V": "tab:pink",
    "K": "tab:olive",
}
_SOLID_SERIES = ("S", "A", "W", "f")
_FALLBACK_COLOURS = ("tab:gray", "tab:cyan", "darkgoldenrod", "teal")

#: Metadata left out of PNGs so the same figure gives the same bytes on every version.
_PNG_METADATA = {"Software": None}


class Slice(NamedTuple):
    """What one subplot of the slice figure shows: one design variable.

    Parameters
    ----------
    name : str
        Name of the design variable, e.g. ``"d"``.
    unit : str
        Display unit of ``x``, ``previous``, ``chosen`` and the bounds (``"mm"``,
        ``"deg"``, or the SI unit for other dimensions).
    kind : str
        ``"slice"`` — ``x`` and ``series`` are the last coordinate-search slice of the
        variable; ``"scatter"`` — the variable was never sliced, ``x`` holds its value in
        every evaluation and ``series`` only ``"f"``.
    stage : str or None
        The history stage of the last slice (e.g. ``"coordinate refine 1 w"``); None for
        ``"scatter"``.
    x : (n,) float, display unit
        Values of the variable, sorted ascending.
    series : dict[str, (n,) float]
        Values along ``x``: each weighted index by name (canonical order S, C, A, W, R,
        T, V, K, then any others) and ``"f"``, the objective, last. Missing or None
        indices are NaN.
    previous : tuple of ((m,) float, (m,) float)
        Earlier slices of the same variable, oldest first, as ``(x, f)`` pairs sorted by
        x; empty for ``"scatter"``.
    chosen : float or None, display unit
        The value of the chosen design; None when the best values lack the variable.
    lower, upper : float, display unit
        Bounds of the variable.
    """

    name: str
    unit: str
    kind: str
    stage: str | None
    x: np.ndarray
    series: dict[str, np.ndarray]
    previous: tuple[tuple[np.ndarray, np.ndarray], ...]
    chosen: float | None
    lower: float
    upper: float


class SlicesData(NamedTuple):
    """Everything :func:`plot_slices` draws.

    Parameters
    ----------
    slices : tuple of Slice
        One per design variable, in the order the variables were given.
    index_names : tuple of str
        The weighted quality indices present in every ``Slice.series`` of kind
        ``"slice"`` (without ``"f"``).
    """

    slices: tuple[Slice, ...]
    index_names: tuple[str, ...]


class HistoryData(NamedTuple):
    """Everything :func:`plot_history` draws.

    Parameters
    ----------
    evaluations : (n,) int
        The ``index`` of each point, in history order.
    objectives : (n,) float
        Objective f of each point, in [0, 1].
    best_so_far : (n,) float
        ``max(objectives[:i + 1])`` for each i; non-decreasing.
    best_position : int or None
        Position in the arrays of the first point with the highest f; None when empty.
    stages : tuple of str
        Stage of each point (``"coordinate pass 1 d"``, ``"nelder-mead"``, ...).
    """

    evaluations: np.ndarray
    objectives: np.ndarray
    best_so_far: np.ndarray
    best_position: int | None
    stages: tuple[str, ...]


def _as_dict(point: Any) -> Mapping[str, Any]:
    # optimize.Point is accepted too, so a live Result can be plotted before it is stored
    return point.to_dict() if hasattr(point, "to_dict") else point


def _as_float(value: Any) -> float:
    """A stored index value as a float; None and non-numbers (e.g. R unset) → NaN."""
    if value is None or isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def display_unit(dimension: str) -> tuple[str, float]:
    """The unit a dimension is plotted in and its factor to SI.

    Parameters
    ----------
    dimension : str
        A key of :data:`gripopt.common.units.UNITS`, e.g. ``"length"``.

    Returns
    -------
    unit : str
        ``"mm"`` for lengths, ``"deg"`` for angles, else the SI unit.
    factor : float
        SI value of one display unit: divide SI values by it.
    """
    if dimension not in UNITS:
        raise ValueError(
            f"The 'dimension' of a design variable must be one of {sorted(UNITS)}. "
            f"Got {dimension!r} instead."
        )
    unit = DISPLAY_UNITS.get(dimension, SI_UNIT[dimension])
    return unit, UNITS[dimension][unit]


def weighted_index_names(weights: Mapping[str, float]) -> tuple[str, ...]:
    """Names of the indices with a non-zero weight, S, C, A, W, R, T, V, K first."""
    names = [
        name
        for name, weight in weights.items()
        if name != "f" and math.isfinite(_as_float(weight)) and _as_float(weight) != 0.0
    ]
    known = [name for name in INDEX_ORDER if name in names]
    return tuple(known + [name for name in names if name not in INDEX_ORDER])


def _slice_runs(points: Sequence[Mapping[str, Any]]) -> list[tuple[str, str, list]]:
    """Consecutive runs of points with one ``(stage, slice_variable)``, in order.

    A run, not all points of a stage name, is one slice: the optimizer evaluates a slice
    as one batch, so its points are adjacent in the history.
    """
    runs: list[tuple[str, str, list]] = []
    for point in points:
        variable = point.get("slice_variable")
        if variable is None:
            continue
        stage = point.get("stage", "")
        is_same = (
            runs
            and runs[-1][0] == stage
            and runs[-1][1] == variable
            and runs[-1][2][-1]["index"] == point["index"] - 1
        )
        if is_same:
            runs[-1][2].append(point)
        else:
            runs.append((stage, variable, [point]))
    return runs


def slices_data(
    points: Sequence[Mapping[str, Any]],
    variables: Sequence[Mapping[str, Any]],
    weights: Mapping[str, float],
    best_values: Mapping[str, float] | None,
) -> SlicesData:
    """Quality indices and objective along each design variable (cutout paper, Fig. 4).

    For a variable that coordinate search sliced, the subplot shows its **last** slice
    (the points of the latest pass or refinement stage with ``slice_variable`` equal to
    the variable): the weighted indices and f against the variable's value. Earlier
    slices of the variable are kept as ``previous`` (f only), drawn faintly, so a narrow
    refinement slice still shows the full-range passes around it.

    A variable never sliced (Nelder–Mead, differential evolution, SMS) has no curve to
    show: f of **every** evaluation is scattered against the variable's value instead
    (``kind="scatter"``), which shows where the method sampled and how f spreads there.
    The indices are left out of the scatter — with all other variables varying too, a
    cloud of four index values per point shows nothing the f cloud does not.

    Parameters
    ----------
    points : sequence of dict
        The history, in order: ``{"index", "values" (SI), "objective", "indices",
        "stage", "slice_variable"}`` as the store keeps them.
    variables : sequence of dict
        ``{"name", "lower", "upper" (SI), "dimension" ("length" | "angle" | ...)}``.
    weights : dict[str, float]
        Weight of each index in the objective; indices with weight 0 are not shown.
    best_values : dict[str, float] or None, SI units
        The chosen design; its value of each variable becomes ``Slice.chosen``.

    Returns
    -------
    SlicesData
        One :class:`Slice` per variable, in the given order.
    """
    points = [_as_dict(point) for point in points]
    best_values = best_values or {}
    index_names = weighted_index_names(weights)
    runs = _slice_runs(points)
    slices = []
    for variable in variables:
        name = variable["name"]
        if "dimension" not in variable:
            raise ValueError(
                f"The variable '{name}' must have a 'dimension' (e.g. 'length', 'angle') "
                "to be plotted in its unit. Got none instead."
            )
        unit, factor = display_unit(variable["dimension"])

        def along(run: list, factor: float = factor, name: str = name) -> tuple:
            """Sort order and x (display unit) of a run's points along the variable."""
            x = np.array([point["values"][name] for point in run], dtype=float) / factor
            order = np.argsort(x, kind="stable")
            return order, x[order]

        own_runs = [(stage, run) for stage, sliced, run in runs if sliced == name]
        previous = []
        for _, run in own_runs[:-1]:
            order, x = along(run)
            f = np.array([point["objective"] for point in run], dtype=float)[order]
            previous.append((x, f))
        if own_runs:
            kind = "slice"
            stage, shown_points = own_runs[-1]
            series_names = (*index_names, "f")
        else:
            kind, stage = "scatter", None
            shown_points = [point for point in points if name in point.get("values", {})]
            series_names = ("f",)
        order, x = along(shown_points)
        series = {}
        for series_name in series_names:
            values = [
                point["objective"]
                if series_name == "f"
                else _as_float(point.get("indices", {}).get(series_name))
                for point in shown_points
            ]
            series[series_name] = np.array(values, dtype=float)[order]
        chosen = best_values.get(name)
        slices.append(
            Slice(
                name=name,
                unit=unit,
                kind=kind,
                stage=stage,
                x=x,
                series=series,
                previous=tuple(previous),
                chosen=None if chosen is None else float(chosen) / factor,
                lower=float(variable["lower"]) / factor,
                upper=float(variable["upper"]) / factor,
            )
        )
    return SlicesData(slices=tuple(slices), index_names=index_names)


def _symbol(name: str) -> str:
    """The papers' symbol for a variable name: ``alpha1`` → ``α1``."""
    return "α" + name[len("alpha") :] if name.startswith("alpha") else name


def _series_style(name: str, position: int) -> dict[str, Any]:
    colour = INDEX_COLOURS.get(name, _FALLBACK_COLOURS[position % len(_FALLBACK_COLOURS)])
    return {
        "color": colour,
        "linestyle": "-" if name in _SOLID_SERIES else "--",
        "linewidth": 2.0 if name == "f" else 1.4,
    }


def plot_slices(data: SlicesData, fig: Figure | None = None, title: str | None = None) -> Figure:
    """Draw :func:`slices_data` as the cutout paper's Fig. 4: one subplot per variable.

    Subplots fill a grid of two columns in the variables' order. Each shows the weighted
    indices (S green, A orange, W blue solid; others dashed) and f (solid black) along
    the last slice, earlier slices as faint grey f lines, and a vertical black line at
    the chosen value. Never-sliced variables show f of every evaluation as dots. One
    legend serves the whole figure.

    Parameters
    ----------
    data : SlicesData
        From :func:`slices_data`.
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; by default a new one sized to the grid (made
        without pyplot, so nothing is left open in pyplot's figure list).
    title : str, optional
        Figure title; default "Quality indices along each design variable".

    Returns
    -------
    matplotlib.figure.Figure
        The figure, with exactly one axes per variable.
    """
    n_slices = len(data.slices)
    n_columns = 2 if n_slices > 1 else 1
    n_rows = max(1, math.ceil(n_slices / n_columns))
    if fig is None:
        fig = Figure(figsize=(5.0 * n_columns, 3.4 * n_rows + 0.9), layout="constrained")
    fig.suptitle(title or "Quality indices along each design variable")
    if n_slices == 0:
        fig.text(0.5, 0.5, "no design variables", ha="center", va="center")
        return fig

    handles: dict[str, Any] = {}
    for position, item in enumerate(data.slices):
        ax = fig.add_subplot(n_rows, n_columns, position + 1)
        if item.kind == "slice":
            for series_position, (name, y) in enumerate(item.series.items()):
                (line,) = ax.plot(
                    item.x, y, marker=".", zorder=3, **_series_style(name, series_position)
                )
                handles.setdefault(name, line)
            ax.set_title(f"last slice: {item.stage}", fontsize="small")
        else:
            dots = ax.scatter(item.x, item.series["f"], s=12, color="black", alpha=0.6, zorder=3)
            handles.setdefault("f, all evaluations", dots)
            ax.set_title("not sliced: every evaluation", fontsize="small")
        # drawn after the current slice only so the legend lists the current series first
        for x, f in item.previous:
            (line,) = ax.plot(x, f, color="0.6", linewidth=1.0, alpha=0.6, zorder=1)
            handles.setdefault("f, earlier passes", line)
        if item.chosen is not None:
            line = ax.axvline(item.chosen, color="black", linewidth=1.2, zorder=4)
            line.set_gid("chosen")
            handles.setdefault("chosen value", line)
        if item.lower < item.upper:
            ax.set_xlim(item.lower, item.upper)
        # the indices and f all live in [0, 1]; a fixed range makes subplots comparable
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(f"{_symbol(item.name)} [{item.unit}]" if item.unit else _symbol(item.name))
        ax.set_ylabel("quality")
        ax.grid(True, alpha=0.3)
    fig.legend(
        list(handles.values()),
        list(handles),
        loc="outside lower center",
        ncols=min(len(handles), 6),
        fontsize="small",
    )
    return fig


def history_data(points: Sequence[Mapping[str, Any]]) -> HistoryData:
    """Objective of each evaluation in history order and the best value so far.

    Parameters
    ----------
    points : sequence of dict
        The history, in order (see :func:`slices_data`).

    Returns
    -------
    HistoryData
    """
    points = [_as_dict(point) for point in points]
    objectives = np.array([point["objective"] for point in points], dtype=float)
    best_so_far = np.maximum.accumulate(objectives) if len(objectives) else objectives.copy()
    return HistoryData(
        evaluations=np.array([point["index"] for point in points], dtype=int),
        objectives=objectives,
        # argmax keeps the first of equal maxima, as the optimizers do
        best_so_far=best_so_far,
        best_position=int(np.argmax(objectives)) if len(objectives) else None,
        stages=tuple(str(point.get("stage", "")) for point in points),
    )


def plot_history(data: HistoryData, ax: Axes | None = None) -> Axes:
    """Draw :func:`history_data`: f of each evaluation as dots, best so far as a step line.

    Parameters
    ----------
    data : HistoryData
    ax : matplotlib.axes.Axes, optional
        Axes to draw into; by default the single axes of a new figure (no pyplot).

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        ax = Figure(figsize=(7.0, 3.6), layout="constrained").add_subplot()
    ax.scatter(data.evaluations, data.objectives, s=12, color="0.45", label="f of evaluation")
    ax.step(
        data.evaluations,
        data.best_so_far,
        where="post",
        color="black",
        linewidth=1.6,
        label="best so far",
    )
    if data.best_position is not None:
        ax.scatter(
            [data.evaluations[data.best_position]],
            [data.objectives[data.best_position]],
            s=60,
            facecolors="none",
            edgecolors="tab:red",
            linewidths=1.5,
            zorder=4,
            label="best",
        )
    ax.set_ylim(-0.03, 1.03)
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective f")
    ax.set_title("Optimization history")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right", fontsize="small")
    return ax


def figure_png_bytes(fig: Figure, dpi: float = 120) -> bytes:
    """The figure as PNG bytes (to embed in the HTML report); the figure stays open.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    dpi : float, default 120

    Returns
    -------
    bytes
        A PNG file.
    """
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, metadata=_PNG_METADATA)
    return buffer.getvalue()


def save_figure(fig: Figure, path: str | os.PathLike, dpi: float = 120) -> None:
    """Write the figure to a PNG file atomically, then close it.

    The PNG goes to a temporary file in the target directory, renamed over ``path``
    with ``os.replace``, so a reader never sees a half-written image. Missing parent
    directories are created.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path-like
        Target file, usually ``results/<task>/<run-id>/plots/<name>.png``.
    dpi : float, default 120
    """
    try:
        write_bytes_atomic(path, figure_png_bytes(fig, dpi=dpi))
    finally:
        _close(fig)


def _close(fig: Figure) -> None:
    # figures made through pyplot stay referenced by it until closed; ours are not,
    # and pyplot.close ignores those, so closing is safe for both
    from matplotlib import pyplot

    pyplot.close(fig)


__all__ = [
    "DISPLAY_UNITS",
    "INDEX_COLOURS",
    "HistoryData",
    "Slice",
    "SlicesData",
    "display_unit",
    "figure_png_bytes",
    "history_data",
    "plot_history",
    "plot_slices",
    "save_figure",
    "slices_data",
    "weighted_index_names",
]
