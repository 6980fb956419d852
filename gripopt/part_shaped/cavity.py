"""The undercut-free cavity of an SMS finger: the *shadow* of a region along the opening
direction, grown by the insert thickness b, and the ray test that checks a cavity.

SMS paper §3.4, docs/concepts.md. Coordinates are those of the left-finger frame
(:mod:`gripopt.part_shaped.sides`): the opening direction is +x.
:mod:`gripopt.part_shaped.insert` cuts the cavity built here out of the rigid base and
fills it with the insert.

**Undercut-free cavity.** The cavity is the *shadow* of the immersion region along the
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

**Growth by b.** The shadow is grown by the union of its copies translated by
(-b, dy, dz) for (dy, dz) on the 3 × 3 grid of [-b, b]². A union of shadows is a
shadow, so the cavity stays undercut-free exactly; the growth is exact (b) along -x,
i.e. behind the contact, and at least b for a planar wall whose normal lies in the
y–z plane (the square's support b·(|ny| + |nz|) ≥ b); between the copies at a sharp
concave feature it can be less. Axis-aligned offsets, not points on a circle: those
left needle triangles that manifold3d re-triangulated on re-import (the base moved
into the insert by ~0.5 mm³). An exact Minkowski sum (``minkowski_sum``) costs some
30× as much (docs/performance.md, "Figures behind the code's limits").
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.mesh import GeometryError, check_manifold_status, from_manifold

__all__ = [
    "grown",
    "shadow",
    "undercut_free",
]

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

#: manifold3d's 2D CrossSection rounds coordinates to 1e-8 of its unit; the projection test
#: runs in mm so that rounding is 10 pm.
_MM = 1e3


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


def shadow(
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


def grown(shadow: manifold3d.Manifold, b: float, step: str) -> manifold3d.Manifold:
    """The shadow grown by b: union of its copies moved by (-b, b·dy, b·dz), checked."""
    copies = [shadow.translate((-b, b * dy, b * dz)) for dy, dz in _GROWTH_DIRECTIONS]
    union = manifold3d.Manifold.batch_boolean(copies, manifold3d.OpType.Add)
    x_top = shadow.bounding_box()[3] - b  # the copies' common top plane
    return _check_undercut_free(_solid_components(union, step), x_top, step)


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
