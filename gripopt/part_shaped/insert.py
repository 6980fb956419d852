"""Part-shaped fingers: the ``nominal_cut`` baseline and the SMS cavity + compliant insert.

SMS paper §3.4, docs/concepts.md and §7 (items 5–7). Both families start from a rigid *blank*,
a box of width B (|y| ≤ B/2) over the finger's z range [-tcp_offset, L - tcp_offset],
and dip a part into it along the closing direction.

- ``nominal_cut`` (state-of-the-art baseline): blank minus the nominal part dipped t
  deep; one rigid body, no insert.
- ``sms``: a rigid base whose **undercut-free** cavity holds the SMS envelope's immersion
  region grown by the insert thickness b, and a compliant insert filling that cavity
  whose contact face is the nominal part dipped t deep (the "classic dipping" done once
  for the nominal part and once for the envelope, §3.4); a rectangular form-fit key on
  the insert's back sits in a matching groove of the base.

Frames. Every mesh is returned in the *left-finger frame* of `gripopt.geometry.finger`:
the TCP frame shifted along x so that the blank's inner face plane (its most inward
plane, before the part is subtracted) is x = 0, material at x ≤ 0, the part's recess
going into x < 0; y and z as in the TCP frame. A left-finger point p maps to the TCP frame
as p + (face_offset_left, 0, 0). The right finger is built from the part's right side:
part and envelope are rotated 180° about z, (x, y, z) -> (-x, -y, z), which turns their
right side into a left side, and the same left-side construction runs; its meshes and
pieces are therefore in the same left-finger convention and map to the TCP frame as
(x, y, z) -> (face_offset_right - x, -y, z) — the rotation the simulator already applies
to the right finger of the flat and cutout families. An asymmetric part gives two
different fingers, hence two sets of convex pieces.

Decisions and approximations (also stated where they act):

- **Where a finger dips from.** As in `gripopt.part_shaped.stage1`, a side's extreme point is
  taken inside the finger's footprint (|y| ≤ B/2, z in the finger's z range), not over
  the whole part: the finger touches first there.
- **Two dips, one frame.** The face plane is placed t inside the envelope's extreme
  (``face_offset``); the nominal part is dipped t deep from *its own* extreme, i.e. moved
  along x by the gap between the two extremes (≥ 0 when the envelope holds the part).
  A shift along the closing direction is what the insert absorbs (the SMS leaves x
  translation out, §3.1), and dipping the nominal part only t − gap deep could leave it
  short of the face altogether for a variant with a large build-up. ``contact_offset``
  is where the face plane sits when the nominal part at its grasp pose touches the
  contact face exactly.
- **Undercut-free cavity.** The cavity is the *shadow* of the immersion region along the
  opening direction +x (finger frame): for every (y, z), everything from the region's
  lowest x up past the face plane. It is built exactly, as the sweep of the region's
  lower surface up to a plane past the face: each edge-connected patch of −x-facing
  (and, between them, x-parallel) triangles that does not overlap itself in projection
  is swept as one closed mesh, without booleans; only other patches are swept triangle
  by triangle as a union of prisms. (A union of prisms sharing their side faces is
  order-dependent in manifold3d: it once left a ceiling in the shadow, hence a loose
  base wedge that the sliver filter dropped, a void between base and insert.) Shadow
  and grown cavity are checked to have no +x-facing face below their top. Every point
  of the cavity leaves along +x without crossing material; the region includes the
  dipped nominal part, so the insert behind the contact is never thinner than b.
- **Growth by b.** The shadow is grown by the union of its copies translated by
  (-b, dy, dz) for (dy, dz) on the 3 × 3 grid of [-b, b]². A union of shadows is a
  shadow, so the cavity stays undercut-free exactly; the growth is exact (b) along -x,
  i.e. behind the contact, and at least b for a planar wall whose normal lies in the
  y–z plane (the square's support b·(|ny| + |nz|) ≥ b); between the copies at a sharp
  concave feature it can be less. Axis-aligned offsets, not points on a circle: those
  left needle triangles that manifold3d re-triangulated on re-import (the base moved
  into the insert by ~0.5 mm³). An exact Minkowski sum (``minkowski_sum``) costs some
  30× as much (docs/performance.md, "Figures behind the code's limits").
- **Form-fit key.** A rectangular key along x on the insert's back (0.4 × the cavity
  footprint's extent in y and z, centred on its centroid, shrunk until the footprint
  holds it) reaching ``key_depth`` below the deepest possible cavity floor (−t − b),
  and a groove in the base grown by ``key_clearance``. The key slides in along the
  same direction as the insert, so the cavity with its groove stays undercut-free, and
  it locks the insert in y and z. No key when even a small one (2 × print resolution)
  does not fit, or ``key_depth`` is 0.
- **Insert fit.** Base and insert share the cavity surface exactly (zero clearance: the
  compliant insert is pressed in); only the key groove has a clearance.
- **Slivers.** Disconnected components thinner than the print resolution (mean thickness
  2·V/A < ``print_resolution``) are dropped from base and insert. Thin features still
  attached to a body (a wedge where the part surface meets the face plane) are kept:
  an opening (erode + dilate) would remove them too but moves every edge of the contact
  face, which must stay the nominal surface.
- **Simulated body.** One body per finger: the blank minus the dipped nominal part (base
  ∪ insert with the key clearance closed), cut exactly into convex pieces along its own
  face planes (`gripopt.geometry.mesh.exact_convex_pieces`), whatever the part: a
  finely curved or toothed part gives more pieces, never approximate ones. Beyond
  :data:`MAX_EXACT_PIECES` the design is one that cannot be built (f = 0, with the
  reason).
- **Collision model on the record.** Each finger names how its body became collision
  shapes (``collision_model``, `gripopt.geometry.finger.collision_model_name`): ``exact``,
  or the fallback it took, ``triangle-sweep`` (the cavity's sweep rebuilt prism by
  prism). Every evaluation stores the name, so two designs of a run
  simulated on different models can be told apart.
- **Bending section.** ``section_thickness`` is the rigid base's depth along x at each z,
  the minimum over the width (the recess, cavity and groove of the finger taken as if
  they spanned the whole width, like a cutout slot): conservative for the cantilever
  stress index.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.finger import (
    EXACT_PIECES,
    N_SECTION_SAMPLES,
    TRIANGLE_SWEEP,
    _check_range,
    _prism,
    collision_model_name,
    slot_polygon_xz,
)
from gripopt.geometry.mesh import (
    GeometryError,
    check_manifold_status,
    exact_convex_pieces,
    from_manifold,
    to_manifold,
)
from gripopt.geometry.repair import check_volume

__all__ = [
    "ConformalFingers",
    "FingerSide",
    "join_sides",
    "nominal_cut_finger_side",
    "nominal_cut_fingers",
    "sms_finger_side",
    "sms_fingers",
    "undercut_free",
]

SIDES = ("left", "right")

#: (x, y, z) -> (-x, -y, z): turns the part's right side into a left side (and back).
_ROTATE_Z_180 = np.diag([-1.0, -1.0, 1.0])

#: Lateral offsets (in units of b) of the shadow copies that grow the cavity by b: the
#: 3 × 3 grid of the square [-b, b]², axis-aligned so that copies meet the blank's
#: planes exactly rather than at needle-thin angles.
_GROWTH_DIRECTIONS = np.array([(dy, dz) for dy in (-1.0, 0.0, 1.0) for dz in (-1.0, 0.0, 1.0)])

#: A triangle faces the face plane's far side (is a lower surface of the region) when its
#: normal's x component is below this; steeper ones sweep prisms of no volume.
_FACING_TOLERANCE = 1e-9

#: A patch of the region's lower surface overlaps itself in projection when the union of
#: its projected triangles falls short of their total area by more than this fraction.
_PROJECTION_OVERLAP = 1e-9

#: Undercut check of a shadow: a face turned toward +x by more than _CEILING_TOLERANCE (in
#: its normal's x component) lower than _TOP_TOLERANCE (m) under the top is a ceiling;
#: more than _CEILING_AREA (m², 1e-6 mm²) of them fails the check.
_CEILING_TOLERANCE = 1e-6
_TOP_TOLERANCE = 1e-9
_CEILING_AREA = 1e-12

#: Components of a union with less than this fraction of its volume are degenerate shells.
_DEGENERATE_VOLUME = 1e-9

#: Key footprint: this fraction of the cavity footprint's extent in y and z, shrunk by
#: _KEY_SHRINK until it lies inside the footprint.
_KEY_FRACTION = 0.4
_KEY_SHRINK = 0.8

#: manifold3d's 2D CrossSection rounds coordinates to 1e-8 of its unit; footprint tests run
#: in mm so that rounding is 10 pm.
_MM = 1e3

#: A finger body that needs more exact convex pieces than this cannot be built: the
#: simulator tests each piece near the part every step (the most measured: 879 a side,
#: a 2,552-face random mesh; docs/sms.md, "Exact pieces, whatever the part").
MAX_EXACT_PIECES = 2000


@dataclass(frozen=True)
class ConformalFingers:
    """Left and right part-shaped fingers: rigid bases, inserts, simulator pieces.

    All meshes and pieces are in the left-finger frame (module docstring): face plane
    x = 0, material at x ≤ 0. Left finger to TCP frame: x + face_offset_left; right
    finger to TCP frame: (face_offset_right − x, −y, z).

    Attributes
    ----------
    left_base, right_base : trimesh.Trimesh
        Rigid finger of each side, m; watertight, outward normals.
    left_insert, right_insert : trimesh.Trimesh or None
        Compliant insert of each side, m (``None`` for ``nominal_cut``); its contact face
        is the nominal part's surface, dipped t deep.
    left_pieces, right_pieces : tuple of (n, 3) float arrays, m
        Convex pieces (vertices) of the simulated body of each finger (base ∪ insert),
        exactly the body.
    volume : float, m^3
        Material volume of one finger, base plus insert, the larger of the two sides.
    face_offset_left, face_offset_right : float, m
        TCP-frame x of each finger's face plane: the envelope's extreme x on that side
        within the footprint, plus t inward (left: x_min + t, right: x_max − t).
    contact_offset_left, contact_offset_right : float, m
        TCP-frame x of the face plane at which the nominal part at its grasp pose touches
        the contact face exactly (nominal extreme ± t); equals ``face_offset`` for
        ``nominal_cut``. The two differ by the envelope's margin over the part along x,
        which the insert absorbs.
    section_z : (n,) float, m
        Increasing z samples from the finger base to its tip.
    section_thickness : (n,) float, m
        Depth along x of the rigid base at ``section_z``, the minimum over the width
        (conservative for the cantilever stress index T, docs/concepts.md).
    collision_model : str
        How the two bodies became collision pieces: ``exact``, or the fallback either
        side took (``triangle-sweep``; module docstring).
    """

    left_base: trimesh.Trimesh
    right_base: trimesh.Trimesh
    left_insert: trimesh.Trimesh | None
    right_insert: trimesh.Trimesh | None
    left_pieces: tuple[np.ndarray, ...]
    right_pieces: tuple[np.ndarray, ...]
    volume: float
    face_offset_left: float
    face_offset_right: float
    contact_offset_left: float
    contact_offset_right: float
    section_z: np.ndarray
    section_thickness: np.ndarray
    collision_model: str = EXACT_PIECES


@dataclass(frozen=True)
class FingerSide:
    """One finger of a pair, built in the left-finger frame (:func:`join_sides` pairs two).

    The two sides of a pair are independent, so they can be built in two processes."""

    base: trimesh.Trimesh
    insert: trimesh.Trimesh | None
    pieces: tuple[np.ndarray, ...]
    volume: float
    face_offset: float  # in the (possibly rotated) frame the side was built in
    contact_offset: float
    section_thickness: np.ndarray
    collision_model: str = EXACT_PIECES  # exact, or the fallbacks taken (module docstring)


# --------------------------------------------------------------------------------------
# manifold3d helpers


def _box(low: Sequence[float], high: Sequence[float]) -> manifold3d.Manifold:
    low, high = np.asarray(low, float), np.asarray(high, float)
    return manifold3d.Manifold.cube(tuple(high - low)).translate(tuple(low))


def _mesh(solid: manifold3d.Manifold, step: str) -> trimesh.Trimesh:
    """Checked manifold3d result as a trimesh mesh that is a valid solid."""
    mesh = from_manifold(check_manifold_status(solid, step))
    problems = check_volume(mesh)
    if problems:
        raise GeometryError(f"step '{step}' gave an invalid solid: {'; '.join(problems)}")
    return mesh


def _drop_slivers(solid: manifold3d.Manifold, resolution: float, step: str):
    """Drop disconnected components thinner than ``resolution`` (mean thickness 2V/A).

    For a plate of thickness h and face area a, V = a·h and A ≈ 2a, so 2V/A ≈ h.
    """
    if resolution <= 0 or solid.is_empty():
        return solid
    components = solid.decompose()
    kept = [c for c in components if 2.0 * c.volume() >= resolution * c.surface_area()]
    if len(kept) == len(components):
        return solid
    if not kept:
        raise GeometryError(f"step '{step}': every component is thinner than the print resolution")
    return check_manifold_status(
        manifold3d.Manifold.batch_boolean(kept, manifold3d.OpType.Add), step
    )


def _solid_components(solid: manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    """Drop the zero-volume shells a union of coplanar-touching solids can leave.

    A union of prisms that share faces may come back with flat, zero-volume shells
    along the shared faces; later booleans then misplace material next to them.
    """
    solid = check_manifold_status(solid, step)
    components = solid.decompose()
    if len(components) <= 1:
        return solid
    total = sum(abs(c.volume()) for c in components)
    kept = [c for c in components if c.volume() > _DEGENERATE_VOLUME * total]
    return check_manifold_status(manifold3d.Manifold.compose(kept), step)


def _footprint_extreme_x(solid: manifold3d.Manifold, footprint: manifold3d.Manifold, what: str):
    """Lowest x of ``solid`` inside the finger footprint (the point the finger touches first)."""
    region = check_manifold_status(solid ^ footprint, f"footprint of the {what}")
    if region.is_empty():
        raise ValueError(
            f"the {what} does not reach into the finger's footprint (|y| <= B/2 over the "
            "finger's z range): the finger would not touch it"
        )
    return float(region.bounding_box()[0])


def _column_solid(mesh: trimesh.Trimesh, patch: np.ndarray, x_top: float):
    """The sweep of one edge-connected patch of lower triangles up to ``x_top``, or None.

    Built directly as one closed mesh, without booleans: the patch itself, its copy
    projected onto x = x_top (reversed) and a wall of two triangles on every boundary
    edge. That is the exact sweep when the patch projects onto the y–z plane without
    overlapping itself (it is then a graph over its projection; vertical triangles,
    which project onto segments, are the steps between its levels). None when it
    does not, or when its boundary pinches at a vertex: the caller sweeps those
    triangle by triangle.
    """
    triangles = mesh.faces[patch]
    used, local = np.unique(triangles, return_inverse=True)
    local = local.reshape(-1, 3)
    m = len(used)
    low = mesh.vertices[used]
    top = low.copy()
    top[:, 0] = x_top

    # No overlap in projection: the union of the projected triangles (each turned
    # counter-clockwise) has the sum of their areas.
    projected = low[local][:, :, 1:] * _MM  # (k, 3, 2), mm
    u, v = projected[:, 1] - projected[:, 0], projected[:, 2] - projected[:, 0]
    signed = 0.5 * (u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
    ccw = np.where(signed[:, None] >= 0, [0, 1, 2], [0, 2, 1])
    outlines = [projected[i, ccw[i]] for i in np.flatnonzero(np.abs(signed) > 0)]
    union = manifold3d.CrossSection(outlines, manifold3d.FillRule.Positive).area()
    total = float(np.abs(signed).sum())
    if union < total - _PROJECTION_OVERLAP * max(total, 1.0):
        return None

    edges = local[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    keys = edges[:, 0] * m + edges[:, 1]
    boundary = edges[~np.isin(keys, edges[:, 1] * m + edges[:, 0])]
    if np.any(np.bincount(boundary[:, 0], minlength=m) > 1):
        return None  # pinched boundary: the walls would meet four at an edge
    a, b = boundary[:, 0], boundary[:, 1]
    walls = np.concatenate([np.column_stack([b, a, a + m]), np.column_stack([b, a + m, b + m])])
    faces = np.concatenate([local, local[:, ::-1] + m, walls])
    solid = manifold3d.Manifold(
        manifold3d.Mesh64(
            vert_properties=np.ascontiguousarray(np.concatenate([low, top]), dtype=np.float64),
            tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
        )
    )
    if solid.status() != manifold3d.Error.NoError:
        return None
    return solid


def _check_undercut_free(solid: manifold3d.Manifold, x_top: float, step: str):
    """Raise unless every face of ``solid`` faces -x, is parallel to x or is its top cap.

    A face turned toward +x below the top is a ceiling: material above a hollow, which
    the cavity must never have (the base would keep a loose piece under it).
    """
    mesh = from_manifold(solid)
    normals = mesh.face_normals
    below_top = mesh.triangles[:, :, 0].min(axis=1) < x_top - _TOP_TOLERANCE
    ceiling = (normals[:, 0] > _CEILING_TOLERANCE) & below_top
    area = float(mesh.area_faces[ceiling].sum())
    if area > _CEILING_AREA:
        raise GeometryError(
            f"step '{step}' is not undercut-free: {area * 1e6:.3g} mm² of its surface faces "
            "+x below its top (a manifold3d boolean went wrong)"
        )
    return solid


def _shadow(
    region: manifold3d.Manifold, x_top: float, step: str
) -> tuple[manifold3d.Manifold, bool]:
    """Everything from ``region``'s lowest x up to ``x_top``, column by column (exact).

    The union of the sweeps up to the plane x = x_top of the region's lower surface:
    its −x-facing triangles with the vertical ones between them, grouped into
    edge-connected patches. A patch that projects onto the y–z plane without
    overlapping itself (every patch of a part without an overhang along x) is swept
    as one closed mesh; the others triangle by triangle, as the union of the prisms
    between each −x-facing triangle and its projection. For every (y, z) the union
    spans from the lowest point of the region in that column to x_top.

    Sweeping each triangle separately everywhere would unite prisms that share their
    side faces exactly, and manifold3d's union of such solids depends on their order:
    one order lost 2 mm³ of a trapezoid's shadow and left a ceiling in it, so the base
    kept a loose 0.08 mm wedge under the ceiling, which the sliver filter then dropped,
    a void between base and insert. The result is checked to be undercut-free.

    Returns the shadow, and whether it had to be rebuilt as one prism per triangle (the
    ``triangle-sweep`` fallback, on the record of every evaluation).
    """
    mesh = from_manifold(region)
    nx = mesh.face_normals[:, 0]
    facing = nx < -_FACING_TOLERANCE
    lower = nx <= _FACING_TOLERANCE  # facing, or parallel to x (a step between levels)
    pairs = mesh.face_adjacency[np.all(lower[mesh.face_adjacency], axis=1)]
    patches = trimesh.graph.connected_components(pairs, nodes=np.flatnonzero(lower), min_len=1)
    pieces = []
    for patch in patches:
        patch = np.asarray(patch)
        if not np.any(facing[patch]):
            continue  # only faces parallel to x: they sweep nothing
        solid = _column_solid(mesh, patch, x_top)
        if solid is not None:
            pieces.append(solid)
            continue
        pieces.extend(_prisms(mesh.triangles[patch[facing[patch]]], x_top))
    if not pieces:
        return manifold3d.Manifold(), False
    union = manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add)
    try:
        return _check_undercut_free(_solid_components(union, step), x_top, step), False
    except GeometryError:
        # Where two patch solids meet, their union can keep a sliver of ceiling
        # (measured: 0.27 mm² on the bevel gear's fingers at B = 24.5 mm, t = 7.3 mm).
        # The same shadow as the union of one prism per -x-facing triangle, checked again.
        prisms = _prisms(mesh.triangles[facing], x_top)
        union = manifold3d.Manifold.batch_boolean(prisms, manifold3d.OpType.Add)
        return _check_undercut_free(_solid_components(union, step), x_top, step), True


def _prisms(triangles: np.ndarray, x_top: float) -> list[manifold3d.Manifold]:
    """The prism between each triangle (k, 3, 3) m and its projection onto x = x_top."""
    projected = triangles.copy()
    projected[:, :, 0] = x_top
    corners = np.concatenate([triangles, projected], axis=1)  # (k, 6, 3)
    return [manifold3d.Manifold.hull_points(c) for c in corners]


def _grown(shadow: manifold3d.Manifold, b: float, step: str) -> manifold3d.Manifold:
    """The shadow grown by b: union of its copies moved by (-b, b·dy, b·dz), checked."""
    copies = [shadow.translate((-b, b * dy, b * dz)) for dy, dz in _GROWTH_DIRECTIONS]
    union = manifold3d.Manifold.batch_boolean(copies, manifold3d.OpType.Add)
    x_top = shadow.bounding_box()[3] - b  # the copies' common top plane
    return _check_undercut_free(_solid_components(union, step), x_top, step)


def _yz_section(solid: manifold3d.Manifold) -> manifold3d.CrossSection:
    """Projection of a solid onto the y–z plane, in mm, as a filled CrossSection."""
    # (x, y, z) -> (y, z, x) so that manifold3d's projection plane (x–y) is the y–z plane.
    to_yzx = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]) * _MM
    projected = solid.transform(to_yzx).project()
    return manifold3d.CrossSection(projected.to_polygons(), manifold3d.FillRule.Positive)


def _centroid(section: manifold3d.CrossSection) -> np.ndarray:
    """Area centroid of a CrossSection (shoelace formula over its contours)."""
    area, moment = 0.0, np.zeros(2)
    for polygon in section.to_polygons():
        p, q = np.asarray(polygon), np.roll(np.asarray(polygon), -1, axis=0)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        area += 0.5 * cross.sum()
        moment += ((p + q) * cross[:, None]).sum(axis=0) / 6.0
    return moment / area


def _key_footprint(shadow: manifold3d.Manifold, min_size: float):
    """Rectangle (y0, y1, z0, z1), m, inside the cavity's y–z footprint, or None."""
    section = _yz_section(shadow)
    if section.is_empty():
        return None
    low_y, low_z, high_y, high_z = section.bounds()
    centre = _centroid(section)
    half = 0.5 * _KEY_FRACTION * np.array([high_y - low_y, high_z - low_z])
    while np.all(2 * half >= min_size * _MM):
        rectangle = manifold3d.CrossSection.square(tuple(2 * half)).translate(tuple(centre - half))
        outside = (rectangle - section).area()
        if outside <= 1e-9 * rectangle.area():
            y0, z0 = (centre - half) / _MM
            y1, z1 = (centre + half) / _MM
            return float(y0), float(y1), float(z0), float(z1)
        half *= _KEY_SHRINK
    return None


