"""Parametric finger families: ``flat`` (a box) and ``cutout`` (box minus a trapezoidal slot).

Frames (docs/concepts.md–3). A finger is built in the *left-finger frame*, which is the TCP
frame when the gripper is closed: the inner contact face is the plane x = 0 with the
material at -H <= x <= 0 (H = thickness), the width B runs along y over [-B/2, B/2], the
length L along z from the base at z = -tcp_offset to the tip at z = L - tcp_offset. The
right finger is the left one rotated by 180° about z, (x, y, z) -> (-x, -y, z).

Trapezoidal slot (the convention of the original gripper-optimization software): the
slot runs across the full width on the inner face, centred at z = c (``cut_position``);
its bottom, of width w along z, lies at x = -d from z = c - w/2 to z = c + w/2; wall 1
(base side, -z) leans outward by α1/2 from the face normal, wall 2 (tip side, +z) by
α2/2. α = 0 is a rectangular slot, α = 180° removes the whole layer -d < x < 0 on that
side of the slot (a flat face, stepped down by d). The slot is clipped to the finger.

The finger section in the x–z plane is the union of at most three convex polygons — the
back slab x in [-H, -d] over the whole length and the material left between each wall
and its finger end for x in [-d, 0] — so the solid is exactly the union of three convex
prisms. Those prisms are the simulator's collision pieces (no decomposition error), the
mesh is the extrusion of their union, and the volume is the polygon area times B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.mesh import GeometryError, from_manifold, to_manifold
from gripopt.geometry.repair import check_volume

__all__ = [
    "EXACT_PIECES",
    "TRIANGLE_SWEEP",
    "FingerGeometry",
    "collision_model_name",
    "fallback_description",
    "cutout_finger",
    "cutout_section",
    "flat_finger",
    "slot_opening",
]

#: Geometric tolerance, m. Section vertices closer than this (or closer than this to the
#: line through their neighbours) are merged, pieces thinner than it are dropped and a
#: slot shallower than it is no slot. 0.1 µm is far below print and contact resolution
#: but above float32 STL resolution (~1e-8 m at 0.1 m) and trimesh's merge tolerance
#: (1e-8 m), so every kept feature survives export. It only acts for a wall within
#: ~1e-6 rad of 180° (a sliver under 0.1 µm) or d < 0.1 µm.
TOLERANCE = 1e-7

#: Number of evenly spaced z samples of ``section_thickness`` (the slot's corners are
#: added to these).
N_SECTION_SAMPLES = 201

#: How a finger body became the simulator's collision shapes, recorded with every
#: evaluation (docs/reliability.md): ``exact`` is the one model of parametric fingers and
#: the intended one of part-shaped fingers (exact convex pieces of a cavity swept patch by
#: patch); the fallback a part-shaped finger took adds its name.
EXACT_PIECES = "exact"
#: Fallback: the patch-by-patch sweep of the cavity kept a ceiling, so it was rebuilt as
#: the union of one prism per triangle.
TRIANGLE_SWEEP = "triangle-sweep"


def collision_model_name(fallbacks) -> str:
    """The collision model's name from the fallbacks taken (an iterable of
    :data:`TRIANGLE_SWEEP`): ``exact`` without any, else their names joined by ``+`` in
    sorted order."""
    names = sorted(set(fallbacks) - {EXACT_PIECES})
    return "+".join(names) if names else EXACT_PIECES


_FALLBACK_SENTENCES = {
    TRIANGLE_SWEEP: "a cavity swept prism by prism (the patch-by-patch sweep kept a ceiling)",
}


def fallback_description(model: str) -> str | None:
    """What a fallback collision model means, as a clause; None for :data:`EXACT_PIECES`
    (or a name that holds no fallback, such as that of a result stored before names)."""
    clauses = [
        _FALLBACK_SENTENCES[name] for name in model.split("+") if name in _FALLBACK_SENTENCES
    ]
    return " and ".join(clauses) or None


# Defaults of the original gripper-optimization software (docs/concepts.md), m.
DEFAULT_LENGTH = 0.1
DEFAULT_WIDTH = 0.025
DEFAULT_THICKNESS = 0.02
DEFAULT_TCP_OFFSET = 0.075


@dataclass(frozen=True)
class FingerGeometry:
    """The solid of one finger design, as meshes, volume and exact convex pieces.

    Attributes
    ----------
    left : trimesh.Trimesh
        Left finger in the left-finger frame, m; watertight, outward normals.
    right : trimesh.Trimesh
        Right finger: ``left`` rotated 180° about z, (x, y, z) -> (-x, -y, z).
    volume : float, m^3
        Volume of one finger, exact (section polygon area × width); equals the mesh volume.
    pieces : tuple of (n, 3) float arrays, m
        Convex pieces of the left finger (vertices in the left-finger frame): their union
        is the finger, their interiors are disjoint and their volumes sum to ``volume``.
        For the right finger apply the same rotation as for ``right``.
    section_z : (n,) float, m
        Strictly increasing z samples along the finger, from base to tip, including the
        z of every slot corner.
    section_thickness : (n,) float, m
        Bending depth along x of the finger section at ``section_z`` (H, or H minus the
        local slot depth); piecewise linear between samples. At a vertical wall (α = 0)
        the thickness steps and the sample at the wall takes the thinner value, so the
        minimum is exact and a stress estimate from it is conservative.
    """

    left: trimesh.Trimesh
    right: trimesh.Trimesh
    volume: float
    pieces: tuple[np.ndarray, ...]
    section_z: np.ndarray
    section_thickness: np.ndarray

    @property
    def collision_model(self) -> str:
        """Always :data:`EXACT_PIECES`: the pieces are the section's convex prisms."""
        return EXACT_PIECES


