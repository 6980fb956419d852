"""The part as the simulator sees it: an exact primitive, its own convex shells, or CoACD
convex pieces.

The simulator's body frame of a part is its centre of mass with the principal axes of
inertia (pybullet reports a body's pose in that frame). :class:`PartModel` keeps the
transform from the part's mesh frame (the user's object frame) to that body frame, so
poses can be given and reported in the user's frame.

A mesh part whose every shell (connected component) is convex, as a collision model
exported as a set of convex blobs is, is simulated on those shells exactly. Other mesh
parts are decomposed with CoACD (docs/concepts.md: pybullet's VHACD fills slots and
cavities). Decompositions are cached on disk by the mesh's content hash in
``$GRIPOPT_CACHE`` (default ``~/.cache/gripopt``) as ``coacd/<sha256>.npz``; an entry
that cannot be read back is rebuilt, never trusted.
"""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from gripopt.common.errors import GripoptError

COACD_THRESHOLD = 0.03  # concavity; 0.05 (CoACD's default) merges shallow grooves of small parts

MAX_PART_PIECES = 100
"""CoACD merges a part's pieces down to this many: the simulator carries each piece as a
link of one body, and pybullet keeps at most 127 (measured: the bevel gear's 157 pieces
lost 30 of them without a warning). Asking for it in CoACD's one run gives the pieces an
unlimited run gives where they are fewer (measured on the trapezoid's variants), and
saves a second run where they are more."""

#: A shell counts as convex when its convex hull exceeds it by at most this volume, m³
#: (0.001 mm³, as for a finger body's exact pieces).
CONVEX_SHELL_TOLERANCE = 1e-12

#: The most convex shells a part is simulated on as they are: pybullet's 127 links of a
#: body beyond its base carry all but the first, and the support hull
#: (``gripopt.sim.bodies.build_object``). A part of more goes to CoACD.
MAX_SHELL_PIECES = 127


@dataclass(frozen=True)
class PrimitiveFit:
    """A primitive fitted to a mesh's axis-aligned bounding box."""

    kind: str  # "box" | "cylinder" | "sphere"
    dimensions: tuple[
        float, ...
    ]  # box (x, y, z) extents; cylinder (radius, height); sphere (radius,)
    centre: np.ndarray  # (3,) m, in the mesh frame
    rotation: np.ndarray  # (3, 3) columns = body axes in the mesh frame (cylinder axis = body z)
    volume: float  # m^3 of the primitive
    mesh_volume: float  # m^3 of the mesh


@dataclass(frozen=True, eq=False)
class PartModel:
    """Collision shape and mass properties of a part in its body frame (SI).

    ``mesh_from_body`` is the (4, 4) pose of the body frame in the mesh frame.
    """

    kind: str
    dimensions: tuple[float, ...]
    hulls: tuple[np.ndarray, ...]  # (n, 3) vertices each, body frame
    mass: float  # kg
    inertia: np.ndarray  # (3,) principal moments, kg m^2
    mesh_from_body: np.ndarray  # (4, 4)
    max_radius: float  # m, largest distance of the surface from the centre of mass


def primitive_fit(vertices: np.ndarray, faces: np.ndarray, kind: str) -> PrimitiveFit:
    """Fit ``kind`` to the mesh's bounding box; a cylinder's axis is the odd extent out.

    Parameters
    ----------
    vertices : (n, 3) float, m
    faces : (m, 3) int
    kind : {"box", "cylinder", "sphere"}
    """
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    lower, upper = mesh.bounds
    extents = upper - lower
    centre = 0.5 * (lower + upper)
    rotation = np.eye(3)
    if kind == "box":
        dimensions = tuple(float(e) for e in extents)
        volume = float(np.prod(extents))
    elif kind == "sphere":
        radius = float(extents.max()) / 2
        dimensions = (radius,)
        volume = 4 / 3 * np.pi * radius**3
    elif kind == "cylinder":
        # The axis is the extent least like the other two.
        spread = [abs(extents[(i + 1) % 3] - extents[(i + 2) % 3]) for i in range(3)]
        axis = int(np.argmin(spread))
        others = [(axis + 1) % 3, (axis + 2) % 3]
        radius = float(extents[others].mean()) / 2
        height = float(extents[axis])
        # Body z = the cylinder axis; a right-handed cyclic permutation of the mesh axes.
        rotation = np.eye(3)[:, [others[0], others[1], axis]]
        dimensions = (radius, height)
        volume = np.pi * radius**2 * height
    else:
        raise ValueError(f"unknown primitive {kind!r}; accepted: box, cylinder, sphere")
    return PrimitiveFit(kind, dimensions, centre, rotation, float(volume), float(mesh.volume))