def _section_thickness(removed: trimesh.Trimesh, T: float, B: float, z: np.ndarray):
    """Rigid depth along x at each z: from the back x = -T to the first removed point.

    Rays along +x from behind the blank over a grid of y across the width; the minimum
    over y is the bending depth of a section whose recess spans the full width.
    """
    ys = np.linspace(-0.49 * B, 0.49 * B, 11)
    yy, zz = np.meshgrid(ys, z)
    origins = np.column_stack([np.full(yy.size, -T - 1e-3), yy.ravel(), zz.ravel()])
    directions = np.tile([1.0, 0.0, 0.0], (len(origins), 1))
    locations, ray_index, _ = removed.ray.intersects_location(
        origins, directions, multiple_hits=True
    )
    # x of the first removed point along each ray; rays that miss keep the face plane.
    first = np.zeros(len(origins))
    np.minimum.at(first, ray_index, locations[:, 0])
    depth = np.clip(first + T, 0.0, T).reshape(yy.shape)
    return depth.min(axis=1)


# --------------------------------------------------------------------------------------
# One side, in the left-finger frame


def _blank(B: float, T: float, z_range: tuple[float, float]) -> manifold3d.Manifold:
    return _box((-T, -0.5 * B, z_range[0]), (0.0, 0.5 * B, z_range[1]))


