"""From a task's design to finger geometry: the one dispatch on the finger family."""

from __future__ import annotations

from gripopt.geometry.finger import FingerGeometry, cutout_finger, flat_finger
from gripopt.geometry.urdf import gripper_urdf
from gripopt.task import Design, Gripper

#: Families whose geometry this version builds.
AVAILABLE_FAMILIES = ("flat", "cutout")


class FamilyNotAvailable(ValueError):
    """The finger family is declared but its geometry is not built yet."""


def finger_geometry(design: Design, gripper: Gripper, cut_position: float = 0.0) -> FingerGeometry:
    """Watertight left/right finger meshes and exact convex pieces of ``design``.

    Parameters
    ----------
    design : Design
        Family and design vector (m, rad).
    gripper : Gripper
        Finger length, thickness and TCP offset (m).
    cut_position : float, m
        z of the cutout centre in the TCP frame.
    """
    common = dict(
        length=gripper.finger_length,
        width=design.B,
        thickness=gripper.finger_thickness,
        tcp_offset=gripper.tcp_offset,
    )
    if design.family == "flat":
        return flat_finger(**common)
    if design.family == "cutout":
        return cutout_finger(
            design.d, design.w, design.alpha1, design.alpha2, cut_position=cut_position, **common
        )
    raise FamilyNotAvailable(
        f"finger family {design.family!r} is not available yet in this version "
        f"(available: {', '.join(AVAILABLE_FAMILIES)})"
    )


def gripper_urdf_for(
    design: Design, gripper: Gripper, geometry: FingerGeometry, left: str, right: str
) -> str:
    """URDF of the task's gripper carrying these fingers (STL names relative to it)."""
    density = 1000.0  # kg/m^3, a printed polymer; only for the viewer's inertials
    return gripper_urdf(
        left,
        right,
        opening=gripper.stroke / 2,
        finger_mass=density * geometry.volume,
        finger_size=(gripper.finger_thickness, design.B, gripper.finger_length),
        tcp_offset=gripper.tcp_offset,
        max_force=gripper.max_force,
        max_velocity=gripper.closing_speed,
    )