def _check_range(
    function: str,
    name: str,
    value: float,
    low: float,
    high: float,
    *,
    low_open: bool = False,
    high_open: bool = False,
    unit: str = "m",
) -> float:
    """Validate one parameter and return it as float (scikit-learn style message)."""
    value = float(value)
    is_ok = (
        math.isfinite(value)
        and (value > low if low_open else value >= low)
        and (value < high if high_open else value <= high)
    )
    if not is_ok:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(
            f"The '{name}' parameter of {function} must be a float in the range {interval} "
            f"{unit}. Got {value!r} instead."
        )
    return value


def _half_angle(alpha: float) -> tuple[float, float, float]:
    """Sine, cosine and tangent of α/2, exact at α = 0 (0, 1, 0) and α = π (1, 0, inf).

    ``np.cos(np.pi / 2)`` is 6e-17, not 0, which would leave an invisible sliver of
    material along the face and a finite "infinite" opening; snapping the end points
    keeps α = 180° an exact flat face.
    """
    if alpha >= math.pi:
        return 1.0, 0.0, math.inf
    half = 0.5 * alpha
    return math.sin(half), math.cos(half), math.tan(half)


def slot_opening(d: float, w: float, alpha1: float, alpha2: float) -> float:
    """Width of the slot at the finger face, unclipped: w + d·tan(α1/2) + d·tan(α2/2).

    Parameters
    ----------
    d : float, m
        Slot depth.
    w : float, m
        Width of the slot bottom.
    alpha1, alpha2 : float, rad
        Opening angles of wall 1 (base side) and wall 2 (tip side), in [0, π].

    Returns
    -------
    opening : float, m
        ``inf`` when a wall is flat (α = π) and d > 0; ``w`` when d = 0 (walls of zero
        height contribute nothing whatever their angle).
    """
    if d == 0:
        return float(w)
    return float(w + d * _half_angle(alpha1)[2] + d * _half_angle(alpha2)[2])


