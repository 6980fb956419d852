"""Figures of the auto search: the design space it sampled, and its race.

As in :mod:`gripopt.report.plots`, ``*_data`` computes the numbers from the stored
history (plain point dicts, SI units) and is what the tests check; ``plot_*`` only draws
them, in display units (mm, deg).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np
from matplotlib.figure import Figure

from gripopt.report.plots import _as_dict, _symbol, display_unit


class DesignSpaceData(NamedTuple):
    """Every design the search evaluated, at the most trials it got.

    Parameters
    ----------
    names : tuple of str
        The free variables, in order.
    units : tuple of str
        Display unit of each variable.
    bounds : (n_variables, 2) float, display units
        Lower and upper bound of each variable.
    values : (n_designs, n_variables) float, display units
        Each distinct design.
    objectives : (n_designs,) float
        Its f on the most trials it was evaluated on.
    n_trials : (n_designs,) int
        Those trials per variant (0 where the method evaluates on the whole set only).
    is_whole_set : (n_designs,) bool
        Evaluated on the whole trial set.
    chosen : (n_variables,) float or None, display units
        The chosen design.
    ties : (n_ties, n_variables) float, display units
        The designs tied with the highest f (the chosen one among them).
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    bounds: np.ndarray
    values: np.ndarray
    objectives: np.ndarray
    n_trials: np.ndarray
    is_whole_set: np.ndarray
    chosen: np.ndarray | None
    ties: np.ndarray


def design_space_data(
    points: Sequence[Mapping[str, Any]],
    variables: Sequence[Mapping[str, Any]],
    chosen_values: Mapping[str, float] | None,
    tie_indices: Sequence[int] = (),
) -> DesignSpaceData:
    """The design-space figure's numbers from a run's history.

    Parameters
    ----------
    points : sequence of dict
        The history as the store keeps it (``values`` SI, ``objective``, ``n_trials``:
        None for the whole set).
    variables : sequence of dict
        ``{"name", "lower", "upper" (SI), "dimension"}`` of each free variable.
    chosen_values : dict or None, SI units
        The chosen design.
    tie_indices : sequence of int
        History indices of the tied designs.
    """
    points = [_as_dict(point) for point in points]
    names = tuple(v["name"] for v in variables)
    factors = [display_unit(v["dimension"]) for v in variables]
    full = max((p.get("n_trials") or 0 for p in points), default=0)
    latest: dict[tuple, dict] = {}  # design → its point with the most trials
    for point in points:
        key = tuple(round(point["values"][n], 12) for n in names)
        trials = point.get("n_trials") or full
        if key not in latest or trials > (latest[key].get("n_trials") or full):
            latest[key] = point
    rows = list(latest.values())

    def display(values: Mapping[str, float]) -> np.ndarray:
        return np.array([values[n] / size for n, (_, size) in zip(names, factors)], float)

    values = np.array([display(p["values"]) for p in rows]).reshape(-1, len(names))
    n_trials = np.array([p.get("n_trials") or full for p in rows], dtype=int)
    return DesignSpaceData(
        names=names,
        units=tuple(unit for unit, _ in factors),
        bounds=np.array(
            [[v["lower"] / size, v["upper"] / size] for v, (_, size) in zip(variables, factors)],
            float,
        ),
        values=values,
        objectives=np.array([p["objective"] for p in rows], float),
        n_trials=n_trials,
        is_whole_set=n_trials == full,
        chosen=None if chosen_values is None else display(chosen_values),
        ties=np.array([display(points[i]["values"]) for i in tie_indices]).reshape(-1, len(names)),
    )


