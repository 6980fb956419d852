"""Picture of planned grasps: the part with the top grasps' finger pairs, numbered.

Two halves: :func:`grasps_data` computes what is drawn — the part's
vertices and each grasp's two finger rectangles projected on two orthographic views of
the part's mesh frame, in mm — and :func:`plot_grasps` only draws it.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import trimesh
from matplotlib.figure import Figure

from gripopt.planning.grasps import Grasp

__all__ = ["GraspsData", "grasps_data", "plot_grasps"]

#: The two orthographic views: (name, the two mesh-frame axes drawn).
VIEWS = (("top (x–y)", (0, 1)), ("front (x–z)", (0, 2)))

MM = 1e-3


class GraspsData(NamedTuple):
    """What :func:`plot_grasps` draws, in mm.

    Attributes
    ----------
    views : tuple of str
        Names of the views.
    axes : (2, 2) int
        Mesh-frame axes (0 = x, 1 = y, 2 = z) drawn horizontally and vertically per view.
    vertices : (2, n, 2) float, mm
        Part vertices projected on each view.
    fingers : (k, 2, 2, 5, 2) float, mm
        Per grasp, per view, per finger (left, right): the closed outline (4 corners and
        the first again) of the finger's inner contact face (B × L at x = ∓width/2 in
        the TCP frame), projected.
    contacts : (k, 2, 2, 2) float, mm
        Per grasp, per view, the two contact points projected.
    labels : tuple of str
        "1", "2", ... in rank order.
    triangles : (2, m, 3, 2) float, mm
        The part's triangles projected on each view, far ones first (drawn over by the
        near ones).
    shades : (2, m) float
        Per view and triangle, |cos| of the angle between its normal and the view
        direction: 1 faces the viewer, 0 is seen edge-on.
    legend : tuple of str
        Per grasp, "rank: score, width".
    """

    views: tuple[str, ...]
    axes: np.ndarray
    vertices: np.ndarray
    fingers: np.ndarray
    contacts: np.ndarray
    labels: tuple[str, ...]
    triangles: np.ndarray
    shades: np.ndarray
    legend: tuple[str, ...]


def _finger_faces(grasp: Grasp, width: float, length: float, tcp_offset: float) -> np.ndarray:
    """(2, 4, 3) m, corners of the two inner finger faces in the part's mesh frame."""
    half = width / 2
    corners_yz = np.array(
        [
            [-half, -tcp_offset],
            [half, -tcp_offset],
            [half, length - tcp_offset],
            [-half, length - tcp_offset],
        ]
    )
    faces = []
    for side in (-1.0, 1.0):
        x = np.full((4, 1), side * grasp.width / 2)
        faces.append(np.hstack([x, corners_yz]))
    faces = np.array(faces)  # TCP frame
    part_from_tcp = np.linalg.inv(grasp.tcp_from_part)
    return faces @ part_from_tcp[:3, :3].T + part_from_tcp[:3, 3]


def grasps_data(
    mesh: trimesh.Trimesh,
    grasps: Sequence[Grasp],
    *,
    finger_width: float = 0.025,
    finger_length: float = 0.1,
    tcp_offset: float = 0.075,
) -> GraspsData:
    """Project the part and the fingers of each grasp on two views of the mesh frame.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The part, m, in the frame the grasps were planned in.
    grasps : sequence of Grasp
        Best first (as :func:`gripopt.planning.grasps.plan_grasps` returns them).
    finger_width, finger_length, tcp_offset : float, m
        The fingers the grasps were planned with.

    Returns
    -------
    data : GraspsData
    """
    axes = np.array([pair for _, pair in VIEWS])
    vertices = np.asarray(mesh.vertices) / MM
    faces = [_finger_faces(g, finger_width, finger_length, tcp_offset) / MM for g in grasps]
    faces = np.array(faces).reshape(-1, 2, 4, 3)
    closed = np.concatenate([faces, faces[:, :, :1]], axis=2)  # (k, 2 fingers, 5, 3)
    contacts = np.array([g.contacts for g in grasps]).reshape(-1, 2, 3) / MM
    triangles, shades = [], []
    for pair in axes:
        depth_axis = ({0, 1, 2} - set(pair.tolist())).pop()
        corners = vertices[np.asarray(mesh.faces)]  # (m, 3, 3) mm
        order = np.argsort(corners[:, :, depth_axis].mean(axis=1))  # far (low) first
        triangles.append(corners[order][..., pair])
        shades.append(np.abs(np.asarray(mesh.face_normals)[order, depth_axis]))
    return GraspsData(
        views=tuple(name for name, _ in VIEWS),
        axes=axes,
        vertices=np.stack([vertices[:, pair] for pair in axes]),
        fingers=np.stack([closed[..., pair] for pair in axes], axis=1),
        contacts=np.stack([contacts[..., pair] for pair in axes], axis=1),
        labels=tuple(str(k + 1) for k in range(len(grasps))),
        triangles=np.stack(triangles),
        shades=np.stack(shades),
        legend=tuple(
            f"{k + 1}: score {g.score:.2f}, width {g.width / MM:.1f} mm"
            for k, g in enumerate(grasps)
        ),
    )


def plot_grasps(data: GraspsData, fig: Figure | None = None) -> Figure:
    """Draw the part (projected vertices) and every grasp's finger faces, numbered.

    Parameters
    ----------
    data : GraspsData
        From :func:`grasps_data`.
    fig : matplotlib.figure.Figure or None
        Figure to draw into (cleared); a new one if None.

    Returns
    -------
    fig : matplotlib.figure.Figure
    """
    if fig is None:
        fig = Figure(figsize=(10, 5), layout="constrained")
    fig.clear()
    from matplotlib import patheffects
    from matplotlib.collections import PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    names = "xyz"
    colours = [f"C{k % 10}" for k in range(len(data.labels))]
    outline = [patheffects.withStroke(linewidth=3, foreground="white")]
    for view, ax in enumerate(fig.subplots(1, len(data.views))):
        horizontal, vertical = data.axes[view]
        grey = 0.45 + 0.45 * data.shades[view]  # lit faces light, edge-on faces dark
        ax.add_collection(
            PolyCollection(
                data.triangles[view],
                facecolors=np.repeat(grey[:, None], 3, axis=1),
                edgecolors="none",
                zorder=1,
            )
        )
        ax.autoscale_view()
        for k, label in enumerate(data.labels):
            for finger in data.fingers[k, view]:
                ax.plot(*finger.T, color=colours[k], linewidth=1.4, zorder=2)
            ax.plot(*data.contacts[k, view].T, "o--", color=colours[k], markersize=4, zorder=3)
            ax.annotate(
                label,
                data.contacts[k, view][1],
                xytext=(6, 4),
                textcoords="offset points",
                color=colours[k],
                fontweight="bold",
                fontsize=11,
                path_effects=outline,
                zorder=4,
            )
        ax.set_aspect("equal")
        ax.set_title(data.views[view])
        ax.set_xlabel(f"{names[horizontal]} (mm)")
        ax.set_ylabel(f"{names[vertical]} (mm)")
    handles = [Patch(facecolor="0.7", label="part")] + [
        Line2D([], [], color=colours[k], marker="o", label=text)
        for k, text in enumerate(data.legend)
    ]
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(3, len(handles)),
        fontsize=8,
        title="grasps, best first: finger faces and contact points",
    )
    return fig