def part_model(vertices: np.ndarray, faces: np.ndarray, mass: float, primitive: str) -> PartModel:
    """Build the simulator's model of a part.

    Parameters
    ----------
    vertices : (n, 3) float, m, mesh frame
    faces : (m, 3) int
    mass : float, kg
    primitive : {"none", "box", "cylinder", "sphere"}
        "none": the mesh's own shells when every one is convex, else CoACD's pieces (cached).
    """
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if primitive != "none":
        fit = primitive_fit(vertices, faces, primitive)
        mesh_from_body = np.eye(4)
        mesh_from_body[:3, :3] = fit.rotation
        mesh_from_body[:3, 3] = fit.centre
        inertia = _primitive_inertia(fit.kind, fit.dimensions, mass)
        max_radius = _primitive_max_radius(fit.kind, fit.dimensions)
        return PartModel(fit.kind, fit.dimensions, (), mass, inertia, mesh_from_body, max_radius)

    # Principal frame of the solid (uniform density) at its centre of mass.
    density_mesh = mesh.copy()
    density_mesh.density = mass / mesh.volume
    moments, axes = np.linalg.eigh(density_mesh.moment_inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 2] *= -1
    mesh_from_body = np.eye(4)
    mesh_from_body[:3, :3] = axes
    mesh_from_body[:3, 3] = density_mesh.center_mass
    pieces = _convex_shells(vertices, faces)
    if pieces is None or len(pieces) > MAX_SHELL_PIECES:
        pieces = convex_pieces(vertices, faces, max_pieces=MAX_PART_PIECES)
    body_from_mesh = np.linalg.inv(mesh_from_body)
    hulls = tuple(p @ body_from_mesh[:3, :3].T + body_from_mesh[:3, 3] for p in pieces)
    centred = vertices - density_mesh.center_mass
    max_radius = float(np.linalg.norm(centred, axis=1).max())
    return PartModel(
        "hulls", (), hulls, mass, np.maximum(moments, 1e-12), mesh_from_body, max_radius
    )


