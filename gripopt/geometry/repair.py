"""Whether a mesh is a valid solid, and the repair that makes one of an open mesh.

:func:`check_volume` lists what keeps a mesh from being a solid (open, inconsistently
wound, inside out); every geometry step checks its result with it. :func:`repair_solid`
is the repair real CAD exports and scans need (duplicate vertices merged, holes filled,
normals turned outward, the convex hull as the last resort), shared by ``gripopt plan``
and the task's part loading, so that a part is repaired the same way wherever it is read
(docs/reliability.md); trimesh keeps its own in ``trimesh.repair``. This module imports
nothing of gripopt: the task's mesh loading (``task/meshes.py``) uses it
(docs/decisions.md).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

__all__ = [
    "check_volume",
    "repair_solid",
]


def check_volume(mesh: trimesh.Trimesh) -> list[str]:
    """List the reasons a mesh is not a valid solid.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Mesh to check.

    Returns
    -------
    problems : list of str
        Empty when the mesh is watertight, consistently wound and encloses a positive
        volume (outward normals); otherwise one human-readable entry per problem.
    """
    problems = []
    if len(mesh.faces) == 0:
        return ["mesh has no faces"]
    if not mesh.is_watertight:
        problems.append("mesh is not watertight")
    if not mesh.is_winding_consistent:
        problems.append("mesh winding is inconsistent")
    # The signed volume is only meaningful for a closed, consistently wound surface.
    if not problems and not mesh.volume > 0:
        problems.append(
            f"mesh volume is not positive ({mesh.volume:.3g} m^3): normals point inward"
        )
    return problems


#: Relative tolerance of the convex-hull repair: the hull replaces an open mesh only if
#: its volume is within this fraction of the mesh's (holes ignored) volume.
HULL_TOLERANCE = 0.2


class Repair(NamedTuple):
    """A mesh made a valid solid by :func:`repair_solid`, and what was done to it.

    Attributes
    ----------
    mesh : trimesh.Trimesh
        Watertight, consistently wound, positive volume (the input itself when it was).
    steps : tuple of str
        What was repaired, in order ("2 holes filled (48 open edges)", ...); empty when
        the input was a valid solid.
    volume_before : float, m^3
        The input's signed volume; of an open mesh, measured from the centroid of its
        holes' edges (exactly the volume with flat caps when it has one planar hole).
    """

    mesh: trimesh.Trimesh
    steps: tuple[str, ...]
    volume_before: float

    def describe(self) -> str:
        """``"2 holes filled (48 open edges); volume 227 cm³ (the open mesh: 225 cm³,
        +0.9 %)"``, or "" when nothing was repaired."""
        if not self.steps:
            return ""
        after = float(self.mesh.volume)
        # round first, then add 0.0: a round-off change shows as +0.0 %, not -0.0 %
        change = (
            f", {round(100 * (after / self.volume_before - 1), 1) + 0.0:+.1f} %"
            if self.volume_before > 0
            else ""
        )
        return (
            f"{'; '.join(self.steps)}; volume {after * 1e6:.4g} cm³ (before the repair: "
            f"{self.volume_before * 1e6:.4g} cm³{change})"
        )


def _fill_holes(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, int, int]:
    """Close every boundary loop with a fan to a new vertex at the loop's centroid;
    returns the mesh, the loops and the boundary edges closed.

    No loop ordering is needed: each boundary edge, reversed, makes one triangle with its
    loop's centre (trimesh's own ``fill_holes`` needs networkx, which gripopt does not
    depend on). Loops are the connected components of the boundary-edge graph.
    """
    boundary = mesh.edges[trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)]
    if len(boundary) == 0:
        return mesh, 0, 0
    n = len(mesh.vertices)
    graph = coo_matrix((np.ones(len(boundary)), (boundary[:, 0], boundary[:, 1])), (n, n))
    _, labels = connected_components(graph, directed=False)
    loop_vertices = np.unique(boundary)
    loops, vertex_loop = np.unique(labels[loop_vertices], return_inverse=True)
    centres = np.zeros((len(loops), 3))
    np.add.at(centres, vertex_loop, mesh.vertices[loop_vertices])
    centres /= np.bincount(vertex_loop, minlength=len(loops))[:, None]
    edge_loop = np.searchsorted(loops, labels[boundary[:, 0]])
    caps = np.column_stack([boundary[:, 1], boundary[:, 0], n + edge_loop])
    filled = trimesh.Trimesh(
        vertices=np.vstack([mesh.vertices, centres]),
        faces=np.vstack([mesh.faces, caps]),
        process=True,
    )
    return filled, len(loops), len(boundary)