def _footprint_box(B: float, z_range, extent: float) -> manifold3d.Manifold:
    return _box((-extent, -0.5 * B, z_range[0]), (extent, 0.5 * B, z_range[1]))


def _extent(*solids: manifold3d.Manifold) -> float:
    """A length past every solid's bounding box, for cutting boxes that cut only inside."""
    boxes = np.array([s.bounding_box() for s in solids])
    return 1.0 + float(np.abs(boxes).max())


def _nominal_cut_side(nominal, B, t, thickness, z_range, tag) -> FingerSide:
    footprint = _footprint_box(B, z_range, _extent(nominal))
    x_face = _footprint_extreme_x(nominal, footprint, f"nominal part ({tag})") + t
    part = nominal.translate((-x_face, 0.0, 0.0))
    blank = _blank(B, thickness, z_range)
    base_solid = check_manifold_status(blank - part, f"nominal_cut ({tag}): blank minus part")
    base = _mesh(base_solid, f"nominal_cut ({tag}): rigid finger")
    z = np.linspace(z_range[0], z_range[1], N_SECTION_SAMPLES)
    recess = check_manifold_status(part ^ blank, f"nominal_cut ({tag}): recess")
    if recess.is_empty():
        section = np.full_like(z, thickness)
    else:
        section = _section_thickness(_mesh(recess, f"nominal_cut ({tag}): recess"), thickness, B, z)
    return FingerSide(
        base=base,
        insert=None,
        pieces=_body_pieces(base_solid),
        volume=float(base_solid.volume()),
        face_offset=x_face,
        contact_offset=x_face,
        section_thickness=section,
    )