def _convex_shells(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """The vertices of each shell of the mesh if every shell is a closed convex solid,
    else None. Shells may overlap: the union is the part either way."""
    merged = trimesh.Trimesh(vertices, faces)  # merged vertices: shells by connectivity
    shells = merged.split(only_watertight=False, repair=False, engine="scipy")
    for shell in shells:
        if not shell.is_watertight or shell.volume <= 0:
            return None
        if shell.convex_hull.volume - shell.volume > CONVEX_SHELL_TOLERANCE:
            return None
    return tuple(np.array(shell.vertices, dtype=float) for shell in shells)


def _primitive_inertia(kind: str, dimensions: tuple[float, ...], mass: float) -> np.ndarray:
    if kind == "box":
        x, y, z = dimensions
        return mass / 12 * np.array([y * y + z * z, x * x + z * z, x * x + y * y])
    if kind == "cylinder":
        r, h = dimensions
        across = mass * (3 * r * r + h * h) / 12
        return np.array([across, across, mass * r * r / 2])
    (r,) = dimensions
    return np.full(3, 2 / 5 * mass * r * r)


def _primitive_max_radius(kind: str, dimensions: tuple[float, ...]) -> float:
    if kind == "box":
        return float(np.linalg.norm(dimensions) / 2)
    if kind == "cylinder":
        r, h = dimensions
        return float(np.hypot(r, h / 2))
    return float(dimensions[0])


def cache_dir() -> Path:
    """Where decompositions are cached (``$GRIPOPT_CACHE`` or ``~/.cache/gripopt``)."""
    return Path(os.environ.get("GRIPOPT_CACHE", Path.home() / ".cache" / "gripopt"))


def mesh_hash(vertices: np.ndarray, faces: np.ndarray, max_pieces: int = -1) -> str:
    """Content hash of a mesh (exact bytes of float64 vertices and int64 faces) and of the
    decomposition settings."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(vertices, dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(faces, dtype=np.int64).tobytes())
    digest.update(f"coacd threshold={COACD_THRESHOLD}".encode())
    if max_pieces > 0:
        digest.update(f" max_convex_hull={max_pieces}".encode())
    return digest.hexdigest()


class DecompositionError(GripoptError, RuntimeError):
    """CoACD could not decompose a mesh: its process died (it aborts on some meshes) or
    failed. For a finger body the design scores 0 with the reason; for the part itself
    the command stops with it."""


#: The decomposition the child process runs (``module:function``, called with vertices,
#: faces, max_pieces and the threshold); tests put a stand-in here that aborts.
DECOMPOSITION = "gripopt.geometry.decomposition:run_coacd"


def convex_pieces(
    vertices: np.ndarray, faces: np.ndarray, max_pieces: int = -1
) -> tuple[np.ndarray, ...]:
    """CoACD convex pieces of a mesh (mesh frame), cached on disk by content hash.

    ``max_pieces`` > 0 lets CoACD merge pieces down to that many (-1: no limit). CoACD
    runs in a child process (`gripopt.geometry.decomposition`): on some meshes it aborts
    its process, and that must end this decomposition, not the run. A child that dies
    or fails raises :class:`DecompositionError` with the reason.
    """
    key = mesh_hash(vertices, faces, max_pieces)
    path = cache_dir() / "coacd" / f"{key}.npz"
    cached = _read_pieces(path)
    if cached is not None:
        return cached
    pieces = _decompose_in_child(vertices, faces, max_pieces)
    _write_pieces(path, pieces)
    return pieces


def _decompose_in_child(
    vertices: np.ndarray, faces: np.ndarray, max_pieces: int
) -> tuple[np.ndarray, ...]:
    """:data:`DECOMPOSITION` of the mesh in a child Python process, through files."""
    with tempfile.TemporaryDirectory(prefix="gripopt-coacd-") as scratch:
        source, target = Path(scratch) / "mesh.npz", Path(scratch) / "pieces.npz"
        np.savez(
            source,
            vertices=np.asarray(vertices, np.float64),
            faces=np.asarray(faces, np.int64),
            max_pieces=max_pieces,
            threshold=COACD_THRESHOLD,
        )
        # The child imports what this process can (the same sys.path).
        environment = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
        child = subprocess.run(
            [
                sys.executable,
                "-m",
                "gripopt.geometry.decomposition",
                DECOMPOSITION,
                str(source),
                str(target),
            ],
            capture_output=True,
            text=True,
            env=environment,
            check=False,
        )
        pieces = _read_pieces(target) if child.returncode == 0 else None
    if pieces is None:
        raise DecompositionError(f"CoACD {_how_it_ended(child)} on a mesh of {len(faces)} faces")
    return pieces


def _how_it_ended(child: subprocess.CompletedProcess) -> str:
    """A child's end as a clause: the signal that killed it, or its exit and last line."""
    last = (child.stderr or "").strip().splitlines()[-1:]
    said = f": {last[0]}" if last else ""
    if child.returncode < 0:
        return f"aborted (its process died of {signal.Signals(-child.returncode).name}){said}"
    if child.returncode > 0:
        return f"failed (exit code {child.returncode}){said}"
    return "returned no pieces"


def _read_pieces(path: Path) -> tuple[np.ndarray, ...] | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            count = int(data["count"])
            pieces = tuple(np.asarray(data[f"piece{i}"], float) for i in range(count))
    except (OSError, KeyError, ValueError, EOFError):
        return None  # missing or corrupt: rebuild
    if not pieces or any(p.ndim != 2 or p.shape[1] != 3 or len(p) < 4 for p in pieces):
        return None
    return pieces


def _write_pieces(path: Path, pieces: tuple[np.ndarray, ...]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {f"piece{i}": p for i, p in enumerate(pieces)}
    with tempfile.NamedTemporaryFile(dir=path.parent, suffix=".npz", delete=False) as handle:
        np.savez(handle, count=len(pieces), **arrays)
    os.replace(handle.name, path)