def plot_design_space(data: DesignSpaceData, fig: Figure | None = None) -> Figure:
    """Every pair of free variables as a scatter of the evaluated designs, coloured by
    f (small dots: fewer trials; large: the whole set), the ties ringed and the chosen
    design starred."""
    n = len(data.names)
    n_pairs = max(1, n * (n - 1) // 2)
    n_columns = min(3, n_pairs)
    n_rows = math.ceil(n_pairs / n_columns)
    fig = fig or Figure(figsize=(4.2 * n_columns, 3.6 * n_rows), layout="constrained")
    pairs = [(i, j) for i in range(n) for j in range(i + 1, n)] or [(0, 0)]
    scatter = None
    for position, (i, j) in enumerate(pairs):
        ax = fig.add_subplot(n_rows, n_columns, position + 1)
        y = data.values[:, j] if n > 1 else data.objectives
        sizes = np.where(data.is_whole_set, 36.0, 10.0)
        scatter = ax.scatter(
            data.values[:, i],
            y,
            c=data.objectives,
            s=sizes,
            cmap="viridis",
            vmin=0.0,
            vmax=max(1e-9, data.objectives.max(initial=0.0)),
            edgecolors="none",
        )
        if len(data.ties):
            ax.scatter(
                data.ties[:, i],
                data.ties[:, j] if n > 1 else np.zeros(len(data.ties)),
                s=110,
                facecolors="none",
                edgecolors="tab:red",
                linewidths=1.2,
                label="tied with the highest f",
            )
        if data.chosen is not None:
            ax.scatter(
                [data.chosen[i]],
                [data.chosen[j] if n > 1 else 0.0],
                marker="*",
                s=240,
                color="tab:red",
                edgecolors="black",
                label="chosen",
            )
        ax.set_xlim(*data.bounds[i])
        ax.set_xlabel(f"{_symbol(data.names[i])} ({data.units[i]})")
        if n > 1:
            ax.set_ylim(*data.bounds[j])
            ax.set_ylabel(f"{_symbol(data.names[j])} ({data.units[j]})")
        else:
            ax.set_ylabel("f")
        if position == 0:
            ax.legend(loc="best", fontsize="small")
    if scatter is not None:
        fig.colorbar(scatter, ax=fig.axes, label="f (on the most trials the design got)")
    return fig


class RaceData(NamedTuple):
    """The race's contenders per fidelity step.

    Parameters
    ----------
    rounds : tuple of str
        Each contender's round (``"screen"``, ``"refine 1"``, ...).
    n_trials : (n,) int
        Its step, perturbed trials per variant.
    objectives : (n,) float
        Its f at that step.
    lows, highs : (n,) float
        The bootstrap interval of that f (NaN where it was not compared).
    designs : (n,) int
        Which design (the same number at every step of a round).
    outcomes : tuple of str
        What the step decided for it.
    """

    rounds: tuple[str, ...]
    n_trials: np.ndarray
    objectives: np.ndarray
    lows: np.ndarray
    highs: np.ndarray
    designs: np.ndarray
    outcomes: tuple[str, ...]


def race_data(steps: Sequence[Mapping[str, Any]], points: Sequence[Mapping[str, Any]]) -> RaceData:
    """The race figure's numbers from the stored race steps (``RaceStep.to_dict``) of the
    contenders that were compared (those dropped without a comparison are left out)."""
    points = [_as_dict(point) for point in points]
    compared = [s for s in steps if s.get("interval") is not None]
    keys: dict[tuple, int] = {}
    designs = []
    for step in compared:
        values = points[step["index"]]["values"]
        key = (step["round"], *(round(values[n], 12) for n in sorted(values)))
        designs.append(keys.setdefault(key, len(keys)))
    return RaceData(
        rounds=tuple(s["round"] for s in compared),
        n_trials=np.array([s["n_trials"] for s in compared], dtype=int),
        objectives=np.array([s["objective"] for s in compared], float),
        lows=np.array([s["interval"][0] for s in compared], float),
        highs=np.array([s["interval"][1] for s in compared], float),
        designs=np.array(designs, dtype=int),
        outcomes=tuple(s["outcome"] for s in compared),
    )


def plot_race(data: RaceData, fig: Figure | None = None) -> Figure:
    """One panel per round: each contender's f with its interval at each step (trials
    per variant, log scale), a line joining a design's steps; red where it was dropped
    as worse than the leader."""
    rounds = list(dict.fromkeys(data.rounds))
    fig = fig or Figure(figsize=(4.0 * max(1, len(rounds)), 3.6), layout="constrained")
    for position, name in enumerate(rounds):
        ax = fig.add_subplot(1, max(1, len(rounds)), position + 1)
        mask = np.array([r == name for r in data.rounds])
        for design in np.unique(data.designs[mask]):
            rows = np.flatnonzero(mask & (data.designs == design))
            x, f = data.n_trials[rows], data.objectives[rows]
            ax.plot(x, f, color="0.6", linewidth=0.8)
            for row in rows:
                dropped = data.outcomes[row].startswith("dropped")
                # A bootstrap interval of f (a product of indices) need not hold the
                # estimate itself (measured: the trapezoid's leader at f 0.382, its
                # interval [0.382, 0.415] from just above it): a bar then starts at f.
                below = max(0.0, data.objectives[row] - data.lows[row])
                above = max(0.0, data.highs[row] - data.objectives[row])
                ax.errorbar(
                    [data.n_trials[row]],
                    [data.objectives[row]],
                    yerr=[[below], [above]],
                    fmt="o",
                    markersize=4,
                    capsize=2,
                    color="tab:red" if dropped else "tab:blue",
                )
        ax.set_xscale("log", base=2)
        steps = np.unique(data.n_trials[mask])
        ax.set_xticks(steps, [str(k) for k in steps])
        ax.set_xlabel("trials per variant")
        ax.set_ylabel("f with its 95 % interval")
        ax.set_title(name)
    return fig