def _body_pieces(solid: manifold3d.Manifold) -> tuple[np.ndarray, ...]:
    """The simulated body's exact convex pieces (module docstring, "Simulated body")."""
    try:
        return exact_convex_pieces(solid, MAX_EXACT_PIECES)
    except GeometryError as error:  # the design's to score 0, not the run's end
        raise GeometryError(
            f"the finger body could not be cut into convex pieces: {error}"
        ) from None


def _slot(slot, cavity, blank, B, z_range, x_top, tag) -> manifold3d.Manifold | None:
    """The trapezoidal slot (d, w, α1, α2) across the width around the cavity's mouth;
    None without a slot (d = 0).

    The slot bottom is the mouth's z extent widened by w (w/2 on each side), so the
    walls' feet sit w/2 beyond the mouth and lean outward by αi/2: a funnel that guides
    a part arriving off its pose into the cavity. (A bottom narrower than the mouth
    would lie inside the cavity and cut nothing.)
    """
    if slot is None:
        return None
    d, w, alpha1, alpha2 = slot
    mouth = _yz_section(check_manifold_status(cavity ^ blank, f"sms ({tag}): cavity mouth"))
    _, z_low, _, z_high = (value / _MM for value in mouth.bounds())
    polygon = slot_polygon_xz(
        d, (z_high - z_low) + w, alpha1, alpha2, 0.5 * (z_low + z_high), z_range, x_top
    )
    if len(polygon) == 0:
        return None
    prism = _prism(polygon, B + 2e-3)  # wider than the blank: no skin at its sides
    return to_manifold(prism, f"sms ({tag}): slot prism")


