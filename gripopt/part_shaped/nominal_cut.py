"""The ``nominal_cut`` fingers, the state-of-the-art baseline of the part-shaped fingers:
the rigid blank minus the nominal part dipped t deep; one rigid body, no insert.

docs/concepts.md (``nominal_cut``); the "classic dipping" of SMS paper §3.4 without the
envelope. The blank, the frames and the pair are those of :mod:`gripopt.part_shaped.sides`.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from gripopt.geometry.finger import N_SECTION_SAMPLES, _check_range
from gripopt.geometry.mesh import check_manifold_status
from gripopt.part_shaped import sides
from gripopt.part_shaped.sides import SIDES, ConformalFingers, FingerSide, join_sides

__all__ = [
    "nominal_cut_finger_side",
    "nominal_cut_fingers",
]


def nominal_cut_fingers(
    nominal: trimesh.Trimesh,
    *,
    B: float,
    t: float,
    thickness: float,
    finger_length: float,
    tcp_offset: float,
) -> ConformalFingers:
    """State-of-the-art baseline: a rigid blank minus the nominal part dipped t deep.

    docs/concepts.md (``nominal_cut``); the "classic dipping" of SMS paper §3.4 without the
    envelope. Per side the blank's face plane sits t inside the part's extreme x within
    the finger footprint (left: x_face = x_min + t).

    Parameters
    ----------
    nominal : trimesh.Trimesh
        Nominal part in the TCP frame at the grasp pose, m; watertight.
    B : float, m
        Finger width along y, |y| <= B/2.
    t : float, m
        Immersion depth along x, 0 < t < thickness.
    thickness : float, m
        Blank thickness along x.
    finger_length : float, m
        Finger length L along z.
    tcp_offset : float, m
        Distance from the finger base to the TCP: the finger spans
        z in [-tcp_offset, L - tcp_offset].

    Returns
    -------
    fingers : ConformalFingers
        Rigid fingers only (inserts ``None``); frames as in :mod:`gripopt.part_shaped.sides`.

    Raises
    ------
    ValueError
        If a parameter is outside its range, or the part does not reach the footprint.
    GeometryError
        If a manifold3d step fails (the message names the step).
    """
    pair = [
        nominal_cut_finger_side(
            nominal,
            side,
            B=B,
            t=t,
            thickness=thickness,
            finger_length=finger_length,
            tcp_offset=tcp_offset,
        )
        for side in SIDES
    ]
    return join_sides(*pair, finger_length=finger_length, tcp_offset=tcp_offset)


def nominal_cut_finger_side(
    nominal: trimesh.Trimesh,
    side: str,
    *,
    B: float,
    t: float,
    thickness: float,
    finger_length: float,
    tcp_offset: float,
) -> FingerSide:
    """One side (``"left"`` or ``"right"``) of :func:`nominal_cut_fingers`, with the same
    parameters; :func:`join_sides` pairs the two."""
    name = "nominal_cut_fingers"
    side = sides.check_side(name, side)
    B = _check_range(name, "B", B, 0.0, math.inf, low_open=True)
    thickness = _check_range(name, "thickness", thickness, 0.0, math.inf, low_open=True)
    t = _check_range(name, "t", t, 0.0, thickness, low_open=True, high_open=True)
    z_range = sides.finger_z_range(name, finger_length, tcp_offset)
    part = sides.side_frame(nominal, side, "nominal part")
    return _nominal_cut_side(part, B, t, thickness, z_range, side)


def _nominal_cut_side(nominal, B, t, thickness, z_range, tag) -> FingerSide:
    footprint = sides.footprint_box(B, z_range, sides.cutting_extent(nominal))
    x_face = sides.footprint_extreme_x(nominal, footprint, f"nominal part ({tag})") + t
    part = nominal.translate((-x_face, 0.0, 0.0))
    blank = sides.blank_box(B, thickness, z_range)
    base_solid = check_manifold_status(blank - part, f"nominal_cut ({tag}): blank minus part")
    base = sides.checked_mesh(base_solid, f"nominal_cut ({tag}): rigid finger")
    z = np.linspace(z_range[0], z_range[1], N_SECTION_SAMPLES)
    recess = check_manifold_status(part ^ blank, f"nominal_cut ({tag}): recess")
    if recess.is_empty():
        section = np.full_like(z, thickness)
    else:
        section = sides.section_depth(
            sides.checked_mesh(recess, f"nominal_cut ({tag}): recess"), thickness, B, z
        )
    return FingerSide(
        base=base,
        insert=None,
        pieces=sides.body_pieces(base_solid),
        volume=float(base_solid.volume()),
        face_offset=x_face,
        contact_offset=x_face,
        section_thickness=section,
    )
