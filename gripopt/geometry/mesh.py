"""Mesh helpers shared by the geometry code: I/O, solid checks, manifold3d conversions.

Everything here works in metres. trimesh is the mesh type handed around; manifold3d is
used for booleans and as the arbiter of "is this an oriented 2-manifold".
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path
from typing import NamedTuple

import manifold3d
import numpy as np
import trimesh
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial.transform import Rotation

from gripopt.common.errors import GripoptError
from gripopt.common.files import (
    MAX_MESH_BYTES,
    input_file_problem,
    read_text_file,
    write_bytes_atomic,
)

__all__ = [
    "GeometryError",
    "check_manifold_status",
    "check_volume",
    "exact_convex_pieces",
    "from_manifold",
    "load_mesh",
    "repair_solid",
    "urdf_geometry",
    "to_manifold",
    "write_stl_atomic",
]


class GeometryError(GripoptError, RuntimeError):
    """A geometry step gave no valid solid: a manifold3d boolean or construction that
    failed, left a ceiling in an undercut-free sweep, or left nothing printable. It
    belongs to the design being built (another design may build fine), not to the code.
    """


#: Plausible extent of a part or finger after scaling, m (docs/concepts.md): outside it the
#: units were most likely mixed up (an STL in mm read as m, or the reverse).
PLAUSIBLE_EXTENT = (1e-3, 1.0)


def load_mesh(
    path: str | os.PathLike,
    scale: float = 1.0,
    *,
    extent_range: tuple[float, float] | None = PLAUSIBLE_EXTENT,
) -> trimesh.Trimesh:
    """Load an STL, OBJ or PLY file as one triangle mesh in metres.

    Parameters
    ----------
    path : str or path-like
        Mesh file; the format is taken from the suffix.
    scale : float
        Factor from file units to metres (``0.001`` for a file in mm).
    extent_range : (float, float) or None, m
        Accepted range of the largest bounding-box side after scaling; ``None`` skips
        the check.

    Returns
    -------
    mesh : trimesh.Trimesh
        All geometry of the file concatenated into a single mesh (scenes are flattened
        with their transforms), scaled to metres.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the path is not a regular file (a directory, a FIFO) or larger than
        ``MAX_MESH_BYTES``, the file cannot be read or holds no triangles, ``scale``
        is not positive, or the extent is outside ``extent_range`` (the message names
        the likely unit mix-up).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file '{path}' does not exist")
    problem = input_file_problem(path, MAX_MESH_BYTES)
    if problem:
        raise ValueError(f"mesh file '{path}' {problem}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"The 'scale' parameter of load_mesh must be > 0. Got {scale!r} instead.")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh's readers raise many types for a damaged file
        raise ValueError(f"cannot read mesh file '{path}': {error}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"mesh file '{path}' contains no triangles")
    mesh = mesh.copy()
    mesh.apply_scale(scale)
    if extent_range is not None:
        extent = float(np.max(mesh.extents))
        low, high = extent_range
        if not low <= extent <= high:
            raise ValueError(
                f"mesh '{path}' is {extent:.3g} m across after scaling by {scale:g}, outside "
                f"{low:g} … {high:g} m: {unit_mixup_hint(extent, scale)}"
            )
    return mesh


def _urdf_numbers(element, attribute: str, count: int, path: Path, default=None) -> list:
    """``count`` numbers from an attribute of a URDF element, or a ValueError naming it."""
    text = element.get(attribute, default)
    try:
        values = [float(v) for v in text.split()]
    except (AttributeError, ValueError):
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        shown = "missing" if text is None else repr(text[:60])
        raise ValueError(
            f"URDF '{path}': <{element.tag} {attribute}=...> must be {count} number(s) (m, "
            f"rad); it is {shown}"
        )
    return values


def _read_urdf(path: Path) -> ElementTree.Element:
    """Parse a URDF, refusing what an XML parser should not be trusted with."""
    text = read_text_file(path, "URDF")
    # A URDF has no use for a DTD; refusing it rules out entity expansion ("billion
    # laughs") and external entities whatever the XML library does with them.
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise ValueError(
            f"URDF '{path}' declares a DTD or entities (<!DOCTYPE, <!ENTITY), which gripopt "
            "does not read; remove them"
        )
    try:
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ValueError(f"URDF '{path}' is not well-formed XML: {error}") from None


def urdf_geometry(path: str | os.PathLike) -> tuple[trimesh.Trimesh, str]:
    """The part a URDF describes: its first collision geometry (its first visual one if it
    has none) in the link frame, m, and where it came from (the mesh file, or the URDF and
    the primitive).

    A ``<mesh>`` is resolved relative to the URDF (``package://`` stripped) with its
    ``scale``; a ``<box>``, ``<cylinder>`` or ``<sphere>`` is meshed; the element's
    ``<origin>`` is applied.

    Raises
    ------
    ValueError
        A URDF that cannot be read, or whose geometry is missing or unreadable; the
        message names the file.
    """
    path = Path(path)
    root = _read_urdf(path)
    for tag in ("collision", "visual"):
        for element in root.iter(tag):
            geometry = element.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            shape = geometry[0]
            origin = element.find("origin")
            pose = np.eye(4)
            if origin is not None:
                pose[:3, :3] = Rotation.from_euler(
                    "xyz", _urdf_numbers(origin, "rpy", 3, path, "0 0 0")
                ).as_matrix()
                pose[:3, 3] = _urdf_numbers(origin, "xyz", 3, path, "0 0 0")
            if shape.tag == "mesh":
                filename = shape.get("filename", "")
                filename = filename.split("://", 1)[-1] if "://" in filename else filename
                if not filename.strip():
                    raise ValueError(f"URDF '{path}': <mesh> has no filename")
                mesh_path = (path.parent / filename).resolve()
                problem = input_file_problem(mesh_path, MAX_MESH_BYTES)
                if problem:
                    raise ValueError(f"URDF '{path}': mesh file '{mesh_path}' {problem}")
                # one number scales uniformly, three per axis
                count = 1 if len(shape.get("scale", "1 1 1").split()) == 1 else 3
                scale = np.array(_urdf_numbers(shape, "scale", count, path, "1 1 1"))
                mesh = load_mesh(mesh_path, 1.0, extent_range=None)
                mesh.apply_transform(np.diag([*np.broadcast_to(scale, 3), 1.0]))
                source = str(mesh_path)
            elif shape.tag == "box":
                mesh = trimesh.creation.box(_urdf_numbers(shape, "size", 3, path))
                source = f"{path} <box>"
            elif shape.tag == "cylinder":
                (radius,) = _urdf_numbers(shape, "radius", 1, path)
                (length,) = _urdf_numbers(shape, "length", 1, path)
                mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=64)
                source = f"{path} <cylinder>"
            elif shape.tag == "sphere":
                (radius,) = _urdf_numbers(shape, "radius", 1, path)
                mesh = trimesh.creation.icosphere(4, radius=radius)
                source = f"{path} <sphere>"
            else:
                continue
            mesh.apply_transform(pose)
            return mesh, source
    raise ValueError(f"URDF '{path}' has no collision or visual geometry gripopt can read")


def unit_mixup_hint(extent: float, scale: float) -> str:
    """The likely unit mix-up of a mesh ``extent`` m across after scaling by ``scale``.

    One hint for task files and ``gripopt plan``: a file in metres read as millimetres
    comes out 1000 times too small, a file in millimetres read as metres 1000 times too
    large.
    """
    if extent < 1.0e-3:
        if scale == 1e-3:
            return "is the file in m but declared as mm? (units: m)"
        return "is the part really smaller than 1 mm?"
    if scale == 1.0:
        return "is the file in mm but declared (or taken by default) as m? (units: mm)"
    return "is the part really larger than 1 m?"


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
        change = f", {round(100 * (after / self.volume_before - 1), 1) + 0.0:+.1f} %" \
            if self.volume_before > 0 else ""
        return (f"{'; '.join(self.steps)}; volume {after * 1e6:.4g} cm³ (before the repair: "
                f"{self.volume_before * 1e6:.4g} cm³{change})")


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
    volume_before = float(np.einsum("ij,ij->", corners[:, 0],
                                    np.cross(corners[:, 1], corners[:, 2]))) / 6.0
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


#: STL files carry no unit; the numbers written per metre for each unit gripopt writes.
#: Slicers (PrusaSlicer, Cura, Bambu Studio) read STL numbers as millimetres.
STL_UNITS = {"mm": 1e3, "m": 1.0}


def write_stl_atomic(mesh: trimesh.Trimesh, path: str | os.PathLike, units: str = "m") -> Path:
    """Write a binary STL so that readers never see a half-written file.

    The mesh goes to a temporary file in the target directory, which then replaces
    ``path`` with ``os.replace`` (atomic on one file system).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Mesh in metres.
    path : str or path-like
        Target file; missing directories are created.
    units : {"mm", "m"}
        The unit of the numbers in the file (STL stores none): "mm" for printing.

    Returns
    -------
    path : pathlib.Path
    """
    if units not in STL_UNITS:
        raise ValueError(f"units must be one of {', '.join(STL_UNITS)}; got {units!r}")
    if STL_UNITS[units] != 1.0:
        mesh = mesh.copy()
        mesh.apply_scale(STL_UNITS[units])
    return write_bytes_atomic(path, trimesh.exchange.stl.export_stl(mesh))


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
