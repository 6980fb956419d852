"""The part's meshes as a task names them: loaded, repaired when open, checked for a unit
mix-up, and the fitted primitive checked against the mesh.

The one module of :mod:`gripopt.task` that reaches into :mod:`gripopt.geometry`
(docs/decisions.md): a task with a missing, open or wrongly scaled mesh must be refused
at loading, and the mesh reading (:mod:`gripopt.geometry.exchange`), the repair
(:mod:`gripopt.geometry.repair`, the one ``gripopt plan`` applies) and the primitive fit
(:mod:`gripopt.geometry.part`) belong in one place. Those modules import nothing above
:mod:`gripopt.common`; they are imported inside the functions, so that a YAML error is
reported without loading trimesh.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gripopt.common.files import MAX_MESH_BYTES, input_file_problem
from gripopt.common.units import format_si
from gripopt.task.errors import TaskError


@dataclass(frozen=True, eq=False)
class MeshData:
    """A closed triangle mesh, already scaled to metres."""

    path: Path
    vertices: np.ndarray  # (n, 3) float, m
    faces: np.ndarray  # (m, 3) int
    repair: str = ""  # what was repaired to make the file a closed volume ("" if nothing)


def load_part_mesh(mesh_path: Path, units: str, where: str, path: Path) -> MeshData:
    # Imported here so that `load_task` of a bad YAML file stays fast and trimesh is
    # only needed once a mesh is named.
    from gripopt.geometry.exchange import load_mesh, urdf_geometry
    from gripopt.geometry.repair import check_volume, repair_solid

    problem = input_file_problem(mesh_path, MAX_MESH_BYTES)
    if problem:
        raise TaskError(f"{path}: {where}: mesh file {str(mesh_path)!r} {problem}")
    scale = 1e-3 if units == "mm" else 1.0
    if mesh_path.suffix.lower() == ".urdf":
        # A URDF is in metres; its mesh's scale says how its mesh file is. The same
        # reading as `gripopt plan`'s: the first collision geometry, in the link frame.
        if units != "m":
            raise TaskError(
                f"{path}: {where}: {str(mesh_path)!r} is a URDF, which is in metres (its "
                f"<mesh scale> says how the mesh file is); set object.units: m"
            )
        try:
            mesh, _ = urdf_geometry(mesh_path)
        except ValueError as error:
            raise TaskError(f"{path}: {where}: {error}") from None
    else:
        try:
            mesh = load_mesh(mesh_path, scale, extent_range=None)  # checked below, naming the unit
        except Exception as error:  # any reader failure is a user error here
            raise TaskError(
                f"{path}: {where}: cannot read mesh {str(mesh_path)!r} ({error})"
            ) from None
    problems = check_volume(mesh)
    repair = ""
    if problems:
        # Real CAD exports and scans are often open: the repair `gripopt plan` does,
        # said as a note (Task.notes) with the change of volume it made.
        try:
            repaired = repair_solid(mesh, str(mesh_path))
        except ValueError as error:
            raise TaskError(f"{path}: {where}: {error}") from None
        mesh = repaired.mesh
        repair = (
            f"{where}: mesh {str(mesh_path)!r} was not a closed volume ("
            f"{'; '.join(problems)}); repaired: {repaired.describe()}"
        )
    extent = float(np.max(mesh.extents))
    if not 1e-3 <= extent <= 1.0:
        from gripopt.geometry.exchange import unit_mixup_hint

        raise TaskError(
            f"{path}: {where}: mesh {str(mesh_path)!r} is {format_si(extent, 'length')} across "
            f"with object.units = {units!r}, outside 1 mm – 1 m; "
            + unit_mixup_hint(extent, scale).replace("(units:", "(object.units:")
        )
    return MeshData(
        path=mesh_path,
        vertices=np.asarray(mesh.vertices, float),
        faces=np.asarray(mesh.faces),
        repair=repair,
    )


def check_primitive(part: MeshData, primitive: str, path: Path) -> None:
    """The fitted primitive must describe the mesh (volume within 3 %)."""
    from gripopt.geometry.part import primitive_fit

    fit = primitive_fit(part.vertices, part.faces, primitive)
    if abs(fit.volume - fit.mesh_volume) > 0.03 * fit.mesh_volume:
        raise TaskError(
            f"{path}: object.primitive = {primitive!r} does not fit the mesh: the fitted "
            f"{primitive} has {format_si(fit.volume, 'volume')}, the mesh "
            f"{format_si(fit.mesh_volume, 'volume')}; use 'none' to simulate the mesh itself"
        )