def _sms_side(
    nominal,
    envelope,
    B,
    t,
    b,
    H,
    z_range,
    print_resolution,
    key_depth,
    key_clearance,
    tag,
    slot=None,
) -> FingerSide:
    T = H + t + b
    footprint = _footprint_box(B, z_range, _extent(nominal, envelope))
    x_face = _footprint_extreme_x(envelope, footprint, f"envelope ({tag})") + t
    x_contact = _footprint_extreme_x(nominal, footprint, f"nominal part ({tag})") + t
    # Both dipped t deep from their own extreme point (module docstring, "Two dips").
    hull = envelope.translate((-x_face, 0.0, 0.0))
    part = nominal.translate((-x_contact, 0.0, 0.0))
    blank = _blank(B, T, z_range)

    # Immersion region: envelope and dipped part inside the blank's x range, over the
    # footprint widened by b (material just beside the footprint, grown by b, still
    # reaches into the blank).
    margin = b + 1e-3
    region_box = _box(
        (-T, -0.5 * B - margin, z_range[0] - margin), (0.0, 0.5 * B + margin, z_range[1] + margin)
    )
    union = check_manifold_status(hull + part, f"sms ({tag}): envelope ∪ dipped part")
    region = check_manifold_status(union ^ region_box, f"sms ({tag}): immersion region")
    x_top = b + 1e-3  # past the face plane even after the copies move by -b
    shadow, triangle_sweep = _shadow(
        region, x_top, f"sms ({tag}): undercut-free sweep of the region"
    )
    if shadow.is_empty():
        raise ValueError(f"sms ({tag}): the envelope does not dip into the finger (t = {t:g} m)")
    cavity = _grown(shadow, b, f"sms ({tag}): cavity grown by b")

    key_box = groove = None
    if key_depth > 0:
        footprint_yz = _key_footprint(
            check_manifold_status(shadow ^ blank, f"sms ({tag}): cavity footprint"),
            max(2 * print_resolution, 2 * key_clearance, 1e-4),
        )
        if footprint_yz is not None:
            y0, y1, z0, z1 = footprint_yz
            bottom = -t - b - key_depth
            key_box = _box((bottom, y0, z0), (x_top, y1, z1))
            c = key_clearance
            groove = _box((bottom - c, y0 - c, z0 - c), (x_top, y1 + c, z1 + c))

    removed = cavity if groove is None else cavity + groove
    filled = cavity if key_box is None else cavity + key_box
    # sms_cutout: the slot is cut into the rigid base's face around the cavity; the insert
    # keeps its part-shaped face, standing proud of the slot bottom.
    slot_solid = _slot(slot, cavity, blank, B, z_range, x_top, tag)
    if slot_solid is not None:
        removed = check_manifold_status(removed + slot_solid, f"sms ({tag}): cavity ∪ slot")
    base_solid = check_manifold_status(blank - removed, f"sms ({tag}): blank minus cavity")
    base_solid = _drop_slivers(base_solid, print_resolution, f"sms ({tag}): base slivers")
    insert_solid = check_manifold_status(
        (filled ^ blank) - part, f"sms ({tag}): cavity minus dipped part"
    )
    insert_solid = _drop_slivers(insert_solid, print_resolution, f"sms ({tag}): insert slivers")
    base = _mesh(base_solid, f"sms ({tag}): rigid base")
    insert = _mesh(insert_solid, f"sms ({tag}): insert")

    # The simulated body: base ∪ insert with the key clearance closed.
    body_solid = check_manifold_status(blank - part, f"sms ({tag}): body")
    if slot_solid is not None:
        body_solid = check_manifold_status(
            body_solid - (slot_solid - filled), f"sms ({tag}): body minus slot"
        )
    _mesh(body_solid, f"sms ({tag}): body")  # a valid solid, or the design's error
    z = np.linspace(z_range[0], z_range[1], N_SECTION_SAMPLES)
    removed_mesh = _mesh(
        check_manifold_status(removed ^ _blank(1.01 * B, T, z_range), f"sms ({tag}): recess"),
        f"sms ({tag}): recess",
    )
    return FingerSide(
        base=base,
        insert=insert,
        pieces=_body_pieces(body_solid),
        volume=float(base_solid.volume() + insert_solid.volume()),
        face_offset=x_face,
        contact_offset=x_contact,
        section_thickness=_section_thickness(removed_mesh, T, B, z),
        collision_model=collision_model_name([TRIANGLE_SWEEP] * triangle_sweep),
    )


