"""The files of a design's fingers: the printable meshes with the mount's holes cut in,
the print sheet of their printability checks, and the URDF of the gripper carrying them.

What ``gripopt optimize``, ``export`` and ``sms`` write for the printer and the viewer,
from the geometry :mod:`gripopt.evaluation.fingers` builds.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import trimesh

from gripopt.evaluation.fingers import Fingers, mount_holes
from gripopt.geometry.finger import FingerGeometry
from gripopt.geometry.mount import Hole, mounted_mesh
from gripopt.geometry.urdf import gripper_urdf
from gripopt.part_shaped.sides import ConformalFingers
from gripopt.task import Design, Gripper, Task


def finger_meshes(geometry: Fingers, holes: Sequence[Hole] = ()) -> dict[str, trimesh.Trimesh]:
    """The printable meshes by file name (``left.stl`` ... or ``left_base.stl`` ...), the
    mount's ``holes`` cut into the rigid fingers (each in its own left-finger frame)."""
    if isinstance(geometry, ConformalFingers):
        bases = [mounted_mesh(base, holes) for base in (geometry.left_base, geometry.right_base)]
        if geometry.left_insert is None:
            return {"left.stl": bases[0], "right.stl": bases[1]}
        return {
            "left_base.stl": bases[0],
            "right_base.stl": bases[1],
            "left_insert.stl": geometry.left_insert,
            "right_insert.stl": geometry.right_insert,
        }
    left = mounted_mesh(geometry.left, holes)
    # The right finger is the left one turned 180° about z, its mount with it.
    right = trimesh.Trimesh(left.vertices * [-1.0, -1.0, 1.0], left.faces.copy(), process=False)
    return {"left.stl": left, "right.stl": right}


def gripper_urdf_for(
    design: Design,
    gripper: Gripper,
    geometry: Fingers,
    left: str,
    right: str,
    mesh_scale: float = 1.0,
) -> str:
    """URDF of the task's gripper carrying these fingers (STL names relative to it;
    ``mesh_scale`` metres per STL unit)."""
    density = 1000.0  # kg/m^3, a printed polymer; only for the viewer's inertials
    return gripper_urdf(
        left,
        right,
        mesh_scale=mesh_scale,
        opening=gripper.stroke / 2,
        finger_mass=density * geometry.volume,
        finger_size=(gripper.finger_thickness, design.B, gripper.finger_length),
        tcp_offset=gripper.tcp_offset,
        max_force=gripper.max_force,
        max_velocity=gripper.closing_speed,
    )


#: The file beside the finger STLs that says how to print each (``print_sheet.yaml``).
PRINT_SHEET = "print_sheet.yaml"


@dataclass(frozen=True)
class WrittenFingers:
    """What :func:`write_fingers` wrote: the file names (meshes, the print sheet, the
    URDF), each mesh's printability checks and the mounted meshes themselves (m, each
    finger in its left-finger frame; for the report's pictures), by file name."""

    names: tuple[str, ...]
    checks: dict  # str -> PrintCheck
    meshes: dict = dataclasses.field(default_factory=dict)  # str -> trimesh.Trimesh

    def lines(self, min_wall: float) -> tuple[str, ...]:
        """For a summary: one line per STL, then a ``warning:`` line per printability
        problem, naming its file."""
        return (
            *(f"print: {check.summary(name)}" for name, check in self.checks.items()),
            *(
                f"warning: {name}: {problem}"
                for name, check in self.checks.items()
                for problem in check.problems(min_wall)
            ),
        )


def print_sheet_lines(directory, min_wall: float) -> tuple[str, ...]:
    """The printability lines of the fingers written into ``directory`` (from its
    :data:`PRINT_SHEET`): one per STL, then a ``warning:`` line per problem; empty when
    there is no sheet."""
    from pathlib import Path

    import yaml

    from gripopt.geometry.printability import PrintCheck

    path = Path(directory) / PRINT_SHEET
    if not path.exists():
        return ()
    files = yaml.safe_load(path.read_text(encoding="utf-8"))["files"]
    names = [field.name for field in dataclasses.fields(PrintCheck)]
    checks = {
        name: PrintCheck(
            **{
                key: tuple(value) if isinstance(value, list) else value
                for key, value in entry.items()
                if key in names
            }
        )
        for name, entry in files.items()
    }
    return WrittenFingers((), checks).lines(min_wall)


def write_fingers(
    geometry: Fingers,
    design: Design,
    task: Task,
    directory,
    urdf_directory=None,
    units: str = "mm",
) -> WrittenFingers:
    """Write the printable finger meshes, their print sheet and ``gripper.urdf``.

    The meshes carry the task's mount (``gripper.mount``). The STLs go into
    ``directory`` in ``units`` ("mm", what slicers read, or "m"); beside them
    :data:`PRINT_SHEET` gives, for each, the printability checks
    (:func:`~gripopt.geometry.printability.check_printability`: watertight, the thinnest
    wall, the recommended orientation and its overhangs, volume and mass in the finger
    material). The URDF goes into ``urdf_directory`` (default ``directory``), stays in
    SI and scales the meshes it names (relative to itself); it carries the rigid parts
    (an insert is printed separately).
    """
    import os
    from pathlib import Path

    from gripopt.common.files import write_text_atomic
    from gripopt.geometry.exchange import STL_UNITS, write_stl_atomic
    from gripopt.geometry.mesh import printable_mesh
    from gripopt.geometry.printability import check_printability
    from gripopt.task import to_yaml

    gripper = task.gripper
    directory = Path(directory)
    urdf_directory = directory if urdf_directory is None else Path(urdf_directory)
    meshes = finger_meshes(geometry, mount_holes(gripper))
    checks = {}
    for name, mesh in meshes.items():
        # Parametric fingers are exact and clean; part-shaped ones need the STL clean-up.
        is_clean = isinstance(geometry, FingerGeometry)
        written = mesh if is_clean else printable_mesh(mesh)
        write_stl_atomic(written, directory / name, units)
        checks[name] = check_printability(written, task.finger.material.density)
    sheet = {
        "units": "SI (m, m^2, m^3, kg); orientation: the finger-frame face that lies on the bed",
        "material_density": task.finger.material.density,
        "min_wall": gripper.min_wall,
        "files": {
            name: {**check.as_dict(), "problems": check.problems(gripper.min_wall)}
            for name, check in checks.items()
        },
    }
    write_text_atomic(directory / PRINT_SHEET, to_yaml(sheet))
    left, right = list(meshes)[:2]
    relative = os.path.relpath(directory, urdf_directory)
    urdf = gripper_urdf_for(
        design,
        gripper,
        geometry,
        os.path.join(relative, left),
        os.path.join(relative, right),
        mesh_scale=1.0 / STL_UNITS[units],
    )
    write_text_atomic(urdf_directory / "gripper.urdf", urdf)
    return WrittenFingers((*meshes, PRINT_SHEET, "gripper.urdf"), checks, meshes)