def _clip_half_plane(polygon: np.ndarray, normal: tuple[float, float], offset: float) -> np.ndarray:
    """Keep the part of a convex polygon where normal · p <= offset (Sutherland–Hodgman).

    Parameters
    ----------
    polygon : (k, 2) float
        Convex polygon, counter-clockwise.
    normal : (2,) float
        Outward normal of the kept half-plane's boundary.
    offset : float

    Returns
    -------
    clipped : (m, 2) float
        Counter-clockwise, possibly empty; starts at the first kept input vertex.
    """
    signed = polygon @ np.asarray(normal) - offset
    output = []
    # A handful of polygon corners, not mesh elements: a plain loop is clearest.
    for i in range(len(polygon)):
        j = (i + 1) % len(polygon)
        if signed[i] <= 0:
            output.append(polygon[i])
        if (signed[i] < 0 < signed[j]) or (signed[j] < 0 < signed[i]):
            t = signed[i] / (signed[i] - signed[j])
            point = polygon[i] + t * (polygon[j] - polygon[i])
            # Along an axis-aligned edge keep the shared coordinate bit-exact, so
            # pieces meet the slab and the finger ends exactly.
            point = np.where(polygon[i] == polygon[j], polygon[i], point)
            output.append(point)
    return np.asarray(output, dtype=np.float64).reshape(-1, 2)


def _clean_polygon(polygon: np.ndarray, tolerance: float) -> np.ndarray:
    """Drop duplicate, collinear and spike vertices of a closed polygon.

    A vertex is dropped when it lies within ``tolerance`` of the segment line through
    its two neighbours (this also removes zero-width spikes such as the slit a w = 0,
    α = 0 slot leaves), repeated until nothing changes.

    Returns
    -------
    cleaned : (m, 2) float
        The remaining vertices in order, or an empty (0, 2) array when fewer than three
        remain or the polygon is thinner than ``tolerance``.
    """
    points = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    while len(points) >= 3:
        previous = np.roll(points, 1, axis=0)
        following = np.roll(points, -1, axis=0)
        chord = following - previous
        chord_length = np.hypot(chord[:, 0], chord[:, 1])
        offset = points - previous
        cross = np.abs(chord[:, 0] * offset[:, 1] - chord[:, 1] * offset[:, 0])
        # Distance of each vertex from the line through its neighbours; a vertex whose
        # neighbours coincide is a spike (or a duplicate) and always goes.
        is_redundant = (chord_length <= tolerance) | (cross <= tolerance * chord_length)
        if not is_redundant.any():
            break
        # Remove one vertex per pass: removing neighbours together could cut a corner.
        points = np.delete(points, int(np.argmax(is_redundant)), axis=0)
    if len(points) < 3:
        return np.empty((0, 2))
    span = np.ptp(points, axis=0).max()
    if abs(_polygon_area(points)) <= tolerance * span:
        return np.empty((0, 2))
    return points


def _polygon_area(polygon: np.ndarray) -> float:
    """Signed shoelace area of a closed polygon, positive counter-clockwise (m^2)."""
    # Relative to the first vertex, to keep the cancellation error near the shape's size.
    x, z = (polygon - polygon[0]).T
    return 0.5 * float(np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))


def _validate_cutout(function, d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position):
    length = _check_range(function, "length", length, 0.0, math.inf, low_open=True)
    thickness = _check_range(function, "thickness", thickness, 0.0, math.inf, low_open=True)
    tcp_offset = _check_range(function, "tcp_offset", tcp_offset, -math.inf, math.inf)
    d = float(d)
    if not (math.isfinite(d) and 0.0 <= d < thickness):
        raise ValueError(
            f"The 'd' parameter of {function} must be a float in the range [0, thickness) = "
            f"[0, {thickness:g}) m: the slot may not cut through the finger. Got {d!r} instead."
        )
    w = _check_range(function, "w", w, 0.0, math.inf)
    alpha1 = _check_range(function, "alpha1", alpha1, 0.0, math.pi, unit="rad")
    alpha2 = _check_range(function, "alpha2", alpha2, 0.0, math.pi, unit="rad")
    z_base, z_tip = -tcp_offset, length - tcp_offset
    cut_position = _check_range(function, "cut_position", cut_position, z_base, z_tip)
    return d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position