# --------------------------------------------------------------------------------------
# Public API


def _rotated(solid: manifold3d.Manifold) -> manifold3d.Manifold:
    matrix = np.hstack([_ROTATE_Z_180, np.zeros((3, 1))])
    return check_manifold_status(solid.transform(matrix), "rotation of the right side")


def join_sides(
    left: FingerSide, right: FingerSide, *, finger_length: float, tcp_offset: float
) -> ConformalFingers:
    """The pair of fingers from its two sides (each built by a ``*_finger_side`` function
    with the same parameters)."""
    z_range = _finger_z_range("join_sides", finger_length, tcp_offset)
    z = np.linspace(*z_range, N_SECTION_SAMPLES)
    section = np.minimum(left.section_thickness, right.section_thickness)
    for array in (z, section, *left.pieces, *right.pieces):
        array.setflags(write=False)
    return ConformalFingers(
        left_base=left.base,
        right_base=right.base,
        left_insert=left.insert,
        right_insert=right.insert,
        left_pieces=left.pieces,
        right_pieces=right.pieces,
        volume=max(left.volume, right.volume),
        face_offset_left=left.face_offset,
        # Built in the rotated frame, where TCP x = -x': the face plane x'_face maps to -x'_face.
        face_offset_right=-right.face_offset,
        contact_offset_left=left.contact_offset,
        contact_offset_right=-right.contact_offset,
        section_z=z,
        section_thickness=section,
        collision_model=collision_model_name(
            left.collision_model.split("+") + right.collision_model.split("+")
        ),
    )


