"""Figures of ``gripopt crosscheck``: outcome confusion matrices and the objective along a
slice on both engines."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

ENGINE_STYLES = {"pybullet": ("tab:blue", "o-"), "mujoco": ("tab:orange", "s--")}


def plot_confusion(
    matrices: Sequence[np.ndarray],
    titles: Sequence[str],
    statuses: Sequence[str],
    fig: Figure | None = None,
) -> Figure:
    """One confusion matrix per design: trials by outcome, pybullet rows, MuJoCo columns."""
    n = max(1, len(matrices))
    fig = fig or Figure(figsize=(3.2 * n + 0.5, 3.6), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    short = [s[:4] for s in statuses]
    for ax, matrix, title in zip(axes, matrices, titles):
        ax.imshow(matrix, cmap="Blues")
        for (i, j), count in np.ndenumerate(matrix):
            if count:
                ax.text(
                    j,
                    i,
                    str(count),
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if count > matrix.max() / 2 else "black",
                )
        ax.set_xticks(range(len(statuses)), short, fontsize=7)
        ax.set_yticks(range(len(statuses)), short, fontsize=7)
        ax.set_xlabel("MuJoCo")
        ax.set_ylabel("pybullet")
        ax.set_title(title, fontsize=8)
    return fig


def plot_slice(
    values: np.ndarray,
    objective: dict[str, np.ndarray],
    variable: str,
    unit: str,
    scale: float,
    fig: Figure | None = None,
) -> Figure:
    """The objective f along the slice of ``variable`` on each engine (values × scale in
    ``unit``)."""
    fig = fig or Figure(figsize=(5.5, 3.6), layout="constrained")
    ax = fig.add_subplot()
    for engine, f in objective.items():
        colour, style = ENGINE_STYLES.get(engine, ("black", "x-"))
        ax.plot(np.asarray(values) * scale, f, style, color=colour, label=engine)
    ax.set_xlabel(f"{variable} ({unit})" if unit else variable)
    ax.set_ylabel("objective f")
    ax.grid(True, alpha=0.3)
    ax.legend()
    return fig
