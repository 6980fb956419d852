"""Solids as the geometry code builds them: the error of a geometry step, manifold3d
conversions and boxes, a solid made ready for an STL file, and exact convex pieces of a solid.

Everything here works in metres. trimesh is the mesh type handed around; manifold3d is
used for booleans and as the arbiter of "is this an oriented 2-manifold". Mesh files are
read and written in :mod:`gripopt.geometry.exchange`, a mesh checked and repaired into a
solid in :mod:`gripopt.geometry.repair`.
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d
import numpy as np
import trimesh

from gripopt.common.errors import GripoptError

__all__ = [
    "GeometryError",
    "box_solid",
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

    A mesh of several shells that overlap (a part exported as a set of convex blobs) is
    the union of its shells: manifold3d's booleans assume a surface that does not cross
    itself, and gave finger pieces standing up to 0.18 mm proud of such a part's imprint
    (pybullet_data's random_urdfs/123, 123 overlapping convex blobs).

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
    solid = check_manifold_status(solid, step)
    shells = solid.decompose()
    if len(shells) > 1 and all(shell.volume() > 0 for shell in shells):
        solid = check_manifold_status(
            manifold3d.Manifold.batch_boolean(shells, manifold3d.OpType.Add), step
        )
    return solid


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


def box_solid(low: Sequence[float], high: Sequence[float]) -> manifold3d.Manifold:
    """The axis-aligned box from corner ``low`` to corner ``high`` (m) as a solid."""
    low, high = np.asarray(low, float), np.asarray(high, float)
    return manifold3d.Manifold.cube(tuple(high - low)).translate(tuple(low))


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
#: 0.001 mm³): manifold3d's booleans leave round-off, not shape, below it. Pieces smaller
#: than this are slivers of round-off a cut left behind and are dropped.
CONVEX_VOLUME_TOLERANCE = 1e-12

#: A vertex lies off a plane when farther than this (m) from it: an edge is reflex when
#: the far vertex of one face lies this far outside the other's plane, and a plane cuts
#: a solid when vertices lie this far on both of its sides.
_PLANE_TOLERANCE = 1e-9

#: Twice a triangle's area (m²) below which its normal is not trusted (true degeneracy).
_DEGENERATE_AREA = 1e-18

#: Planes that agree within these (normal components; offset in m) are one plane.
_PLANE_DECIMALS = (9, 10)


def exact_convex_pieces(solid: manifold3d.Manifold, max_pieces: int) -> tuple[np.ndarray, ...]:
    """Convex pieces whose union is exactly ``solid``.

    A binary space partition along the solid's own face planes (docs/decisions.md,
    "Exact pieces of part-shaped fingers, whatever the part"). A piece is finished when
    its convex hull exceeds it by at most :data:`CONVEX_VOLUME_TOLERANCE`; until then it
    is cut along the plane of a face at a reflex edge (an edge where the material's
    inner angle exceeds 180°; :func:`_cut_plane` says what it does where there is none
    to judge). A cut along a face plane adds no surface the solid did not have, so the
    union of the pieces is the solid, and each cut straightens the reflex edge it starts
    from, so the partition ends. A void keeps its piece whole until a cut opens it
    (:func:`_components`). Which plane:
    one with no reflex vertex behind it (on the material's side) if there is one, since
    the half behind it is then convex, a finished piece (of a convex part's imprint,
    every cut is such a plane: one piece per facet); of those, the one with the most
    vertices behind it. Otherwise the one that splits the reflex vertices most evenly.
    Each cut is one manifold3d boolean and each choice a matrix product, so a body of a
    thousand faces takes well under a second. Deterministic: manifold3d's booleans are,
    and ties go to the first face.

    Parameters
    ----------
    solid : manifold3d.Manifold
        A valid solid, m.
    max_pieces : int
        The most pieces a solid may take: beyond it, a GeometryError says so.

    Returns
    -------
    tuple of (n, 3) float arrays
        The pieces' vertices, m (each piece is the convex hull of its vertices).

    Raises
    ------
    GeometryError
        The solid needs more than ``max_pieces`` pieces.
    """
    pieces: list[np.ndarray] = []
    # A solid fresh from its triangles alone: one that booleans made keeps their
    # bookkeeping (face ids, runs of original meshes) through every cut, and its cuts
    # take nearly a hundred times as long (docs/decisions.md, "Exact pieces of
    # part-shaped fingers").
    mesh = solid.to_mesh64()
    pending = _components(
        manifold3d.Manifold(
            manifold3d.Mesh64(
                vert_properties=np.array(mesh.vert_properties)[:, :3].astype(np.float64),
                tri_verts=np.array(mesh.tri_verts).astype(np.uint64),
            )
        )
    )
    while pending:
        piece = pending.pop()
        mesh = piece.to_mesh64()
        vertices = np.array(mesh.vert_properties[:, :3], dtype=float)
        if piece.hull().volume() - piece.volume() <= CONVEX_VOLUME_TOLERANCE:
            pieces.append(vertices)
            continue
        if len(pieces) + len(pending) + 2 > max_pieces:
            raise GeometryError(f"the solid needs more than {max_pieces} convex pieces")
        plane = _cut_plane(vertices, np.array(mesh.tri_verts, dtype=np.int64))
        for half in piece.split_by_plane(*plane):
            pending.extend(_components(half))
    return tuple(pieces)


def _components(solid: manifold3d.Manifold) -> list[manifold3d.Manifold]:
    """The solid's connected parts; the solid whole while it holds a void. manifold3d
    gives a void as a part of its own (of negative volume, or positive once a cut has
    left it alone in a half), so the parts' volumes then do not add up to the solid's;
    the void's faces are reflex, so the cuts open it and the halves come apart later.
    Parts of round-off size are dropped."""
    parts = solid.decompose()
    volumes = [part.volume() for part in parts]
    if len(parts) > 1 and (
        min(volumes) < -CONVEX_VOLUME_TOLERANCE
        or abs(sum(volumes) - solid.volume()) > CONVEX_VOLUME_TOLERANCE
    ):
        return [solid]
    return [part for part, volume in zip(parts, volumes) if volume > CONVEX_VOLUME_TOLERANCE]


def _cut_plane(vertices: np.ndarray, faces: np.ndarray) -> tuple[tuple, float]:
    """The face plane (normal, offset) to cut a non-convex piece along
    (:func:`exact_convex_pieces`).

    The candidates are the planes of the faces at reflex edges. An edge beside a
    degenerate triangle (no trustworthy normal) cannot be judged, so a piece whose only
    reflex edges sit beside one falls back to every face whose plane has material on
    both sides (a non-convex polyhedron always has one), scored by the vertices that
    lie outside some face's plane. Where no face plane cuts the piece by more than the
    tolerance (a piece of round-off size around a degenerate triangle), it is halved
    across its longest extent: any plane keeps the union exact, and the halves shrink
    until they are convex or small enough to drop."""
    normals, offsets, valid = _face_planes(vertices, faces)
    edges, reflex = _reflex_edges(vertices, faces, normals, offsets, valid)
    candidates = np.unique(edges[reflex][:, 2:].ravel())  # the faces at reflex edges
    concave = np.unique(edges[reflex][:, :2].ravel())  # and their vertices
    if not len(candidates):
        candidates = np.flatnonzero(valid)
        outside = vertices @ normals[candidates].T - offsets[candidates] > _PLANE_TOLERANCE
        concave = np.flatnonzero(outside.any(axis=1))
    keys = np.column_stack(
        [
            normals[candidates].round(_PLANE_DECIMALS[0]),
            offsets[candidates].round(_PLANE_DECIMALS[1]),
        ]
    )
    _, first = np.unique(keys, axis=0, return_index=True)
    candidates = candidates[np.sort(first)]
    heights = vertices @ normals[candidates].T - offsets[candidates]  # (vertex, plane)
    cuts = (heights > _PLANE_TOLERANCE).any(0) & (heights < -_PLANE_TOLERANCE).any(0)
    if not cuts.any():
        low, high = vertices.min(axis=0), vertices.max(axis=0)
        axis = int(np.argmax(high - low))
        return tuple(float(i == axis) for i in range(3)), float(0.5 * (low + high)[axis])
    behind = (heights[concave] < -_PLANE_TOLERANCE).sum(0)
    ahead = (heights[concave] > _PLANE_TOLERANCE).sum(0)
    # Smaller is better: a plane that leaves a convex half behind it first, the one with
    # the most material behind it ahead; then the most even split of the reflex vertices.
    score = np.where(
        behind == 0,
        -len(vertices) - (heights < -_PLANE_TOLERANCE).sum(0),
        -np.minimum(behind, ahead),
    )
    best = candidates[int(np.argmin(np.where(cuts, score, np.iinfo(np.int64).max)))]
    return tuple(float(c) for c in normals[best]), float(offsets[best])


def _face_planes(vertices: np.ndarray, faces: np.ndarray):
    """Each triangle's outward unit normal and offset, and whether it is trustworthy."""
    triangles = vertices[faces]
    normals = np.cross(triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0])
    lengths = np.linalg.norm(normals, axis=1)
    valid = lengths > _DEGENERATE_AREA
    normals[valid] /= lengths[valid, None]
    return normals, np.einsum("ij,ij->i", normals, triangles[:, 0]), valid