def _finger_z_range(function: str, finger_length: float, tcp_offset: float):
    finger_length = _check_range(
        function, "finger_length", finger_length, 0.0, math.inf, low_open=True
    )
    tcp_offset = _check_range(function, "tcp_offset", tcp_offset, -math.inf, math.inf)
    return (-tcp_offset, finger_length - tcp_offset)


def nominal_cut_fingers(
    nominal: trimesh.Trimesh,
    *,
    B: float,
    t: float,
    thickness: float,
    finger_length: float,
    tcp_offset: float,
) -> ConformalFingers:
    """State-of-the-art baseline: a rigid blank minus the nominal part dipped t deep.

    docs/concepts.md (``nominal_cut``); the "classic dipping" of SMS paper §3.4 without the
    envelope. Per side the blank's face plane sits t inside the part's extreme x within
    the finger footprint (left: x_face = x_min + t).

    Parameters
    ----------
    nominal : trimesh.Trimesh
        Nominal part in the TCP frame at the grasp pose, m; watertight.
    B : float, m
        Finger width along y, |y| <= B/2.
    t : float, m
        Immersion depth along x, 0 < t < thickness.
    thickness : float, m
        Blank thickness along x.
    finger_length : float, m
        Finger length L along z.
    tcp_offset : float, m
        Distance from the finger base to the TCP: the finger spans
        z in [-tcp_offset, L - tcp_offset].

    Returns
    -------
    fingers : ConformalFingers
        Rigid fingers only (inserts ``None``); frames as in the module docstring.

    Raises
    ------
    ValueError
        If a parameter is outside its range, or the part does not reach the footprint.
    GeometryError
        If a manifold3d step fails (the message names the step).
    """
    sides = [
        nominal_cut_finger_side(
            nominal,
            side,
            B=B,
            t=t,
            thickness=thickness,
            finger_length=finger_length,
            tcp_offset=tcp_offset,
        )
        for side in SIDES
    ]
    return join_sides(*sides, finger_length=finger_length, tcp_offset=tcp_offset)


def nominal_cut_finger_side(
    nominal: trimesh.Trimesh,
    side: str,
    *,
    B: float,
    t: float,
    thickness: float,
    finger_length: float,
    tcp_offset: float,
) -> FingerSide:
    """One side (``"left"`` or ``"right"``) of :func:`nominal_cut_fingers`, with the same
    parameters; :func:`join_sides` pairs the two."""
    name = "nominal_cut_fingers"
    side = _check_side(name, side)
    B = _check_range(name, "B", B, 0.0, math.inf, low_open=True)
    thickness = _check_range(name, "thickness", thickness, 0.0, math.inf, low_open=True)
    t = _check_range(name, "t", t, 0.0, thickness, low_open=True, high_open=True)
    z_range = _finger_z_range(name, finger_length, tcp_offset)
    part = _side_frame(nominal, side, "nominal part")
    return _nominal_cut_side(part, B, t, thickness, z_range, side)


def _side_frame(mesh: trimesh.Trimesh, side: str, what: str) -> manifold3d.Manifold:
    """``mesh`` as a solid in the frame a side is built in: the right side's is rotated
    180° about z."""
    solid = to_manifold(mesh, f"conversion of the {what}")
    return solid if side == "left" else _rotated(solid)


def _check_side(function: str, side: str) -> str:
    if side not in SIDES:
        raise ValueError(
            f"The 'side' parameter of {function} must be 'left' or 'right'. Got {side!r}."
        )
    return side


