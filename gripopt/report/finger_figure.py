"""The finger alone, its design variables labelled: a section through its middle.

``finger_section_data`` cuts the finger's meshes (the rigid finger, or base and insert)
with the plane y = 0 of the left-finger frame and keeps the cut as line segments in the
x–z plane; ``plot_finger_section`` draws them with the design's values and, for a slot
of the cutout convention, its depth d and bottom width w dimensioned.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import NamedTuple

import numpy as np
import trimesh
from matplotlib.axes import Axes
from matplotlib.figure import Figure

__all__ = ["FingerSection", "finger_section_data", "plot_finger_section", "slot_of"]

#: The colours of the finger's parts in the section.
PART_COLOURS = {"finger": "tab:blue", "base": "tab:blue", "insert": "tab:green"}


class FingerSection(NamedTuple):
    """What the finger figure draws, in mm.

    Parameters
    ----------
    segments : dict of str to (n, 2, 2) float, mm
        Per part ("finger", or "base" and "insert"), the cut's line segments as
        ((x0, z0), (x1, z1)) in the left-finger frame (face plane x = 0).
    labels : tuple of str
        "name = value unit" of every design variable, in the family's order.
    slot : (d, w, z_centre) in mm, or None
        The slot to dimension (the cutout family's), None otherwise.
    title : str
    """

    segments: dict[str, np.ndarray]
    labels: tuple[str, ...]
    slot: tuple[float, float, float] | None
    title: str


def finger_section_data(
    meshes: Mapping[str, trimesh.Trimesh],
    labels: tuple[str, ...],
    slot: tuple[float, float, float] | None,
    title: str,
) -> FingerSection:
    """Cut the meshes (m, left-finger frame) with the plane y = 0.

    Parameters
    ----------
    meshes : mapping of part name to trimesh.Trimesh, m
    labels : tuple of str
        The design variables with their values, as they should read.
    slot : (d, w, z_centre), m, or None
        A slot of the cutout convention to dimension.
    title : str
    """
    segments = {}
    for name, mesh in meshes.items():
        lines = trimesh.intersections.mesh_plane(mesh, (0.0, 1.0, 0.0), (0.0, 0.0, 0.0))
        segments[name] = np.asarray(lines)[:, :, [0, 2]] * 1e3
    shown_slot = None if slot is None else tuple(float(v) * 1e3 for v in slot)
    return FingerSection(segments, tuple(labels), shown_slot, title)


def plot_finger_section(data: FingerSection, ax: Axes | None = None) -> Axes:
    """Draw the section, the slot's d and w, and the design's values."""
    if ax is None:
        figure = Figure(figsize=(6.4, 5.2))
        figure.subplots_adjust(left=0.12, right=0.68)
        ax = figure.add_subplot()
    for name, segments in data.segments.items():
        colour = PART_COLOURS.get(name, "tab:gray")
        for i, segment in enumerate(segments):
            ax.plot(
                segment[:, 0], segment[:, 1], color=colour, lw=1.2, label=name if i == 0 else None
            )
    if data.slot is not None and data.slot[0] > 0:
        d, w, centre = data.slot
        arrow = dict(arrowstyle="<->", lw=0.8)
        ax.annotate("", (-d, centre + w / 2 + 1.0), (0.0, centre + w / 2 + 1.0), arrowprops=arrow)
        ax.text(-d / 2, centre + w / 2 + 1.5, "d", ha="center", fontsize=9)
        if w > 0:
            ax.annotate(
                "", (-d - 0.6, centre - w / 2), (-d - 0.6, centre + w / 2), arrowprops=arrow
            )
            ax.text(-d - 1.0, centre, "w", ha="right", va="center", fontsize=9)
    ax.text(
        1.04,
        0.5,
        "\n".join(data.labels),
        transform=ax.transAxes,
        ha="left",
        va="center",
        fontsize=9,
        family="monospace",
        bbox=dict(boxstyle="round", facecolor="white", alpha=0.9),
    )
    points = np.concatenate([s.reshape(-1, 2) for s in data.segments.values() if len(s)])
    low, high = points[:, 1].min(), points[:, 1].max()
    centre = data.slot[2] if data.slot is not None else 0.0
    # The part's end of the finger: from 25 mm below the TCP (or the slot) to the tip.
    ax.set_ylim(max(low, min(centre, 0.0) - 25.0) - 1.0, high + 2.0)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x, closing direction (mm; finger face at 0)")
    ax.set_ylabel("z, along the finger (mm; TCP at 0)")
    ax.set_title(data.title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8)
    return ax


def slot_of(design_values: Mapping[str, float], family: str, cut_position: float):
    """(d, w, z_centre) of a design's slot in the cutout convention, or None."""
    if family != "cutout" or design_values.get("d", 0.0) <= 0:
        return None
    return (design_values["d"], design_values["w"], cut_position)
