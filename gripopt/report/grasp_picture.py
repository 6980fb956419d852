"""The best fingers holding the part: a shaded, labelled picture for the run report.

:func:`gripopt.report.grasp_seating.grasp_picture_data` seats both fingers on the part
along the closing axis, marks the finger faces in contact, carries the mounting holes into
the TCP frame and measures the finger; ``plot_grasp_picture`` draws an oblique 3-D view
of both fingers with the part, and a view along the closing axis onto the left finger's
inner face around the part.

The frames are :mod:`gripopt.report.grasp_seating`'s: the TCP frame (x the closing
direction, z along the fingers), the fingers seated in it.

Shading is Lambertian from a fixed light per view; faces turned away from a view are
culled (the meshes are closed), so mplot3d's painter's algorithm (mean depth per
polygon) cannot show back faces through front ones. Both views are orthographic.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from gripopt.report.grasp_seating import GraspPicture

__all__ = ["CONTACT_COLOUR", "FINGER_COLOUR", "PART_COLOUR", "plot_grasp_picture"]

#: Face colours (RGB, 0–1) before shading: light, so that shading has room to darken.
FINGER_COLOUR = (0.45, 0.65, 0.95)
CONTACT_COLOUR = (1.0, 0.55, 0.10)
PART_COLOUR = (0.80, 0.80, 0.80)
HOLE_COLOUR = "crimson"
#: Line style of a hole ring whose mouth is on the far side of the drawing.
HIDDEN = (0, (2.0, 1.5))
#: Least vertical distance between two hole labels, axes fraction.
LABEL_SPACING = 0.045

#: Brightness of a face turned away from the light (the rest is diffuse); a contact face
#: is shaded less, so that it stays orange and does not turn dark brown.
AMBIENT, CONTACT_AMBIENT = 0.25, 0.7
#: The part's opacity in the oblique view and in the view along x (see-through, so it
#: does not hide the contact it makes).
OBLIQUE_PART_ALPHA, ALONG_X_PART_ALPHA = 0.5, 0.3
#: The view along x spans this many times the part's largest extent (in y and in z).
ZOOM = 3.0

#: Drawn in mm.
_M_TO_MM = 1e3


class _View(NamedTuple):
    """mplot3d's (elevation, azimuth) in degrees, and the direction towards the light."""

    elev: float
    azim: float
    light: tuple[float, float, float]


#: Sees the +x, -y and +z faces; lit from above and in front so that these three get
#: clearly different brightnesses (0.44, 0.66, 0.85).
OBLIQUE_VIEW = _View(22.0, -58.0, (0.25, -0.55, 0.80))
#: From +x along -x, onto the left finger's inner face, lit nearly head-on (0.95) so that
#: the walls of a slot across it, leaning up or down, both stay light (an upper wall
#: faces away from a light from above), while the part's curved faces still shade.
ALONG_X_VIEW = _View(0.0, 0.0, (0.95, -0.30, 0.10))

# --- drawing ----------------------------------------------------------------------------


def _eye(view: _View) -> np.ndarray:
    """(3,): unit vector from the scene towards the camera of mplot3d's (elev, azim)."""
    elev, azim = np.radians((view.elev, view.azim))
    return np.array([np.cos(elev) * np.cos(azim), np.cos(elev) * np.sin(azim), np.sin(elev)])


def _polygons(piece, view):
    """A piece (mesh, face mask, RGB, alpha, ambient): its faces turned towards the camera
    as (n, 3, 3) mm triangles and their (n, 4) RGBA, Lambert-shaded by the view's light."""
    mesh, faces, colour, alpha, ambient = piece
    normals, triangles = mesh.face_normals[faces], mesh.triangles[faces]
    front = normals @ _eye(view) > 1e-9
    light = np.asarray(view.light) / np.linalg.norm(view.light)
    brightness = ambient + (1.0 - ambient) * np.clip(normals[front] @ light, 0.0, 1.0)
    rgb = np.clip(np.asarray(colour) * brightness[:, None], 0.0, 1.0)
    return triangles[front] * _M_TO_MM, np.column_stack([rgb, np.full(len(rgb), alpha)])


def _finger_pieces(mesh, contact):
    return [
        (mesh, ~contact, FINGER_COLOUR, 1.0, AMBIENT),
        (mesh, contact, CONTACT_COLOUR, 1.0, CONTACT_AMBIENT),
    ]


