"""Both fingers seated on the part, for the grasp picture of the run report.

:func:`grasp_picture_data` seats both fingers on the part along the closing axis
(:func:`seat_offsets`), marks the finger faces in contact (refining a coarse finger face
near the part so the contact region shows), carries the mounting holes into the TCP frame
and measures the finger: the numbers :func:`gripopt.report.grasp_picture.plot_grasp_picture`
draws, computed without matplotlib.

Frames (docs/concepts.md). The TCP frame has x = the closing direction, z = along the
fingers (the approach axis), y = across. A finger mesh is given in the *left-finger
frame*: inner contact face on the plane x = 0, material at x <= 0, width B along y over
[-B/2, B/2], length L along z from the base z = -tcp_offset to the tip. The left finger
maps to the TCP frame as p -> p + (s_left, 0, 0), the right finger as
p -> (s_right - x, -y, z) (a 180° turn about z plus a shift). The part is in the TCP frame.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import trimesh

__all__ = ["GraspPicture", "HoleMark", "grasp_picture_data", "seat_offsets"]

#: Default contact distance: this share of the part's largest extent, but at least the
#: floor (m) — well under print resolution, well above the mesh tolerance.
CONTACT_SHARE, CONTACT_FLOOR = 0.02, 0.2e-3
#: Default largest edge (m) near the part, as a share of its largest extent: a coarse
#: finger face (a box side is two triangles) is split there so the contact region shows.
RESOLUTION_SHARE = 1.0 / 20.0
#: Batch sizes of the distance queries: points per R-tree query, (point, triangle) pairs
#: per closest-point evaluation (~70 MB of float64 at a time).
POINTS_PER_QUERY, PAIRS_PER_BATCH = 512, 1_000_000
#: Extra halvings of the faces along the contact region's edge.
BOUNDARY_LEVELS = 2
#: Most faces refinement may add to one finger (bounds the drawing time).
MAX_ADDED_FACES = 20_000

_M_TO_MM = 1e3


class HoleMark(NamedTuple):
    """A mounting (or pin) hole to mark: its label as it should read (e.g. "M5 Ø5.5"),
    where it enters the finger (m) and its direction into the material (unit vector),
    both in the left-finger frame, and its diameter (m)."""

    label: str
    centre: tuple[float, float, float]
    axis: tuple[float, float, float]
    diameter: float


class GraspPicture(NamedTuple):
    """What :func:`plot_grasp_picture` draws, in m and the TCP frame.

    Parameters
    ----------
    left, right, part : trimesh.Trimesh, m
        The seated fingers, refined near the part (see :func:`grasp_picture_data`).
    contact_left, contact_right : (n_faces,) bool
        Per face of ``left`` / ``right``: its centroid lies within ``contact_distance``
        of the part's surface.
    holes : tuple of (str, (3,) float m, (3,) float, float m)
        (label, centre, unit axis, diameter) of every hole in the TCP frame: the left
        finger's first, then the right finger's, in the order given.
    dimensions : dict of str to float, m
        "L" (along z), "B" (along y), "H" (along x): the left finger's bounding box in
        its own frame.
    offsets : (float, float), m
        (s_left, s_right): the left face plane's and the right face plane's x.
    title : str
    contact_distance : float, m
        Defines the contact faces (named in the legend).
    """

    left: trimesh.Trimesh
    right: trimesh.Trimesh
    part: trimesh.Trimesh
    contact_left: np.ndarray
    contact_right: np.ndarray
    holes: tuple[tuple[str, np.ndarray, np.ndarray, float], ...]
    dimensions: dict[str, float]
    offsets: tuple[float, float]
    title: str
    contact_distance: float


# --- frames -----------------------------------------------------------------------------


def _left_matrix(s_left: float) -> np.ndarray:
    """(4, 4): left-finger frame -> TCP frame for the left finger, p + (s_left, 0, 0)."""
    matrix = np.eye(4)
    matrix[0, 3] = s_left
    return matrix


def _right_matrix(s_right: float) -> np.ndarray:
    """(4, 4): left-finger frame -> TCP frame for the right finger, (s_right - x, -y, z)."""
    matrix = np.diag([-1.0, -1.0, 1.0, 1.0])
    matrix[0, 3] = s_right
    return matrix


def _moved(mesh: trimesh.Trimesh, matrix: np.ndarray) -> trimesh.Trimesh:
    moved = mesh.copy()
    moved.apply_transform(matrix)
    return moved


# --- seating ----------------------------------------------------------------------------


def _closest_hit(target: trimesh.Trimesh, origins: np.ndarray, direction: np.ndarray):
    """The shortest distance (m) along ``direction`` (+x or -x) from any of the (n, 3)
    origins to ``target``'s surface, or None if no ray meets it.

    Cast in bulk: an R-tree query of a batch of ray segments through the target's x
    range, then a barycentric test of each candidate triangle in the y–z plane. Exact in
    float64 (Embree is float32), and ~5× faster than trimesh's ray-by-ray intersector."""
    sign = float(np.sign(direction[0]))
    origins = np.asarray(origins, dtype=float)
    lowest, highest = target.bounds[:, 0]
    start = np.maximum(origins[:, 0], lowest) if sign > 0 else np.full(len(origins), lowest)
    end = np.full(len(origins), highest) if sign > 0 else np.minimum(origins[:, 0], highest)
    # no ray goes less far than to the target's bounding box: cast the rays in the order
    # of that bound and stop once it passes the best hit (the rest cannot beat it)
    bound = sign * ((lowest if sign > 0 else highest) - origins[:, 0])
    rays = np.flatnonzero(start <= end)
    rays = rays[np.argsort(bound[rays], kind="stable")]
    best = np.inf
    for chunk in np.array_split(rays, max(1, -(-len(rays) // POINTS_PER_QUERY))):
        if len(chunk) == 0 or bound[chunk[0]] >= best:
            break
        mins, maxs = origins[chunk].copy(), origins[chunk].copy()
        mins[:, 0], maxs[:, 0] = start[chunk], end[chunk]
        ids, counts = target.triangles_tree.intersection_v(mins, maxs)
        if len(ids) == 0:
            continue
        triangles = target.triangles[ids.astype(np.intp)]  # (m, 3, 3)
        points = origins[np.repeat(chunk, counts.astype(np.intp))]
        corners = triangles[:, :, 1:] - points[:, None, 1:]  # y–z, relative to the ray
        # twice the signed areas opposite each corner; their sum is the triangle's
        weights = np.stack(
            [
                _cross_2d(corners[:, 1], corners[:, 2]),
                _cross_2d(corners[:, 2], corners[:, 0]),
                _cross_2d(corners[:, 0], corners[:, 1]),
            ],
            axis=1,
        )
        area = weights.sum(axis=1)
        # a face edge-on to the ray is skipped: its neighbours are hit at the same place
        flat = np.abs(area) <= 1e-12 * np.abs(weights).sum(axis=1) + 1e-300
        inside = ~flat & np.all(
            weights * np.sign(area)[:, None] >= -1e-9 * np.abs(area)[:, None], axis=1
        )
        if not inside.any():
            continue
        x = np.einsum("ij,ij->i", weights[inside], triangles[inside, :, 0]) / area[inside]
        distance = sign * (x - points[inside, 0])
        best = min(best, float(distance[distance >= 0.0].min(initial=np.inf)))
    return None if np.isinf(best) else best


def _cross_2d(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """(n,): the z of the cross product of (n, 2) vectors."""
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


def _in_shadow(points: np.ndarray, mesh: trimesh.Trimesh) -> np.ndarray:
    """Points whose (y, z) lie in the (y, z) bounding box of ``mesh`` (could hit it along x)."""
    low, high = mesh.bounds[0, 1:], mesh.bounds[1, 1:]
    return points[np.all((points[:, 1:] >= low) & (points[:, 1:] <= high), axis=1)]


def _gap(finger: trimesh.Trimesh, part: trimesh.Trimesh, towards: np.ndarray):
    """How far ``finger`` (TCP frame, clear of the part on the ``towards`` side) can move
    along ``-towards`` before it touches ``part``; None if it would pass by.

    Rays from each mesh's vertices onto the other: the first contact of two polyhedra
    under a translation is a vertex of one on a face of the other (edge-on-edge contacts
    are seen up to the edges' crossing angle)."""
    hits = [
        _closest_hit(finger, _in_shadow(part.vertices, finger), towards),
        _closest_hit(part, _in_shadow(finger.vertices, part), -towards),
    ]
    hits = [hit for hit in hits if hit is not None]
    return min(hits) if hits else None


def seat_offsets(
    left: trimesh.Trimesh, right: trimesh.Trimesh, part: trimesh.Trimesh
) -> tuple[float, float]:
    """The x shifts (s_left, s_right), m, that bring each finger (left-finger frame) to
    just touch the part (TCP frame), the left approaching from -x, the right from +x.

    Each finger is placed clear of the part and moved by the smallest gap along x (see
    ``_gap``). A finger that misses the part touches its bounding box instead. For
    fingers whose face is the plane x = 0, the shifts are the seated faces' x.
    """
    part_low, part_high = part.bounds[:, 0]
    margin = 0.1 * float(np.max(part.extents)) + 1e-3  # any clearance works; keep it small

    start = part_low - left.bounds[1, 0] - margin
    gap = _gap(_moved(left, _left_matrix(start)), part, np.array([-1.0, 0.0, 0.0]))
    s_left = part_low - left.bounds[1, 0] if gap is None else start + gap

    # the right finger's smallest TCP x is s_right - (its largest x in its own frame)
    start = part_high + right.bounds[1, 0] + margin
    gap = _gap(_moved(right, _right_matrix(start)), part, np.array([1.0, 0.0, 0.0]))
    s_right = part_high + right.bounds[1, 0] if gap is None else start - gap
    return float(s_left), float(s_right)


# --- contact ----------------------------------------------------------------------------


def _surface_distances(part: trimesh.Trimesh, points: np.ndarray, reach) -> np.ndarray:
    """(n,) m: each point's distance from the part's surface where it is at most ``reach``
    (m, scalar or (n,)), inf where it is farther.

    Exact: the closest surface point's triangle meets the point's box of half-side
    min(reach, distance to the nearest vertex), so an R-tree query of that box finds it
    (``trimesh.proximity`` runs out of memory on a fine cylinder's fan-shaped caps).
    """
    points = np.asarray(points, dtype=float)
    found = np.full(len(points), np.inf)
    if len(points) == 0:
        return found
    reach = np.broadcast_to(np.asarray(reach, dtype=float), (len(points),))
    nearest_vertex, _ = part.kdtree.query(points)
    half = np.minimum(reach, nearest_vertex)
    tree, triangles = part.triangles_tree, part.triangles
    for chunk in np.array_split(np.arange(len(points)), -(-len(points) // POINTS_PER_QUERY)):
        ids, counts = tree.intersection_v(
            points[chunk] - half[chunk, None], points[chunk] + half[chunk, None]
        )
        ids, owners = ids.astype(np.intp), np.repeat(chunk, counts.astype(np.intp))
        # bounded memory however many candidates a point has
        for start in range(0, len(ids), PAIRS_PER_BATCH):
            batch = slice(start, start + PAIRS_PER_BATCH)
            owner = owners[batch]
            if len(owner) == 0:
                continue
            closest = trimesh.triangles.closest_point(triangles[ids[batch]], points[owner])
            lengths = np.linalg.norm(closest - points[owner], axis=1)
            # owners come sorted: reduce each point's run (ufunc.at is far slower)
            starts = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
            found[owner[starts]] = np.minimum(
                found[owner[starts]], np.minimum.reduceat(lengths, starts)
            )
    found = np.minimum(found, nearest_vertex)  # a vertex is a surface point too
    found[found > reach] = np.inf
    return found


def _refined_near(
    mesh: trimesh.Trimesh, part: trimesh.Trimesh, distance: float, max_edge: float
) -> trimesh.Trimesh:
    """``mesh`` with its faces near the part split (a face's contact is its centroid's).

    Faces in the part's box grown by ``distance`` are split to edges <= ``max_edge``,
    then ``BOUNDARY_LEVELS`` times more those that may straddle the contact region's
    edge, at most ``MAX_ADDED_FACES`` added. The neighbours keep T-junctions: the same
    surface, no longer watertight."""
    if not np.isfinite(max_edge):
        return mesh
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    low, high = part.bounds[0] - distance, part.bounds[1] + distance
    budget = len(faces) + MAX_ADDED_FACES

    def measured(vertices, faces):
        triangles = vertices[faces]
        longest = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=2).max(axis=1)
        return triangles, longest

    while True:
        triangles, longest = measured(vertices, faces)
        near = np.all((triangles.max(axis=1) >= low) & (triangles.min(axis=1) <= high), axis=1)
        index = np.flatnonzero(near & (longest > max_edge))
        if len(index) == 0 or len(faces) + 3 * len(index) > budget:
            break
        vertices, faces = trimesh.remesh.subdivide(vertices, faces, face_index=index)
    check = near
    for _ in range(BOUNDARY_LEVELS):
        candidates = np.flatnonzero(check)
        size = longest[candidates]
        gaps = _surface_distances(part, triangles[candidates].mean(axis=1), distance + size)
        index = candidates[np.abs(gaps - distance) < size]
        if len(index) == 0 or len(faces) + 3 * len(index) > budget:
            break
        vertices, faces = trimesh.remesh.subdivide(vertices, faces, face_index=index)
        triangles, longest = measured(vertices, faces)
        # subdivide puts the 4 children of each split face last; only they can newly
        # straddle, the rest kept their size and their distance
        check = np.zeros(len(faces), dtype=bool)
        check[len(faces) - 4 * len(index) :] = True
    if len(faces) == len(mesh.faces):
        return mesh
    return trimesh.Trimesh(vertices, faces, process=False)


def _contact_faces(finger: trimesh.Trimesh, part: trimesh.Trimesh, distance: float) -> np.ndarray:
    """(n_faces,) bool: the face centroid is within ``distance`` of the part's surface
    (unsigned: a face deeper than that inside the part is not marked)."""
    centroids = finger.triangles_center
    contact = np.zeros(len(centroids), dtype=bool)
    # only centroids in the part's box grown by the distance can be that close: the
    # proximity query is per point, so skip the rest of a large finger
    low, high = part.bounds[0] - distance, part.bounds[1] + distance
    candidates = np.flatnonzero(np.all((centroids >= low) & (centroids <= high), axis=1))
    contact[candidates] = np.isfinite(_surface_distances(part, centroids[candidates], distance))
    return contact


# --- data -------------------------------------------------------------------------------


def _holes_in_tcp(holes: Sequence[HoleMark], matrix: np.ndarray):
    rotation, shift = matrix[:3, :3], matrix[:3, 3]
    moved = []
    for hole in holes:
        axis = np.asarray(hole.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        centre = rotation @ np.asarray(hole.centre, dtype=float) + shift
        moved.append((hole.label, centre, rotation @ axis, float(hole.diameter)))
    return moved


def grasp_picture_data(
    left: trimesh.Trimesh,
    right: trimesh.Trimesh,
    part: trimesh.Trimesh,
    *,
    holes: Sequence[HoleMark] = (),
    contact_distance: float | None = None,
    offsets: tuple[float, float] | None = None,
    contact_resolution: float | None = None,
    title: str = "",
) -> GraspPicture:
    """Seat the fingers on the part, find the contact faces, place the holes.

    Parameters
    ----------
    left, right, part : trimesh.Trimesh, m
        The fingers, each in the left-finger frame; the part in the TCP frame.
    holes : sequence of HoleMark, optional
        Left-finger frame; marked on both fingers (moved with each).
    contact_distance : float, m, optional
        A finger face whose centroid is this close to the part's surface is in contact
        (unsigned: seated fingers only touch the part). By default 2 % of the part's
        largest extent, at least 0.2 mm.
    offsets : (s_left, s_right), m, optional
        The fingers' x shifts (see the module's frames); by default
        :func:`seat_offsets`.
    contact_resolution : float, m, optional
        Largest edge of the finger faces near the part: larger faces there are split,
        since a coarse face (a box side is two triangles) has its centroid far from the
        part. By default 1/20 of the part's largest extent; ``math.inf``: as given.
    title : str, optional
    """
    extent = float(np.max(part.extents))
    if contact_distance is None:
        contact_distance = max(CONTACT_SHARE * extent, CONTACT_FLOOR)
    if contact_distance <= 0:
        raise ValueError(f"contact_distance must be > 0 m, got {contact_distance!r}")
    if contact_resolution is None:
        contact_resolution = RESOLUTION_SHARE * extent
    if contact_resolution <= 0:
        raise ValueError(f"contact_resolution must be > 0 m, got {contact_resolution!r}")
    if offsets is None:
        offsets = seat_offsets(left, right, part)
    s_left, s_right = (float(value) for value in offsets)

    seated = []
    for mesh, matrix in ((left, _left_matrix(s_left)), (right, _right_matrix(s_right))):
        moved = _refined_near(_moved(mesh, matrix), part, contact_distance, contact_resolution)
        seated.append((moved, _contact_faces(moved, part, contact_distance)))
    (left_tcp, contact_left), (right_tcp, contact_right) = seated

    extents = left.bounds[1] - left.bounds[0]
    dimensions = {"L": float(extents[2]), "B": float(extents[1]), "H": float(extents[0])}
    placed = _holes_in_tcp(holes, _left_matrix(s_left)) + _holes_in_tcp(
        holes, _right_matrix(s_right)
    )
    return GraspPicture(
        left_tcp,
        right_tcp,
        part,
        contact_left,
        contact_right,
        tuple(placed),
        dimensions,
        (s_left, s_right),
        title,
        float(contact_distance),
    )