def _flatness(mesh: trimesh.Trimesh) -> str | None:
    """Why a mesh cannot bound a volume at all (too few triangles, all in one plane)."""
    if len(mesh.faces) < 4:
        return f"has {len(mesh.faces)} triangle(s), and a closed solid needs at least 4"
    centred = mesh.vertices - mesh.vertices.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    if singular[2] <= 1e-9 * max(singular[0], 1e-300):
        return "is flat: all its vertices lie in one plane"
    return None


def repair_solid(mesh: trimesh.Trimesh, source: str) -> Repair:
    """A valid solid from ``mesh``, the way real CAD exports and scans need it.

    In order, as long as the mesh is not a valid solid (:func:`check_volume`): vertices
    merged on position (OBJ files split them by texture coordinate and normal) and
    duplicate or degenerate faces dropped; every hole closed by a fan to its boundary
    loop's centroid; inside-out normals turned outward; and, failing all that, the
    convex hull, when its volume is within :data:`HULL_TOLERANCE` of the mesh's.

    Parameters
    ----------
    mesh : trimesh.Trimesh
    source : str
        What the mesh is, for the messages (a file name).

    Returns
    -------
    Repair

    Raises
    ------
    ValueError
        When no step makes a solid; the message names ``source``, what is wrong (open
        edges, edges shared by more than two faces) and how to fix it.
    """
    flat = _flatness(mesh)
    if flat:
        raise ValueError(f"part mesh '{source}' {flat}; a part must be a solid")
    if not check_volume(mesh):
        return Repair(mesh, (), float(mesh.volume))
    steps = []
    mesh = mesh.copy()
    n_vertices, n_faces = len(mesh.vertices), len(mesh.faces)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    mesh.update_faces(mesh.unique_faces() & mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    if len(mesh.vertices) < n_vertices:
        steps.append(f"{n_vertices - len(mesh.vertices)} duplicate vertices merged")
    if len(mesh.faces) < n_faces:
        steps.append(f"{n_faces - len(mesh.faces)} duplicate or degenerate faces dropped")
    # An open surface's signed volume depends on the point it is measured from; from a
    # hole's plane the hole's flat cap adds nothing to it.
    boundary = mesh.edges[trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1)]
    centre = mesh.vertices[np.unique(boundary)].mean(axis=0) if len(boundary) else 0.0
    corners = mesh.vertices[mesh.faces] - centre
    # the divergence-theorem sum itself: trimesh's volume of an open mesh is another figure
    volume_before = (
        float(np.einsum("ij,ij->", corners[:, 0], np.cross(corners[:, 1], corners[:, 2]))) / 6.0
    )
    problems = check_volume(mesh)
    if problems and not mesh.is_watertight:
        mesh, n_loops, n_edges = _fill_holes(mesh)
        if n_loops:
            steps.append(f"{n_loops} hole{'s' * (n_loops > 1)} filled ({n_edges} open edges)")
    # fix_inversion only: trimesh's fix_winding needs networkx, which gripopt does not
    # depend on; a mesh wound inconsistently goes on to the convex-hull test below
    if mesh.is_winding_consistent and mesh.volume < 0:
        trimesh.repair.fix_inversion(mesh)
        steps.append("normals turned outward")
    if not check_volume(mesh):
        return Repair(mesh, tuple(steps), volume_before)
    hull = mesh.convex_hull
    volume = abs(float(mesh.volume))
    if abs(hull.volume - volume) <= HULL_TOLERANCE * hull.volume:
        steps.append(f"replaced by its convex hull (volume within {HULL_TOLERANCE:.0%})")
        return Repair(hull, tuple(steps), volume_before)
    problems = "; ".join(check_volume(mesh))
    counts = np.unique(mesh.edges_sorted, axis=0, return_counts=True)[1]
    raise ValueError(
        f"part mesh '{source}' is not a closed solid and could not be repaired ({problems}: "
        f"{np.count_nonzero(counts == 1)} open edges, {np.count_nonzero(counts > 2)} edges "
        f"shared by more than two faces); its convex hull ({hull.volume * 1e6:.3g} cm^3) "
        f"differs from its volume ({volume * 1e6:.3g} cm^3) by more than "
        f"{HULL_TOLERANCE:.0%}: export it as a watertight solid (in CAD: export the body as "
        "a solid, not its surfaces; for a scan: close its holes and remove the faces "
        "inside it, e.g. with MeshLab's Filters > Cleaning and Repairing)"
    )