def _draw_pieces(ax, pieces, view, zorder=1, linewidth=0.7):
    """One collection, so mplot3d's depth sort orders its faces against each other (it
    sorts a collection's polygons by their mean depth, and whole collections by zorder)."""
    drawn = [_polygons(piece, view) for piece in pieces]
    facecolours = np.concatenate([colours for _, colours in drawn])
    # edges in the face colour cover the antialiasing seams between faces (and widen a
    # thin contact band); a translucent face gets none, they would show its triangulation
    edgecolours = facecolours.copy()
    edgecolours[facecolours[:, 3] < 1.0, 3] = 0.0
    collection = Poly3DCollection(
        np.concatenate([triangles for triangles, _ in drawn]),
        facecolors=facecolours,
        edgecolors=edgecolours,
        linewidths=linewidth,
        zorder=zorder,
    )
    ax.add_collection3d(collection)
    return collection


def _cut(mesh, faces, low, high):
    """The ``faces`` (mask) of ``mesh`` cut to the y–z window ``low``–``high`` (m)."""
    vertices, faces = mesh.vertices, mesh.faces[faces]
    for normal, origin in zip(np.vstack([np.eye(3)[1:], -np.eye(3)[1:]]), (low, low, high, high)):
        if len(faces):
            vertices, faces = trimesh.intersections.slice_faces_plane(
                vertices, faces, normal, origin
            )[:2]
    return trimesh.Trimesh(vertices, faces, process=False)


def _oblique_view(data: GraspPicture) -> _View:
    """OBLIQUE_VIEW, or its mirror from below if that sees more contact area (a slot's
    upper wall faces down)."""
    x, y, z = OBLIQUE_VIEW.light
    below = _View(-OBLIQUE_VIEW.elev, OBLIQUE_VIEW.azim, (x, y, -z))

    def seen(view):
        return sum(
            float(
                np.clip(mesh.face_normals[contact] @ _eye(view), 0.0, None)
                @ mesh.area_faces[contact]
            )
            for mesh, contact in ((data.left, data.contact_left), (data.right, data.contact_right))
        )

    return below if seen(below) > 1.5 * seen(OBLIQUE_VIEW) else OBLIQUE_VIEW


