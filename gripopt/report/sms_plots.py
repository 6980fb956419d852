"""Plots of the SMS finger stage: the (B, t) feasibility map and the SMS envelope.

Each plot has two halves: ``*_data`` computes the numbers that are drawn
from a :class:`gripopt.part_shaped.stage1.Selection` (or its grid) and from the meshes — SI in,
display units out (mm, mm²), converted here and nowhere else — and is tested on those
numbers; ``plot_*`` only draws them into a bare :class:`matplotlib.figure.Figure` (no
pyplot, so nothing stays open in pyplot's figure list).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, NamedTuple

import numpy as np
import trimesh
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

from gripopt.part_shaped.stage1 import CONSTRAINTS, FeasibilityGrid, Selection

#: Reason codes of :attr:`FeasibilityData.reason_codes`: the index into this tuple.
REASONS: tuple[str, ...] = ("feasible", *CONSTRAINTS)

#: What each constraint means, for the legend of :func:`plot_feasibility`.
REASON_LABELS = {
    "stroke": "stroke: part does not fit the open fingers / fingers meet",
    "support": "support: fingers hit the support clearance",
    "area": "area: A < Amin",
    "alignment": "alignment: patch centroids misaligned",
}

#: One marker per violated constraint (infeasible cells), drawn at the cell centre.
REASON_MARKERS = {
    "stroke": {"marker": "X", "color": "tab:red"},
    "support": {"marker": "v", "color": "tab:orange"},
    "area": {"marker": "o", "color": "white"},
    "alignment": {"marker": "P", "color": "tab:pink"},
}

#: Colours of the envelope figure: nominal solid grey, variants coloured, envelope blue.
NOMINAL_COLOUR = "0.55"
ENVELOPE_COLOUR = "tab:blue"
VARIANT_COLOURS = ("tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown", "tab:pink")

#: Dihedral angle above which an edge is a feature edge (drawn as the variants' outline).
FEATURE_ANGLE = np.radians(30.0)

_M_TO_MM = 1e3
_M2_TO_MM2 = 1e6
_N_COMPACTNESS_LEVELS = 5


# --------------------------------------------------------------------------------------
# Feasibility map


class FeasibilityData(NamedTuple):
    """Everything :func:`plot_feasibility` draws. Maps are indexed ``[i, j]`` = (B[i], t[j]).

    Parameters
    ----------
    B : (nB,) float, mm
        Finger widths of the grid, ascending.
    t : (nt,) float, mm
        Immersion depths of the grid, ascending.
    B_edges : (nB + 1,) float, mm
        Cell edges along B: midpoints between neighbours, the end cells mirrored (a
        single value gets ±5 % of itself, at least ±0.5 mm).
    t_edges : (nt + 1,) float, mm
        Cell edges along t, as ``B_edges`` (a single depth gets at least ±0.5 mm).
    A : (nB, nt) float, mm²
        Contact area A(B, t) = min(|ΓL|, |ΓR|) of each cell (SMS paper, eq. 1).
    reason_codes : (nB, nt) int
        Index into :data:`REASONS` of each cell's reason: 0 feasible, else the first
        violated constraint.
    compactness : (nB, nt) float, mm²
        B² + t² of each cell (eq. 3).
    compactness_levels : (k,) float, mm²
        Levels of the dashed B² + t² = const contours, ascending; the chosen cell's
        value is one of them when there is a chosen cell.
    Amin : float, mm²
        Minimum area per side (eq. 2).
    chosen : (float, float) or None, mm
        (B*, t*); None for a grid without a selection (empty feasible set).
    chosen_index : (int, int) or None
        (i, j) of the chosen cell in the maps.
    chosen_A : float or None, mm²
        A of the chosen cell.
    counts : dict[str, int]
        Cells per reason, every reason of :data:`REASONS` listed; sums to nB·nt.
    """

    B: np.ndarray
    t: np.ndarray
    B_edges: np.ndarray
    t_edges: np.ndarray
    A: np.ndarray
    reason_codes: np.ndarray
    compactness: np.ndarray
    compactness_levels: np.ndarray
    Amin: float
    chosen: tuple[float, float] | None
    chosen_index: tuple[int, int] | None
    chosen_A: float | None
    counts: dict[str, int]


def _edges(centres: np.ndarray) -> np.ndarray:
    if len(centres) == 1:
        half = max(0.05 * abs(centres[0]), 0.5)
        return np.array([centres[0] - half, centres[0] + half])
    middle = 0.5 * (centres[1:] + centres[:-1])
    return np.concatenate(
        [
            [centres[0] - (middle[0] - centres[0])],
            middle,
            [centres[-1] + (centres[-1] - middle[-1])],
        ]
    )


def feasibility_data(selection: Selection | FeasibilityGrid) -> FeasibilityData:
    """The (B, t) grid of a selection as maps in display units (mm, mm²).

    Parameters
    ----------
    selection : Selection or FeasibilityGrid
        From :func:`gripopt.part_shaped.stage1.select_fingers`; a bare grid (e.g. the
        ``grid`` of the :class:`~gripopt.part_shaped.stage1.SMSError` of an empty feasible set)
        gives the same maps without a chosen cell.

    Returns
    -------
    FeasibilityData

    Raises
    ------
    ValueError
        If the grid has duplicate B or t values (the cells do not form a map).
    """
    grid = selection.grid if isinstance(selection, Selection) else selection
    grid_B, grid_t = np.asarray(grid.grid_B, float), np.asarray(grid.grid_t, float)
    n_B, n_t = len(grid_B), len(grid_t)
    if len(np.unique(grid_B)) != n_B or len(np.unique(grid_t)) != n_t:
        raise ValueError(
            "feasibility_data needs distinct grid values; got B = "
            f"{grid_B.tolist()} m, t = {grid_t.tolist()} m"
        )
    # Cells are B-major in the grid's own order; the map is sorted ascending for drawing.
    order_B, order_t = np.argsort(grid_B), np.argsort(grid_t)

    def as_map(values: np.ndarray) -> np.ndarray:
        return np.asarray(values).reshape(n_B, n_t)[np.ix_(order_B, order_t)]

    B = grid_B[order_B] * _M_TO_MM
    t = grid_t[order_t] * _M_TO_MM
    codes = {reason: code for code, reason in enumerate(REASONS)}
    reason_codes = as_map(np.array([codes[str(reason)] for reason in grid.reasons], dtype=int))
    compactness = B[:, None] ** 2 + t[None, :] ** 2

    chosen = chosen_index = chosen_A = None
    if isinstance(selection, Selection):
        i = int(np.flatnonzero(grid_B[order_B] == selection.B)[0])
        j = int(np.flatnonzero(grid_t[order_t] == selection.t)[0])
        chosen_index = (i, j)
        chosen = (float(B[i]), float(t[j]))
        chosen_A = selection.A * _M2_TO_MM2

    levels = np.linspace(compactness.min(), compactness.max(), _N_COMPACTNESS_LEVELS + 2)[1:-1]
    if chosen is not None:
        star = chosen[0] ** 2 + chosen[1] ** 2
        # the chosen level replaces the nearest regular one, so the contours stay spread
        levels[np.argmin(np.abs(levels - star))] = star
    levels = np.unique(levels[levels > 0])

    return FeasibilityData(
        B=B,
        t=t,
        B_edges=_edges(B),
        t_edges=_edges(t),
        A=as_map(grid.A) * _M2_TO_MM2,
        reason_codes=reason_codes,
        compactness=compactness,
        compactness_levels=levels,
        Amin=grid.Amin * _M2_TO_MM2,
        chosen=chosen,
        chosen_index=chosen_index,
        chosen_A=chosen_A,
        counts={reason: int(np.sum(reason_codes == code)) for code, reason in enumerate(REASONS)},
    )


def plot_feasibility(data: FeasibilityData, fig: Figure | None = None) -> Figure:
    """Draw :func:`feasibility_data`: A(B, t) as a colour map with the constraints on top.

    Infeasible cells are dimmed and carry one marker per reason (:data:`REASON_MARKERS`,
    legend naming the constraint); dashed circles are the B² + t² = const contours, the
    solid red line the A = Amin contour and a gold star the chosen (B*, t*).
    Artists carry gids for tests and readers: ``"A"`` (the mesh), ``"reason:<name>"``,
    ``"compactness"``, ``"Amin"`` and ``"chosen"``.

    Parameters
    ----------
    data : FeasibilityData
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; by default a new one (no pyplot).

    Returns
    -------
    matplotlib.figure.Figure
        With one axes for the map and one for its colour bar.
    """
    if fig is None:
        fig = Figure(figsize=(7.5, 5.6), layout="constrained")
    ax = fig.add_subplot()
    finite = data.A[np.isfinite(data.A)]
    vmax = max(float(finite.max()) if finite.size else 0.0, data.Amin, 1e-12)
    mesh = ax.pcolormesh(
        data.B_edges, data.t_edges, data.A.T, cmap="viridis", vmin=0.0, vmax=vmax, shading="flat"
    )
    mesh.set_gid("A")
    fig.colorbar(mesh, ax=ax, label="contact area A(B, t) [mm²]")
    infeasible = np.ma.masked_where(data.reason_codes.T == 0, np.ones(data.reason_codes.T.shape))
    ax.pcolormesh(
        data.B_edges,
        data.t_edges,
        infeasible,
        cmap="gray",
        vmin=0,
        vmax=1,
        alpha=0.45,
        shading="flat",
    )

    handles: list[Any] = []
    B_grid, t_grid = np.meshgrid(data.B, data.t, indexing="ij")
    for code, reason in enumerate(REASONS[1:], start=1):
        cells = data.reason_codes == code
        if not cells.any():
            continue
        style = REASON_MARKERS[reason]
        points = ax.scatter(
            B_grid[cells],
            t_grid[cells],
            s=42,
            marker=style["marker"],
            c=style["color"],
            edgecolors="black",
            linewidths=0.7,
            zorder=4,
            label=f"{REASON_LABELS[reason]} ({data.counts[reason]})",
        )
        points.set_gid(f"reason:{reason}")
        handles.append(points)

    # B² + t² = r² are quarter circles: drawn analytically, so any grid shape works.
    x_low, x_high = data.B_edges[0], data.B_edges[-1]
    y_low, y_high = data.t_edges[0], data.t_edges[-1]
    angle = np.linspace(0.0, 0.5 * math.pi, 361)
    for position, level in enumerate(data.compactness_levels):
        radius = math.sqrt(level)
        (line,) = ax.plot(
            radius * np.cos(angle),
            radius * np.sin(angle),
            linestyle="--",
            linewidth=0.9,
            color="white",
            alpha=0.8,
            zorder=3,
            gid="compactness",
            label="B² + t² = const" if position == 0 else None,
        )
        if position == 0:
            handles.append(line)

    if min(data.A.shape) >= 2 and finite.size and finite.min() < data.Amin < finite.max():
        ax.contour(
            data.B,
            data.t,
            data.A.T,
            levels=[data.Amin],
            colors="tab:red",
            linewidths=1.6,
            zorder=3,
        ).set_gid("Amin")
        handles.append(Line2D([], [], color="tab:red", linewidth=1.6, label="A = Amin"))

    if data.chosen is not None:
        (star,) = ax.plot(
            [data.chosen[0]],
            [data.chosen[1]],
            linestyle="none",
            marker="*",
            markersize=18,
            markerfacecolor="gold",
            markeredgecolor="black",
            zorder=5,
            gid="chosen",
            label=f"chosen B* = {data.chosen[0]:.3g} mm, t* = {data.chosen[1]:.3g} mm "
            f"(A = {data.chosen_A:.4g} mm²)",
        )
        handles.append(star)

    ax.set_xlim(x_low, x_high)
    ax.set_ylim(y_low, y_high)
    ax.set_xlabel("finger width B [mm]")
    ax.set_ylabel("immersion depth t [mm]")
    n_feasible, n_cells = data.counts["feasible"], data.reason_codes.size
    ax.set_title(
        f"SMS feasibility: A(B, t), Amin = {data.Amin:.4g} mm² "
        f"({n_feasible} of {n_cells} cells feasible)",
        fontsize="medium",
    )
    if handles:
        fig.legend(
            handles=handles,
            loc="outside lower center",
            ncols=2,
            fontsize="small",
            facecolor="0.85",
        )
    return fig


# --------------------------------------------------------------------------------------
# Envelope


class EnvelopeMesh(NamedTuple):
    """One mesh of :class:`EnvelopeData`.

    Parameters
    ----------
    name : str
        ``"nominal"``, ``"variant 1"``, ... or ``"SMS envelope"``.
    kind : str
        ``"nominal"``, ``"variant"`` or ``"envelope"``.
    triangles : (m, 3, 3) float, mm
        The faces drawn: every ``stride``-th face of the mesh, m ≤ max_faces.
    n_faces : int
        Faces of the full mesh.
    stride : int
        1 = every face drawn.
    edges : (e, 2, 3) float, mm
        Feature edges (dihedral angle > :data:`FEATURE_ANGLE`) of the full mesh, every
        ``stride``-th one: the outline the variants are drawn with.
    bounds : (2, 3) float, mm
        Axis-aligned bounds of the full mesh (not of the drawn faces).
    section : (s, 2, 2) float, mm
        Segments (x, z) of the full mesh's section with the plane y = ``section_y``.
    """

    name: str
    kind: str
    triangles: np.ndarray
    n_faces: int
    stride: int
    edges: np.ndarray
    bounds: np.ndarray
    section: np.ndarray


class EnvelopeData(NamedTuple):
    """Everything :func:`plot_envelope` draws.

    Parameters
    ----------
    meshes : tuple of EnvelopeMesh
        The nominal part, its variants in order, then the SMS envelope.
    section_y : float, mm
        y of the section plane of the second view.
    bounds : (2, 3) float, mm
        Bounds of all meshes together.
    """

    meshes: tuple[EnvelopeMesh, ...]
    section_y: float
    bounds: np.ndarray


def _plane_section(triangles: np.ndarray, y: float) -> np.ndarray:
    """(s, 2, 2) segments (x, z) where the triangles cross the plane at ``y``.

    A vertex exactly on the plane counts as above it, so every crossing triangle has
    exactly two crossing edges and nothing is counted twice.
    """
    above = triangles[:, :, 1] >= y
    crossing = above.any(axis=1) & ~above.all(axis=1)
    tri = triangles[crossing]
    above = above[crossing]
    start, end = tri, np.roll(tri, -1, axis=1)  # edges (0, 1), (1, 2), (2, 0)
    cut = above != np.roll(above, -1, axis=1)
    d_start = start[:, :, 1] - y
    d_end = end[:, :, 1] - y
    with np.errstate(invalid="ignore", divide="ignore"):
        weight = np.where(cut, d_start / (d_start - d_end), 0.0)
    points = start + weight[:, :, None] * (end - start)
    # the two cut edges of each triangle, in edge order
    first_two = np.argsort(~cut, axis=1, kind="stable")[:, :2]
    chosen = np.take_along_axis(points, first_two[:, :, None], axis=1)
    return chosen[:, :, [0, 2]]


def _envelope_mesh(
    mesh: trimesh.Trimesh, name: str, kind: str, max_faces: int, section_y: float
) -> EnvelopeMesh:
    triangles = np.asarray(mesh.triangles, dtype=float) * _M_TO_MM
    n_faces = len(triangles)
    stride = max(1, math.ceil(n_faces / max_faces))
    sharp = np.asarray(mesh.face_adjacency_angles) > FEATURE_ANGLE
    edges = np.asarray(mesh.vertices, dtype=float)[mesh.face_adjacency_edges[sharp]] * _M_TO_MM
    return EnvelopeMesh(
        name=name,
        kind=kind,
        triangles=triangles[::stride],
        n_faces=n_faces,
        stride=stride,
        edges=edges.reshape(-1, 2, 3)[::stride],
        bounds=np.asarray(mesh.bounds, dtype=float) * _M_TO_MM,
        section=_plane_section(triangles, section_y),
    )


def envelope_data(
    nominal: trimesh.Trimesh,
    variants: Sequence[trimesh.Trimesh],
    envelope: trimesh.Trimesh,
    *,
    max_faces: int = 4000,
    section_y: float = 0.0,
) -> EnvelopeData:
    """The part, its variants and the SMS envelope as drawable triangles in mm.

    Meshes larger than ``max_faces`` are sub-sampled for drawing (every k-th face, k =
    ceil(faces / max_faces)): no decimation library needed, and the drawing stays fast;
    the bounds and the section are taken from the full meshes.

    Parameters
    ----------
    nominal : trimesh.Trimesh, m
        TCP frame (docs/concepts.md), as given to
        :func:`~gripopt.part_shaped.envelope.worst_case_mesh`.
    variants : sequence of trimesh.Trimesh, m
    envelope : trimesh.Trimesh, m
        From :func:`gripopt.part_shaped.envelope.sms_envelope`.
    max_faces : int, default 4000
        Most faces drawn per mesh (≥ 1).
    section_y : float, m, default 0
        y of the section plane (the fingers are centred on y = 0).

    Returns
    -------
    EnvelopeData
    """
    if max_faces < 1:
        raise ValueError(f"The 'max_faces' parameter must be >= 1. Got {max_faces!r} instead.")
    y = section_y * _M_TO_MM
    meshes = (
        _envelope_mesh(nominal, "nominal", "nominal", max_faces, y),
        *(
            _envelope_mesh(variant, f"variant {i}", "variant", max_faces, y)
            for i, variant in enumerate(variants, start=1)
        ),
        _envelope_mesh(envelope, "SMS envelope", "envelope", max_faces, y),
    )
    stacked = np.stack([item.bounds for item in meshes])
    bounds = np.array([stacked[:, 0].min(axis=0), stacked[:, 1].max(axis=0)])
    return EnvelopeData(meshes=meshes, section_y=y, bounds=bounds)


def _style(item: EnvelopeMesh, position: int) -> dict[str, Any]:
    if item.kind == "nominal":
        return {"colour": NOMINAL_COLOUR, "alpha": 1.0, "linewidth": 2.2, "linestyle": "-"}
    if item.kind == "envelope":
        return {"colour": ENVELOPE_COLOUR, "alpha": 0.15, "linewidth": 1.4, "linestyle": "-"}
    colour = VARIANT_COLOURS[position % len(VARIANT_COLOURS)]
    return {"colour": colour, "alpha": 0.3, "linewidth": 1.0, "linestyle": "--"}


def plot_envelope(data: EnvelopeData, fig: Figure | None = None) -> Figure:
    """Draw :func:`envelope_data` in two views: oblique 3-D and the x–z section.

    Left: the nominal part solid grey (shaded ``Poly3DCollection``), each variant as its
    coloured feature edges, the SMS envelope translucent blue on top, equal aspect. Right:
    the section at y = ``section_y`` seen along y — the contact section the fingers
    meet — nominal grey, variants dashed, envelope blue. Collections and lines carry the
    mesh name as gid.

    Parameters
    ----------
    data : EnvelopeData
    fig : matplotlib.figure.Figure, optional
        An empty figure to draw into; by default a new one (no pyplot).

    Returns
    -------
    matplotlib.figure.Figure
        With two axes: the 3-D view, then the section.
    """
    if fig is None:
        fig = Figure(figsize=(11.0, 5.2), layout="constrained")
    ax3d = fig.add_subplot(1, 2, 1, projection="3d")
    ax2d = fig.add_subplot(1, 2, 2)

    # mplot3d sorts whole collections by depth, which flips their order as the view
    # turns; a fixed order reads better: solid part, variant outlines, envelope on top.
    ax3d.computed_zorder = False
    handles: list[Any] = []
    variant_position = 0
    for item in data.meshes:
        style = _style(item, variant_position)
        if item.kind == "variant":
            variant_position += 1
            artist = Line3DCollection(
                item.edges, colors=style["colour"], linewidths=1.1, alpha=0.9, zorder=2
            )
        elif item.kind == "nominal":
            # shading needs real edge colours (it shades them too); width 0 hides them
            artist = Poly3DCollection(
                item.triangles,
                facecolors=style["colour"],
                edgecolors=style["colour"],
                linewidths=0.0,
                shade=True,
                zorder=1,
            )
        else:
            artist = Poly3DCollection(
                item.triangles,
                facecolors=style["colour"],
                edgecolors="none",
                alpha=style["alpha"],
                zorder=3,
            )
        artist.set_gid(item.name)
        ax3d.add_collection3d(artist)

        segments = LineCollection(
            item.section,
            colors=style["colour"],
            linewidths=style["linewidth"],
            linestyles=style["linestyle"],
            zorder=3 if item.kind == "nominal" else 2,
        )
        segments.set_gid(item.name)
        ax2d.add_collection(segments)
        label = item.name if item.stride == 1 else f"{item.name} (1 in {item.stride} faces)"
        if item.kind == "variant":
            handles.append(Line2D([], [], color=style["colour"], linestyle="--", label=label))
        else:
            handles.append(
                Patch(
                    facecolor=style["colour"],
                    edgecolor=style["colour"],
                    alpha=max(style["alpha"], 0.4),
                    label=label,
                )
            )

    low, high = data.bounds
    centre, half = 0.5 * (low + high), 0.5 * float(np.max(high - low)) * 1.05 or 1.0
    ax3d.set_xlim(centre[0] - half, centre[0] + half)
    ax3d.set_ylim(centre[1] - half, centre[1] + half)
    ax3d.set_zlim(centre[2] - half, centre[2] + half)
    ax3d.set_box_aspect((1.0, 1.0, 1.0))
    ax3d.view_init(elev=25.0, azim=-60.0)
    ax3d.set_xlabel("x [mm]")
    ax3d.set_ylabel("y [mm]")
    ax3d.set_zlabel("z [mm]")
    ax3d.set_title("part, variants and SMS envelope", fontsize="medium")

    margin = 0.05 * float(np.max(high - low)) or 1.0
    ax2d.set_xlim(low[0] - margin, high[0] + margin)
    ax2d.set_ylim(low[2] - margin, high[2] + margin)
    ax2d.set_aspect("equal")
    ax2d.set_xlabel("x (closing direction) [mm]")
    ax2d.set_ylabel("z (approach) [mm]")
    ax2d.set_title(f"section at y = {data.section_y:.3g} mm, seen along y", fontsize="medium")
    ax2d.grid(True, alpha=0.3)
    fig.suptitle("SMS envelope (TCP frame)")
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncols=min(len(handles), 4),
        fontsize="small",
    )
    return fig


__all__ = [
    "REASONS",
    "REASON_LABELS",
    "REASON_MARKERS",
    "EnvelopeData",
    "EnvelopeMesh",
    "FeasibilityData",
    "envelope_data",
    "feasibility_data",
    "plot_envelope",
    "plot_feasibility",
]