def _cutout_pieces_xz(d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position):
    """Convex pieces of the finger section as counter-clockwise (k, 2) x–z polygons.

    Returns the back slab first, then the base-side and tip-side pieces when they are
    not degenerate (thinner than ``TOLERANCE``).
    """
    z_base, z_tip = -tcp_offset, length - tcp_offset
    # A slot shallower than the tolerance is no slot (its layer could not be meshed).
    if d <= TOLERANCE:
        d = 0.0
    slab = np.array([[-thickness, z_base], [-d, z_base], [-d, z_tip], [-thickness, z_tip]])
    pieces = [slab]
    if d > 0:
        layer = np.array([[-d, z_base], [0.0, z_base], [0.0, z_tip], [-d, z_tip]])
        z_bottom_base = cut_position - 0.5 * w
        z_bottom_tip = cut_position + 0.5 * w
        sin1, cos1, _ = _half_angle(alpha1)
        sin2, cos2, _ = _half_angle(alpha2)
        # Material kept beside wall 1 (through (-d, z_bottom_base), leaning to -z):
        # sin1·(x + d) + cos1·(z - z_bottom_base) <= 0; wall 2 mirrored in z.
        base = _clip_half_plane(layer, (sin1, cos1), -sin1 * d + cos1 * z_bottom_base)
        tip = _clip_half_plane(layer, (sin2, -cos2), -sin2 * d - cos2 * z_bottom_tip)
        pieces += [_clean_polygon(base, TOLERANCE), _clean_polygon(tip, TOLERANCE)]
    return [piece for piece in pieces if len(piece)]


def slot_polygon_xz(
    d: float,
    w: float,
    alpha1: float,
    alpha2: float,
    z_centre: float,
    z_range: tuple[float, float],
    x_top: float,
) -> np.ndarray:
    """The trapezoidal slot itself as a counter-clockwise (k, 2) x–z polygon.

    The same convention as the cutout family: bottom of width w at x = -d centred at
    ``z_centre``, wall i leaning outward by αi/2 from the face normal, clipped to the
    finger's z range; it reaches up to ``x_top`` (> 0, past the face plane) so that a
    boolean subtraction leaves no skin on the face. Empty when d = 0.
    """
    if d <= TOLERANCE:
        return np.zeros((0, 2))
    (z_low, z_high), bottom_base, bottom_tip = z_range, z_centre - 0.5 * w, z_centre + 0.5 * w
    region = np.array([[-d, z_low], [x_top, z_low], [x_top, z_high], [-d, z_high]])
    sin1, cos1, _ = _half_angle(alpha1)
    sin2, cos2, _ = _half_angle(alpha2)
    # The slot side of each wall (the complement of the material kept beside it in
    # _cutout_pieces_xz).
    region = _clip_half_plane(region, (-sin1, -cos1), sin1 * d - cos1 * bottom_base)
    region = _clip_half_plane(region, (-sin2, cos2), sin2 * d + cos2 * bottom_tip)
    return _clean_polygon(region, TOLERANCE)


def _section_from_pieces(pieces_xz, thickness, z_base, z_tip) -> np.ndarray:
    """Outline of the union of the slab and the two layer pieces, counter-clockwise.

    Walks up the inner side: from the slab's base corner along the base-side piece
    (which, when present, starts at (-d, z_base) and ends on x = -d at the slot bottom),
    then along the tip-side piece (from its lowest corner on x = -d up to (-d, z_tip)).
    """
    slab = pieces_xz[0]
    d = -slab[1, 0]
    chain = [np.array([[-thickness, z_base], [-d, z_base]])]
    for piece in pieces_xz[1:]:
        on_slab = np.flatnonzero(piece[:, 0] == -d)
        if len(on_slab) == 0:
            raise RuntimeError("internal error: a slot-side piece does not touch the back slab")
        start = on_slab[np.argmin(piece[on_slab, 1])]
        chain.append(np.roll(piece, -start, axis=0))
    chain.append(np.array([[-d, z_tip], [-thickness, z_tip]]))
    # Only exact-level collinearity here: every vertex the pieces kept must stay, so
    # the section area equals the sum of the piece areas.
    return _clean_polygon(np.concatenate(chain), 1e-15)