def _ring(centre, axis, diameter, n=48):
    """(n + 1, 3) mm: the circle of ``diameter`` (m) about ``axis`` through ``centre`` (m)."""
    helper = np.array([0.0, 0.0, 1.0]) if abs(axis[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    v = np.cross(axis, u)
    angle = np.linspace(0.0, 2.0 * np.pi, n + 1)[:, None]
    points = centre + 0.5 * diameter * (np.cos(angle) * u + np.sin(angle) * v)
    return points * _M_TO_MM


def _frame_axes(ax, low, high, view):
    """Equal-scale limits (mm), the view, orthographic projection, ticks and labels."""
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(tuple(np.maximum(high - low, 1e-6)))
    ax.view_init(elev=view.elev, azim=view.azim)
    ax.set_proj_type("ortho")
    # the marks go over the meshes: a hidden hole's ring should still show
    ax.computed_zorder = False
    for axis, label in zip(
        (ax.xaxis, ax.yaxis, ax.zaxis),
        ("x, closing (mm)", "y, across (mm)", "z, along finger (mm)"),
    ):
        axis.set_major_locator(MaxNLocator(nbins=4, steps=[1, 2, 5, 10]))
        axis.set_label_text(label, fontsize=8)
        axis.set_pane_color((0.96, 0.96, 0.96, 1.0))
    ax.tick_params(labelsize=7, pad=1)


def _axes_fraction(ax, points_mm: np.ndarray) -> np.ndarray:
    """(n, 2): where 3-D points (mm) land in ``ax``'s current view, in axes fraction."""
    x, y, _ = proj3d.proj_transform(*np.asarray(points_mm, dtype=float).T, ax.get_proj())
    to_fraction = ax.transData + ax.transAxes.inverted()
    return to_fraction.transform(np.column_stack([x, y]))


def _mark_holes(ax, holes, view, low, high):
    """Rings at the holes (dashed when the hole enters from the far side) and one label per
    hole name in a column just right of the drawing (the box ``low``–``high``, mm), each
    label at its hole's height unless that would overlap the one above."""
    eye = _eye(view)
    labelled: dict[str, tuple[np.ndarray, bool]] = {}
    for label, centre, axis, diameter in holes:
        ring = _ring(centre, axis, diameter)
        seen = float(axis @ eye) < 0.0  # drilled against the view: its mouth faces us
        ax.plot(
            ring[:, 0],
            ring[:, 1],
            ring[:, 2],
            color=HOLE_COLOUR,
            lw=1.3,
            ls="-" if seen else HIDDEN,
            zorder=10,
        )
        # point at a hole whose mouth is seen, if any has that label
        if label not in labelled or (seen and not labelled[label][1]):
            labelled[label] = (centre * _M_TO_MM, seen)
    if not labelled:
        return
    corners = np.array(
        [[x, y, z] for x in (low[0], high[0]) for y in (low[1], high[1]) for z in (low[2], high[2])]
    )
    column = float(_axes_fraction(ax, corners)[:, 0].max()) + 0.04
    names = list(labelled)
    points = _axes_fraction(ax, np.array([labelled[name][0] for name in names]))
    heights = []
    for index in np.argsort(-points[:, 1]):
        height = points[index, 1]
        if heights:
            height = min(height, heights[-1][1] - LABEL_SPACING)
        heights.append((index, height))
    for index, height in heights:
        ax.annotate(
            names[index],
            xy=points[index],
            xycoords="axes fraction",
            xytext=(column, height),
            textcoords="axes fraction",
            ha="left",
            va="center",
            fontsize=8,
            color=HOLE_COLOUR,
            zorder=11,
            arrowprops=dict(arrowstyle="-", color=HOLE_COLOUR, lw=0.7, shrinkA=1, shrinkB=4),
        )


def _dimension(ax, start, end, offset, text, **text_style):
    """A dimension line (mm) from ``start`` to ``end`` moved out by ``offset``, with
    extension lines from the measured edge, end dots, and the text beside its middle."""
    start, end, offset = (np.asarray(v, dtype=float) for v in (start, end, offset))
    a, b = start + offset, end + offset
    style = dict(color="0.15", lw=0.8, zorder=10)
    ax.plot(*np.column_stack([a, b]), **style)
    for base, tip in ((start, a), (end, b)):
        ax.plot(*np.column_stack([base + 0.2 * offset, tip + 0.3 * offset]), **style)
    ax.plot(*np.column_stack([a, b]), ls="none", marker="o", ms=2.0, color="0.15", zorder=10)
    middle = 0.5 * (a + b) + 0.45 * offset
    text_style = {"ha": "center", "va": "center", **text_style}
    ax.text(
        *middle,
        text,
        fontsize=8,
        zorder=11,
        **text_style,
        bbox=dict(boxstyle="round,pad=0.2", facecolor="white", edgecolor="0.7", lw=0.5, alpha=0.9),
    )


def _bounds_mm(meshes) -> tuple[np.ndarray, np.ndarray]:
    stacked = np.stack([mesh.bounds for mesh in meshes]) * _M_TO_MM
    return stacked[:, 0].min(axis=0), stacked[:, 1].max(axis=0)


def _dimension_gap(data: GraspPicture) -> float:
    """How far (mm) the dimension lines stand off the finger."""
    return 0.07 * float(np.max(data.left.extents)) * _M_TO_MM


def _dimension_finger(ax, data: GraspPicture):
    """L, B and H on the left finger's outer edges, apart from each other: L on its edge
    at the viewer's left (the z axis is moved to that side too, so the text runs up
    the line), B under the base, H over the tip."""
    (x0, y0, z0), (x1, y1, z1) = data.left.bounds * _M_TO_MM
    gap = _dimension_gap(data)
    dims = {key: value * _M_TO_MM for key, value in data.dimensions.items()}
    _dimension(ax, (x0, y0, z0), (x0, y0, z1), (-gap, 0.0, 0.0), f"L {dims['L']:.4g} mm", zdir="z")
    _dimension(ax, (x0, y0, z0), (x0, y1, z0), (0.0, 0.0, -gap), f"B {dims['B']:.4g} mm", va="top")
    _dimension(
        ax, (x0, y0, z1), (x1, y0, z1), (0.0, 0.0, gap), f"H {dims['H']:.4g} mm", va="bottom"
    )


def _draw_along_x(ax, data: GraspPicture) -> list[str]:
    """The view along x of the part's neighbourhood, ``ZOOM`` times its largest extent in
    y and z, the meshes cut to it. Returns the left finger's holes outside it, as text."""
    low, high = _bounds_mm([data.left, data.part])
    centre, half = data.part.bounds.mean(axis=0), 0.5 * ZOOM * np.max(data.part.extents)
    low[1:] = np.maximum(low[1:], (centre[1:] - half) * _M_TO_MM)
    high[1:] = np.minimum(high[1:], (centre[1:] + half) * _M_TO_MM)
    window, every = (low / _M_TO_MM, high / _M_TO_MM), slice(None)
    _draw_pieces(
        ax,
        [
            (_cut(data.left, ~data.contact_left, *window), every, FINGER_COLOUR, 1.0, AMBIENT),
            (_cut(data.part, every, *window), every, PART_COLOUR, ALONG_X_PART_ALPHA, AMBIENT),
        ],
        ALONG_X_VIEW,
    )
    # drawn last (computed_zorder is off): neither the see-through part nor a misordered
    # finger face covers the contact faces, and their edges widen a band seen edge-on
    _draw_pieces(
        ax,
        [
            (
                _cut(data.left, data.contact_left, *window),
                every,
                CONTACT_COLOUR,
                1.0,
                CONTACT_AMBIENT,
            )
        ],
        ALONG_X_VIEW,
        zorder=2,
        linewidth=1.2,
    )
    _frame_axes(ax, low - 0.03 * np.max(high - low), high + 0.03 * np.max(high - low), ALONG_X_VIEW)
    holes = data.holes[: len(data.holes) // 2]
    inside = [
        bool(np.all((c[1:] >= window[0][1:]) & (c[1:] <= window[1][1:]))) for _, c, _, _ in holes
    ]
    _mark_holes(ax, [hole for hole, i in zip(holes, inside) if i], ALONG_X_VIEW, low, high)
    ax.set_xticks([])  # seen end-on, x has no extent to tick
    ax.set_xlabel("")
    ax.set_title("around the part: the left finger's inner face, seen along x", fontsize=9)
    return [
        f"{label} (y {c[1] * _M_TO_MM + 0.0:.3g}, z {c[2] * _M_TO_MM + 0.0:.3g} mm)"
        for (label, c, _, _), i in zip(holes, inside)
        if not i
    ]  # + 0.0: no "-0"


def plot_grasp_picture(data: GraspPicture, figure: Figure | None = None) -> Figure:
    """Draw the seated fingers and the part: an oblique 3-D view and the view along x.

    Left: both fingers (blue, contact faces orange) and the part (grey, see-through)
    from the +x, -y side, above, or below if that sees more of the contact; the left
    finger's L, B and H dimensioned. Right: the part's neighbourhood seen along -x on
    the left finger's inner face, the contact drawn over the part; holes outside it are
    listed under it. Orthographic, equal scale (mm, TCP frame); holes ringed (dashed
    where entered from the far side). ``figure``: an empty one to draw into (by default
    a new one, no pyplot). Returns the figure, with the two 3-D axes in that order.
    """
    if figure is None:
        figure = Figure(figsize=(9.6, 6.4))
    figure.subplots_adjust(left=0.02, right=0.9, bottom=0.08, top=0.95, wspace=0.1)
    oblique = figure.add_subplot(1, 2, 1, projection="3d")
    along_x = figure.add_subplot(1, 2, 2, projection="3d")

    view = _oblique_view(data)
    _draw_pieces(
        oblique,
        _finger_pieces(data.left, data.contact_left)
        + _finger_pieces(data.right, data.contact_right)
        + [(data.part, slice(None), PART_COLOUR, OBLIQUE_PART_ALPHA, AMBIENT)],
        view,
    )
    low, high = _bounds_mm([data.left, data.right, data.part])
    pad, reach = 0.03 * float(np.max(high - low)), 1.9 * _dimension_gap(data)
    # room for the dimension lines and their text outside the fingers
    _frame_axes(
        oblique,
        np.minimum(low - pad, low - (reach, 0.0, reach)),
        np.maximum(high + pad, high + (0.0, 0.0, reach)),
        view,
    )
    _mark_holes(oblique, data.holes, view, low, high)
    # the z axis on the left, leaving the right of the drawing to the hole labels
    for axis in (oblique.zaxis,) + ((oblique.xaxis, oblique.yaxis) if view.elev < 0 else ()):
        axis.set_ticks_position("lower")  # from below: x and y at the bottom too
        axis.set_label_position("lower")
    _dimension_finger(oblique, data)
    oblique.set_title("seated on the part" + (", from below" if view.elev < 0 else ""), fontsize=9)
    outside = _draw_along_x(along_x, data)
    if outside:
        box = along_x.get_position()
        figure.text(
            0.5 * (box.x0 + box.x1),
            0.15,
            "outside this view: " + "; ".join(outside),
            ha="center",
            va="top",
            fontsize=7,
            color=HOLE_COLOUR,
            wrap=True,
        )

    handles = [
        Patch(facecolor=FINGER_COLOUR, label="finger"),
        Patch(
            facecolor=CONTACT_COLOUR,
            label=f"contact (within {data.contact_distance * _M_TO_MM:.2g} mm of the part)",
        ),
        Patch(facecolor=PART_COLOUR, label="part"),
    ]
    if data.holes:
        handles += [
            Line2D([], [], color=HOLE_COLOUR, lw=1.3, label="hole"),
            Line2D(
                [], [], color=HOLE_COLOUR, lw=1.3, ls=HIDDEN, label="hole entered from the far side"
            ),
        ]
    figure.legend(
        handles=handles, loc="lower center", ncols=len(handles), fontsize=8, frameon=False
    )
    if data.title:
        figure.suptitle(data.title, fontsize=11)
    return figure
