"""URDF text of a two-finger parallel gripper carrying gripopt finger meshes.

The base link's frame is the TCP frame (docs/concepts.md). Each finger link's frame coincides
with the TCP frame when its joint is at 0 (gripper closed), so the finger STLs — already
in their own finger frames, in metres — are used as they are. Joint value q is how far a
finger has opened: the left finger moves to -x, the right one to +x, each over
[0, opening]. The right joint mimics the left with multiplier 1 (pybullet ignores
<mimic>; the simulator couples the joints with a gear constraint, docs/concepts.md).
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

__all__ = ["box_inertia", "gripper_urdf"]


def box_inertia(mass: float, size: tuple[float, float, float]) -> np.ndarray:
    """Inertia tensor of a solid box about its centre.

    Parameters
    ----------
    mass : float, kg
    size : (3,) float, m
        Side lengths along x, y, z.

    Returns
    -------
    inertia : (3, 3) float, kg m^2
    """
    sx, sy, sz = size
    return np.diag([sy**2 + sz**2, sx**2 + sz**2, sx**2 + sy**2]) * (mass / 12.0)


def _vector(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in values)


def _inertial(mass: float, center_of_mass, inertia: np.ndarray) -> str:
    i = np.asarray(inertia, dtype=float)
    return (
        "    <inertial>\n"
        f'      <origin xyz="{_vector(center_of_mass)}" rpy="0 0 0"/>\n'
        f'      <mass value="{mass:.9g}"/>\n'
        f'      <inertia ixx="{i[0, 0]:.9g}" ixy="{i[0, 1]:.9g}" ixz="{i[0, 2]:.9g}" '
        f'iyy="{i[1, 1]:.9g}" iyz="{i[1, 2]:.9g}" izz="{i[2, 2]:.9g}"/>\n'
        "    </inertial>\n"
    )


def _mesh_link(
    name: str, stl_name: str, mass: float, center_of_mass, inertia, mesh_scale: float
) -> str:
    scale = f"{mesh_scale:.9g}"
    geometry = (
        f"<geometry><mesh filename={quoteattr(stl_name)} "
        f'scale="{scale} {scale} {scale}"/></geometry>'
    )
    return (
        f'  <link name="{name}">\n'
        + _inertial(mass, center_of_mass, inertia)
        + f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/>{geometry}</visual>\n'
        f'    <collision><origin xyz="0 0 0" rpy="0 0 0"/>{geometry}</collision>\n'
        "  </link>\n"
    )


def _positive(name: str, value: float) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(
            f"The '{name}' parameter of gripper_urdf must be a float in the range (0, inf). "
            f"Got {value!r} instead."
        )
    return value


def gripper_urdf(
    left_stl_name: str,
    right_stl_name: str,
    *,
    opening: float,
    finger_mass: float = 0.05,
    finger_center_of_mass: tuple[float, float, float] | None = None,
    finger_inertia: np.ndarray | None = None,
    finger_size: tuple[float, float, float] = (0.02, 0.025, 0.1),
    tcp_offset: float = 0.075,
    palm_mass: float = 0.5,
    palm_thickness: float = 0.02,
    max_force: float = 50.0,
    max_velocity: float = 0.1,
    name: str = "gripopt_gripper",
    mesh_scale: float = 1.0,
) -> str:
    """URDF of a parallel gripper: a palm and two prismatic fingers along x.

    Parameters
    ----------
    left_stl_name, right_stl_name : str
        Mesh file names of the left and right finger (in their finger frames, m),
        relative to the URDF file's directory or absolute.
    opening : float, m
        Travel of each finger from closed (0) to fully open; the gap between the inner
        faces at full opening is ``2 * opening``.
    finger_mass : float, kg
        Mass of one finger.
    finger_center_of_mass : (3,) float, m, optional
        Centre of mass of the left finger in its frame; the right one is rotated by 180°
        about z. Default: the centre of the ``finger_size`` box.
    finger_inertia : (3, 3) float, kg m^2, optional
        Inertia of the left finger about its centre of mass, in its frame. Default: the
        solid ``finger_size`` box of ``finger_mass``.
    finger_size : (3,) float, m
        Finger thickness H, width B and length L (along x, y, z): sizes the palm and
        the default inertial.
    tcp_offset : float, m
        Distance from the finger base to the TCP.
    palm_mass : float, kg
        Mass of the palm (base link).
    palm_thickness : float, m
        Palm size along z; the palm is a box behind the finger bases
        (``z < -tcp_offset``) spanning both fingers at full opening.
    max_force : float, N
        Joint effort limit.
    max_velocity : float, m/s
        Joint velocity limit.
    name : str
        Robot name.
    mesh_scale : float
        Metres per unit of the STL files (0.001 for meshes written in mm): the URDF
        itself stays in SI.

    Returns
    -------
    urdf : str
        The URDF document.
    """
    opening = _positive("opening", opening)
    finger_mass = _positive("finger_mass", finger_mass)
    palm_mass = _positive("palm_mass", palm_mass)
    palm_thickness = _positive("palm_thickness", palm_thickness)
    thickness, width, length = (_positive("finger_size", v) for v in finger_size)
    if finger_center_of_mass is None:
        finger_center_of_mass = (-0.5 * thickness, 0.0, 0.5 * length - tcp_offset)
    if finger_inertia is None:
        finger_inertia = box_inertia(finger_mass, (thickness, width, length))
    com_left = np.asarray(finger_center_of_mass, dtype=float)
    inertia_left = np.asarray(finger_inertia, dtype=float)
    # The right finger is the left rotated by R = diag(-1, -1, 1): I' = R I R^T.
    rotation = np.diag([-1.0, -1.0, 1.0])
    com_right = rotation @ com_left
    inertia_right = rotation @ inertia_left @ rotation.T

    palm_size = (2.0 * (opening + thickness), width, palm_thickness)
    palm_center = (0.0, 0.0, -tcp_offset - 0.5 * palm_thickness)
    palm_box = f'<geometry><box size="{_vector(palm_size)}"/></geometry>'
    palm_origin = f'<origin xyz="{_vector(palm_center)}" rpy="0 0 0"/>'

    def joint(joint_name: str, child: str, axis: str, mimic: str) -> str:
        return (
            f'  <joint name="{joint_name}" type="prismatic">\n'
            '    <parent link="palm"/>\n'
            f'    <child link="{child}"/>\n'
            '    <origin xyz="0 0 0" rpy="0 0 0"/>\n'
            f'    <axis xyz="{axis}"/>\n'
            f'    <limit lower="0" upper="{opening:.9g}" effort="{max_force:.9g}" '
            f'velocity="{max_velocity:.9g}"/>\n'
            f"{mimic}"
            "  </joint>\n"
        )

    return (
        '<?xml version="1.0"?>\n'
        f"<robot name={quoteattr(name)}>\n"
        '  <link name="palm">\n'
        + _inertial(palm_mass, palm_center, box_inertia(palm_mass, palm_size))
        + f"    <visual>{palm_origin}{palm_box}</visual>\n"
        f"    <collision>{palm_origin}{palm_box}</collision>\n"
        "  </link>\n"
        + _mesh_link("left_finger", left_stl_name, finger_mass, com_left, inertia_left, mesh_scale)
        + _mesh_link(
            "right_finger", right_stl_name, finger_mass, com_right, inertia_right, mesh_scale
        )
        + joint("left_finger_joint", "left_finger", "-1 0 0", "")
        + joint(
            "right_finger_joint",
            "right_finger",
            "1 0 0",
            '    <mimic joint="left_finger_joint" multiplier="1" offset="0"/>\n',
        )
        + "</robot>\n"
    )