def cutout_section(
    d: float,
    w: float,
    alpha1: float,
    alpha2: float,
    *,
    length: float = DEFAULT_LENGTH,
    thickness: float = DEFAULT_THICKNESS,
    tcp_offset: float = DEFAULT_TCP_OFFSET,
    cut_position: float = 0.0,
) -> np.ndarray:
    """Section of a cutout finger in the x–z plane of the left-finger frame.

    Parameters are those of `cutout_finger` (lengths in m, angles in rad).

    Returns
    -------
    polygon : (k, 2) float, m
        Columns (x, z), counter-clockwise with x to the right and z up, no repeated or
        collinear vertices: the rectangle [-H, 0] × [-tcp_offset, L - tcp_offset] minus
        the slot trapezoid clipped to it.
    """
    args = _validate_cutout(
        "cutout_section", d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position
    )
    pieces = _cutout_pieces_xz(*args)
    return _section_from_pieces(pieces, args[5], -args[6], args[4] - args[6])


def _prism(polygon_xz: np.ndarray, width: float) -> trimesh.Trimesh:
    """Extrude a simple counter-clockwise x–z polygon over y in [-B/2, B/2].

    Built directly (caps triangulated by manifold3d, one quad per edge) rather than
    with ``manifold3d.CrossSection``, whose Clipper2 backend rounds coordinates to 1e-8:
    10 nm in metres, which would break the exact volume.
    """
    n = len(polygon_xz)
    half = 0.5 * width
    x, z = polygon_xz.T
    # Vertices 0..n-1 on y = -B/2, n..2n-1 on y = +B/2.
    vertices = np.column_stack([np.tile(x, 2), np.repeat([-half, half], n), np.tile(z, 2)])
    # The polygon is counter-clockwise in (x, z); seen from -y (outside the y = -B/2
    # cap) that is counter-clockwise too, so the cap's triangles keep their order.
    caps = manifold3d.triangulate([np.ascontiguousarray(polygon_xz)]).astype(np.int64)
    i = np.arange(n)
    j = (i + 1) % n
    sides = np.concatenate([np.column_stack([i, j + n, j]), np.column_stack([i, i + n, j + n])])
    faces = np.concatenate([caps, caps[:, ::-1] + n, sides])
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def _piece_vertices(polygon_xz: np.ndarray, width: float) -> np.ndarray:
    """Corners of the prism of a convex x–z polygon over y in [-B/2, B/2], (2k, 3) m."""
    n = len(polygon_xz)
    x, z = polygon_xz.T
    y = np.repeat([-0.5 * width, 0.5 * width], n)
    return np.column_stack([np.tile(x, 2), y, np.tile(z, 2)])


def _section_thickness(d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position):
    """Sampled bending depth along x of the finger section; see `FingerGeometry`."""
    z_base, z_tip = -tcp_offset, length - tcp_offset
    z = np.linspace(z_base, z_tip, N_SECTION_SAMPLES)
    sin1, cos1, tan1 = _half_angle(alpha1)
    sin2, cos2, tan2 = _half_angle(alpha2)
    # No slot, or a zero-width slit (w = 0 with vertical walls) that removes nothing:
    # the section is the full thickness, as in the mesh.
    if d <= TOLERANCE or (w == 0 and sin1 == 0 and sin2 == 0):
        return z, np.full_like(z, thickness)
    z_bottom_base = cut_position - 0.5 * w
    z_bottom_tip = cut_position + 0.5 * w
    corners = np.array(
        [z_bottom_base - d * tan1, z_bottom_base, z_bottom_tip, z_bottom_tip + d * tan2]
    )
    corners = corners[np.isfinite(corners)]
    z = np.unique(np.concatenate([z, np.clip(corners, z_base, z_tip)]))
    # Depth falls off linearly outside the bottom at dx/dz = cot(α/2); a vertical wall
    # (sin = 0) drops it to zero immediately, so the wall's own z keeps the full depth.
    below = np.maximum(z_bottom_base - z, 0.0)
    above = np.maximum(z - z_bottom_tip, 0.0)
    drop1 = below * (cos1 / sin1) if sin1 > 0 else np.where(below > 0, math.inf, 0.0)
    drop2 = above * (cos2 / sin2) if sin2 > 0 else np.where(above > 0, math.inf, 0.0)
    depth = np.clip(d - drop1 - drop2, 0.0, d)
    return z, thickness - depth