def _reflex_edges(vertices, faces, normals, offsets, valid):
    """The mesh's edges as rows (vertex a, vertex b, face 1, face 2) and which are reflex:
    the far vertex of one face lies outside the other's plane. manifold3d's meshes are
    closed 2-manifolds, so every edge has exactly two faces."""
    n = len(faces)
    ends = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    far = np.concatenate([faces[:, 2], faces[:, 0], faces[:, 1]])
    face = np.tile(np.arange(n), 3)
    ends = np.sort(ends, axis=1)
    order = np.lexsort((ends[:, 1], ends[:, 0]))
    ends, far, face = ends[order], far[order], face[order]
    if not np.array_equal(ends[0::2], ends[1::2]):
        raise GeometryError("a piece is not a closed 2-manifold: an edge without its twin")
    f1, f2 = face[0::2], face[1::2]
    out_1 = np.einsum("ij,ij->i", normals[f1], vertices[far[1::2]]) - offsets[f1]
    out_2 = np.einsum("ij,ij->i", normals[f2], vertices[far[0::2]]) - offsets[f2]
    reflex = valid[f1] & valid[f2] & ((out_1 > _PLANE_TOLERANCE) | (out_2 > _PLANE_TOLERANCE))
    return np.column_stack([ends[0::2], f1, f2]), reflex