def sms_fingers(
    nominal: trimesh.Trimesh,
    envelope: trimesh.Trimesh,
    *,
    B: float,
    t: float,
    b: float,
    H: float,
    finger_length: float,
    tcp_offset: float,
    print_resolution: float,
    key_depth: float = 1e-3,
    key_clearance: float = 1e-4,
    slot: tuple[float, float, float, float] | None = None,
) -> ConformalFingers:
    """SMS fingers: rigid base with an undercut-free cavity and a compliant insert.

    SMS paper §3.4, docs/concepts.md. Per side, the face plane sits t inside the envelope's
    extreme x within the finger footprint. Rigid base = blank of thickness H + t + b
    minus the cavity (the envelope's immersion region, and the dipped nominal part,
    swept along the opening direction and grown by b) and the key groove; insert = the
    cavity and key, inside the blank, minus the nominal part dipped t deep. The
    construction and its approximations are listed in the module docstring.

    Parameters
    ----------
    nominal : trimesh.Trimesh
        Nominal part in the TCP frame at the grasp pose, m; watertight.
    envelope : trimesh.Trimesh
        SMS envelope in the TCP frame (union of the part, its variants and its posed
        copies, `gripopt.part_shaped.stage1.sms_envelope`), m; watertight.
    B : float, m
        Finger width along y (B* of §3.3).
    t : float, m
        Immersion depth along x (t* of §3.3), > 0.
    b : float, m
        Insert thickness behind the contact, > 0.
    H : float, m
        Rigid finger thickness from the stiffness hierarchy (§3.3, eq. 4); the blank is
        H + t + b thick.
    finger_length : float, m
        Finger length L along z.
    tcp_offset : float, m
        Distance from the finger base to the TCP.
    print_resolution : float, m
        Components thinner than this are dropped, >= 0.
    key_depth : float, m
        How far the form-fit key reaches into the base below the deepest cavity floor,
        in [0, H); 0 for no key.
    key_clearance : float, m
        Gap between the key and its groove, >= 0.
    slot : (d, w, alpha1, alpha2) or None, m and rad
        ``sms_cutout``: a trapezoidal slot of depth d in the base's face across the
        width, around the cavity's mouth: its bottom is the mouth's z extent plus w,
        its walls lean outward by αi/2 (the cutout family's convention); the insert is
        not cut. None or d = 0: the plain ``sms`` finger, exactly.

    Returns
    -------
    fingers : ConformalFingers

    Raises
    ------
    ValueError
        If a parameter is outside its range, or the envelope does not reach the
        footprint.
    GeometryError
        If a manifold3d step fails or gives an invalid solid (the message names it).
    """
    parameters = dict(
        B=B,
        t=t,
        b=b,
        H=H,
        finger_length=finger_length,
        tcp_offset=tcp_offset,
        print_resolution=print_resolution,
        key_depth=key_depth,
        key_clearance=key_clearance,
        slot=slot,
    )
    sides = [sms_finger_side(nominal, envelope, side, **parameters) for side in SIDES]
    return join_sides(*sides, finger_length=finger_length, tcp_offset=tcp_offset)


def sms_finger_side(
    nominal: trimesh.Trimesh,
    envelope: trimesh.Trimesh,
    side: str,
    *,
    B: float,
    t: float,
    b: float,
    H: float,
    finger_length: float,
    tcp_offset: float,
    print_resolution: float,
    key_depth: float = 1e-3,
    key_clearance: float = 1e-4,
    slot: tuple[float, float, float, float] | None = None,
) -> FingerSide:
    """One side (``"left"`` or ``"right"``) of :func:`sms_fingers`, with the same
    parameters; :func:`join_sides` pairs the two."""
    name = "sms_fingers"
    side = _check_side(name, side)
    B = _check_range(name, "B", B, 0.0, math.inf, low_open=True)
    t = _check_range(name, "t", t, 0.0, math.inf, low_open=True)
    b = _check_range(name, "b", b, 0.0, math.inf, low_open=True)
    H = _check_range(name, "H", H, 0.0, math.inf, low_open=True)
    print_resolution = _check_range(name, "print_resolution", print_resolution, 0.0, math.inf)
    key_depth = _check_range(name, "key_depth", key_depth, 0.0, H, high_open=True)
    key_clearance = _check_range(name, "key_clearance", key_clearance, 0.0, math.inf)
    z_range = _finger_z_range(name, finger_length, tcp_offset)
    part = _side_frame(nominal, side, "nominal part")
    hull = _side_frame(envelope, side, "SMS envelope")
    if slot is not None and slot[0] <= 0:
        slot = None
    return _sms_side(
        part, hull, B, t, b, H, z_range, print_resolution, key_depth, key_clearance, side, slot
    )


def undercut_free(
    base: trimesh.Trimesh,
    cavity_points: np.ndarray,
    direction: Sequence[float] = (1.0, 0.0, 0.0),
    *,
    offset: float = 1e-6,
) -> bool:
    """Whether every cavity point can leave along ``direction`` without crossing ``base``.

    docs/concepts.md (geometry validation: cavity undercut-free, ray test along x).

    Parameters
    ----------
    base : trimesh.Trimesh
        Rigid finger, m.
    cavity_points : (k, 3) float, m
        Points on the cavity's surface (the base's surface facing the insert).
    direction : (3,) float
        Opening direction; +x in the left-finger frame (toward the face plane).
    offset : float, m
        Each ray starts this far along ``direction`` from its point, so that it does
        not hit the surface it starts on.

    Returns
    -------
    is_free : bool
        True when no ray hits the base.
    """
    direction = np.asarray(direction, float)
    direction = direction / np.linalg.norm(direction)
    points = np.asarray(cavity_points, float).reshape(-1, 3)
    origins = points + offset * direction
    locations, index, _ = base.ray.intersects_location(
        origins, np.tile(direction, (len(points), 1)), multiple_hits=True
    )
    # trimesh's ray test accepts hits slightly *behind* the origin (its tolerance is
    # larger than ``offset``), which would report the start face itself: keep only hits
    # ahead of the origin.
    ahead = np.einsum("ij,j->i", locations - origins[index], direction) > 0.0
    return not bool(np.any(ahead))