def _finger_geometry(pieces_xz, section, width, thickness_samples) -> FingerGeometry:
    """Assemble meshes, volume and 3D pieces from the section and its convex pieces."""
    left = _prism(section, width)
    # Round-trip through manifold3d: it certifies an oriented 2-manifold (status) and
    # collapses any degenerate triangle the triangulation could leave.
    left = from_manifold(to_manifold(left, "extrusion of the finger section"))
    problems = check_volume(left)
    if problems:
        raise GeometryError(f"finger mesh is not a valid solid: {'; '.join(problems)}")
    # (x, y, z) -> (-x, -y, z) is a proper rotation, so the winding stays outward.
    right = trimesh.Trimesh(left.vertices * [-1.0, -1.0, 1.0], left.faces.copy(), process=False)
    pieces = tuple(_piece_vertices(piece, width) for piece in pieces_xz)
    for piece in pieces:
        piece.setflags(write=False)
    z, thickness = thickness_samples
    z.setflags(write=False)
    thickness.setflags(write=False)
    return FingerGeometry(
        left=left,
        right=right,
        volume=_polygon_area(section) * width,
        pieces=pieces,
        section_z=z,
        section_thickness=thickness,
    )


def cutout_finger(
    d: float,
    w: float,
    alpha1: float,
    alpha2: float,
    *,
    length: float = DEFAULT_LENGTH,
    width: float = DEFAULT_WIDTH,
    thickness: float = DEFAULT_THICKNESS,
    tcp_offset: float = DEFAULT_TCP_OFFSET,
    cut_position: float = 0.0,
) -> FingerGeometry:
    """Box finger with a trapezoidal slot across its width (cutout paper, Fig. 2).

    Parameters
    ----------
    d : float, m
        Slot depth into the finger (along -x), 0 <= d < thickness.
    w : float, m
        Width of the slot bottom along z, >= 0.
    alpha1, alpha2 : float, rad
        Opening angles in [0, π]: wall 1 (base side) leans outward by α1/2 from the face
        normal, wall 2 (tip side) by α2/2. 0 is a rectangular slot; π removes the layer
        -d < x < 0 on that side of the slot.
    length : float, m
        Finger length L along z.
    width : float, m
        Finger width B along y.
    thickness : float, m
        Finger thickness H along x.
    tcp_offset : float, m
        Distance from the finger base to the TCP (z = 0).
    cut_position : float, m
        z of the slot centre in the TCP frame, within the finger.

    Returns
    -------
    geometry : FingerGeometry

    Raises
    ------
    ValueError
        If a parameter is outside its range (the message names it and the range).
    """
    args = _validate_cutout(
        "cutout_finger", d, w, alpha1, alpha2, length, thickness, tcp_offset, cut_position
    )
    width = _check_range("cutout_finger", "width", width, 0.0, math.inf, low_open=True)
    pieces = _cutout_pieces_xz(*args)
    section = _section_from_pieces(pieces, args[5], -args[6], args[4] - args[6])
    return _finger_geometry(pieces, section, width, _section_thickness(*args))


def flat_finger(
    length: float = DEFAULT_LENGTH,
    width: float = DEFAULT_WIDTH,
    thickness: float = DEFAULT_THICKNESS,
    tcp_offset: float = DEFAULT_TCP_OFFSET,
) -> FingerGeometry:
    """Box finger L × B × H, the standard (universal) baseline finger.

    Parameters
    ----------
    length : float, m
        Finger length L along z.
    width : float, m
        Finger width B along y.
    thickness : float, m
        Finger thickness H along x.
    tcp_offset : float, m
        Distance from the finger base to the TCP (z = 0).

    Returns
    -------
    geometry : FingerGeometry
        One convex piece (the box); volume L·B·H.
    """
    for name, value in (("length", length), ("width", width), ("thickness", thickness)):
        _check_range("flat_finger", name, value, 0.0, math.inf, low_open=True)
    tcp_offset = _check_range("flat_finger", "tcp_offset", tcp_offset, -math.inf, math.inf)
    z_base, z_tip = -tcp_offset, length - tcp_offset
    box = np.array([[-thickness, z_base], [0.0, z_base], [0.0, z_tip], [-thickness, z_tip]])
    z = np.linspace(z_base, z_tip, N_SECTION_SAMPLES)
    return _finger_geometry([box], box, float(width), (z, np.full_like(z, float(thickness))))
