"""Solids as the geometry code builds them: the error of a geometry step, manifold3d
conversions, a solid made ready for an STL file, and exact convex pieces of a solid.

Everything here works in metres. trimesh is the mesh type handed around; manifold3d is
used for booleans and as the arbiter of "is this an oriented 2-manifold". Mesh files are
read and written in :mod:`gripopt.geometry.exchange`, a mesh checked and repaired into a
solid in :mod:`gripopt.geometry.repair`.
"""

from __future__ import annotations

import manifold3d
import numpy as np
import trimesh

from gripopt.common.errors import GripoptError

__all__ = [
    "GeometryError",
    "check_manifold_status",
    "exact_convex_pieces",
    "from_manifold",
    "to_manifold",
]


class GeometryError(GripoptError, RuntimeError):
    """A geometry step gave no valid solid: a manifold3d boolean or construction that
    failed, left a ceiling in an undercut-free sweep, or left nothing printable. It
    belongs to the design being built (another design may build fine), not to the code.
    """


def check_manifold_status(solid: manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    """Raise if a manifold3d operation failed; return the solid otherwise.

    Parameters
    ----------
    solid : manifold3d.Manifold
        Result of a manifold3d construction or boolean.
    step : str
        What produced it, for the error message ("union of the convex pieces").

    Raises
    ------
    GeometryError
        If ``solid.status()`` is not ``NoError``.
    """
    status = solid.status()
    if status != manifold3d.Error.NoError:
        raise GeometryError(f"manifold3d failed at step '{step}': {status.name}")
    return solid


def to_manifold(
    mesh: trimesh.Trimesh, step: str = "conversion to manifold3d"
) -> manifold3d.Manifold:
    """Convert a trimesh mesh to a manifold3d solid (double precision).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Watertight, consistently wound mesh.
    step : str
        Name of the step for the error message.

    Returns
    -------
    solid : manifold3d.Manifold

    Raises
    ------
    GeometryError
        If manifold3d rejects the mesh (not an oriented 2-manifold).
    """
    solid = manifold3d.Manifold(
        manifold3d.Mesh64(
            # Fresh writable C arrays: the bindings reject read-only or strided views.
            vert_properties=np.array(mesh.vertices, dtype=np.float64, order="C"),
            tri_verts=np.array(mesh.faces, dtype=np.uint64, order="C"),
        )
    )
    return check_manifold_status(solid, step)


def from_manifold(solid: manifold3d.Manifold) -> trimesh.Trimesh:
    """Convert a manifold3d solid to a trimesh mesh (double precision).

    Parameters
    ----------
    solid : manifold3d.Manifold

    Returns
    -------
    mesh : trimesh.Trimesh
        Vertices and faces exactly as manifold3d indexes them (shared vertices,
        outward winding).
    """
    mesh64 = solid.to_mesh64()
    vertices = np.array(mesh64.vert_properties[:, :3], dtype=np.float64)
    faces = np.array(mesh64.tri_verts, dtype=np.int64)
    # manifold3d already shares vertices; trimesh's processing would merge them again
    # within its 1e-8 tolerance and could collapse legitimately small features.
    return trimesh.Trimesh(vertices=vertices, faces=faces, process=False)


def printable_mesh(mesh: trimesh.Trimesh, tolerance: float = 1e-6) -> trimesh.Trimesh:
    """A solid ready for an STL file, which stores no connectivity.

    Booleans of part-shaped fingers leave edges shorter than a micrometre and places
    where two regions of one solid touch at a vertex (manifold3d keeps those apart by
    index only). Read back from STL — vertices merged by position, degenerate facets
    dropped — such a mesh is no longer closed. So short edges are collapsed
    (``Manifold.set_tolerance``) and coinciding vertices of distinct topology are moved
    ``tolerance`` apart, each towards its own faces. Both change the solid by about a
    micrometre, far below any print resolution.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        A closed solid, m.
    tolerance : float, m
    """
    solid = check_manifold_status(to_manifold(mesh).set_tolerance(tolerance), "set_tolerance")
    clean = from_manifold(solid)
    vertices = np.asarray(clean.vertices, dtype=float).copy()
    faces = np.asarray(clean.faces)
    # Positions as an STL reader sees them: float32, merged within ~10 nm.
    keys = np.round(vertices.astype(np.float32).astype(float) / 1e-8).astype(np.int64)
    _, inverse, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    shared = np.flatnonzero(counts[inverse.ravel()] > 1)
    if len(shared) == 0:
        return clean
    centroids = np.repeat(vertices[faces].mean(axis=1), 3, axis=0)
    sums = np.zeros_like(vertices)
    np.add.at(sums, faces.ravel(), centroids)
    n_faces = np.bincount(faces.ravel(), minlength=len(vertices))
    direction = sums[shared] / n_faces[shared, None] - vertices[shared]
    vertices[shared] += tolerance * direction / np.linalg.norm(direction, axis=1, keepdims=True)
    return trimesh.Trimesh(vertices, faces, process=False)


#: A piece counts as convex when its convex hull exceeds it by at most this volume (m³,
#: 0.01 mm³): manifold3d's booleans leave round-off, not shape, below it.
CONVEX_VOLUME_TOLERANCE = 1e-11

#: A plane cuts a solid when vertices lie farther than this (m) on both of its sides.
_PLANE_TOLERANCE = 1e-9

#: Planes that agree within these (normal components; offset in m) are one plane.
_PLANE_DECIMALS = (9, 10)


def exact_convex_pieces(
    solid: manifold3d.Manifold, max_pieces: int, max_planes: int = 200
) -> tuple[np.ndarray, ...] | None:
    """Convex pieces whose union is exactly ``solid``, or None if it needs too many.

    The solid is cut along the planes of its own faces until every piece is convex: a
    non-convex polyhedron always has a face whose plane has material on both sides, and
    cutting along face planes adds no new surface, so the union of the pieces is the
    solid (docs/decisions.md, "Exact pieces of part-shaped fingers"). Each cut takes the
    face plane that leaves the two halves least concave (their hulls' excess volume), so
    a few cuts suffice for the dents and slots of a blank. Deterministic: manifold3d's
    booleans are, and ties go to the first plane.

    Parameters
    ----------
    solid : manifold3d.Manifold
        A valid solid, m.
    max_pieces : int
        More pieces than this: give up (None) and let the caller approximate.
    max_planes : int
        More distinct face planes than this (a finely curved surface): give up at once.

    Returns
    -------
    tuple of (n, 3) float arrays or None
        The pieces' vertices, m (each piece is the convex hull of its vertices).
    """
    pieces: list[np.ndarray] = []
    pending = [solid]
    while pending:
        piece = pending.pop()
        if piece.is_empty() or piece.volume() <= CONVEX_VOLUME_TOLERANCE:
            continue  # a sliver of round-off a cut left behind
        if piece.hull().volume() - piece.volume() <= CONVEX_VOLUME_TOLERANCE:
            pieces.append(np.array(piece.to_mesh64().vert_properties[:, :3], dtype=float))
            continue
        if len(pieces) + len(pending) + 2 > max_pieces:
            return None
        halves = _least_concave_cut(piece, max_planes)
        if halves is None:
            return None
        pending.extend(halves)
    return tuple(pieces)


def _least_concave_cut(
    solid: manifold3d.Manifold, max_planes: int
) -> tuple[manifold3d.Manifold, manifold3d.Manifold] | None:
    mesh = solid.to_mesh64()
    vertices = np.array(mesh.vert_properties[:, :3], dtype=float)
    planes = _face_planes(vertices, np.array(mesh.tri_verts, dtype=np.int64))
    if len(planes) > max_planes:
        return None
    best, best_excess = None, np.inf
    for normal, offset in planes:
        heights = vertices @ normal - offset
        if heights.max() <= _PLANE_TOLERANCE or heights.min() >= -_PLANE_TOLERANCE:
            continue  # a supporting plane: all material on one side
        halves = solid.split_by_plane(tuple(normal), float(offset))
        excess = sum(h.hull().volume() - h.volume() for h in halves)
        if excess < best_excess:
            best, best_excess = halves, excess
    return best


def _face_planes(vertices: np.ndarray, faces: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """The distinct planes (unit normal, offset) of a mesh's non-degenerate triangles."""
    triangles = vertices[faces]
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    keep = lengths > 1e-14  # twice the area, m²: slivers have no reliable normal
    normals = normals[keep] / lengths[keep, None]
    offsets = np.einsum("ij,ij->i", normals, triangles[keep, 0])
    keys = np.column_stack(
        [normals.round(_PLANE_DECIMALS[0]), offsets.round(_PLANE_DECIMALS[1])]
    )
    _, first = np.unique(keys, axis=0, return_index=True)
    return [(normals[i], float(offsets[i])) for i in sorted(first)]
