"""SMS fingers: a rigid base with an undercut-free cavity and the compliant insert that
fills it (``sms``), and the ``sms_cutout`` slot around the cavity's mouth.

SMS paper §3.4, docs/concepts.md and §7 (items 5–7). A side starts from the rigid blank of
:mod:`gripopt.part_shaped.sides` (its frames, the dip, the simulated body, the pair): the
rigid base's **undercut-free** cavity holds the SMS envelope's immersion region grown by
the insert thickness b (:mod:`gripopt.part_shaped.cavity`), and the compliant insert
filling that cavity has as its contact face the nominal part dipped t deep (the "classic
dipping" done once for the nominal part and once for the envelope, §3.4); a rectangular
form-fit key on the insert's back sits in a matching groove of the base. The
``nominal_cut`` baseline is :mod:`gripopt.part_shaped.nominal_cut`.

Decisions and approximations (also stated where they act):

- **Two dips, one frame.** The face plane is placed t inside the envelope's extreme
  (``face_offset``); the nominal part is dipped t deep from *its own* extreme, i.e. moved
  along x by the gap between the two extremes (≥ 0 when the envelope holds the part).
  A shift along the closing direction is what the insert absorbs (the SMS leaves x
  translation out, §3.1), and dipping the nominal part only t − gap deep could leave it
  short of the face altogether for a variant with a large build-up. ``contact_offset``
  is where the face plane sits when the nominal part at its grasp pose touches the
  contact face exactly.
- **Undercut-free cavity, grown by b.** :mod:`gripopt.part_shaped.cavity`.
- **Form-fit key.** A rectangular key along x on the insert's back (0.4 × the cavity
  footprint's extent in y and z, centred on its centroid, shrunk until the footprint
  holds it) reaching ``key_depth`` below the deepest possible cavity floor (−t − b),
  and a groove in the base grown by ``key_clearance``. The key slides in along the
  same direction as the insert, so the cavity with its groove stays undercut-free, and
  it locks the insert in y and z. No key when even a small one (2 × print resolution)
  does not fit, or ``key_depth`` is 0.
- **Insert fit.** Base and insert share the cavity surface exactly (zero clearance: the
  compliant insert is pressed in); only the key groove has a clearance.
- **Slivers.** Disconnected components thinner than the print resolution (mean thickness
  2·V/A < ``print_resolution``) are dropped from base and insert. Thin features still
  attached to a body (a wedge where the part surface meets the face plane) are kept:
  an opening (erode + dilate) would remove them too but moves every edge of the contact
  face, which must stay the nominal surface.
"""

from __future__ import annotations

import math

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.finger import (
    N_SECTION_SAMPLES,
    TRIANGLE_SWEEP,
    _check_range,
    _prism,
    collision_model_name,
    slot_polygon_xz,
)
from gripopt.geometry.mesh import GeometryError, box_solid, check_manifold_status, to_manifold
from gripopt.part_shaped import cavity, sides
from gripopt.part_shaped.sides import SIDES, ConformalFingers, FingerSide, join_sides

__all__ = [
    "sms_finger_side",
    "sms_fingers",
]


#: Key footprint: this fraction of the cavity footprint's extent in y and z, shrunk by
#: _KEY_SHRINK until it lies inside the footprint.
_KEY_FRACTION = 0.4
_KEY_SHRINK = 0.8

#: manifold3d's 2D CrossSection rounds coordinates to 1e-8 of its unit; footprint tests run
#: in mm so that rounding is 10 pm.
_MM = 1e3


# --------------------------------------------------------------------------------------
# manifold3d helpers


def _drop_slivers(solid: manifold3d.Manifold, resolution: float, step: str):
    """Drop disconnected components thinner than ``resolution`` (mean thickness 2V/A).

    For a plate of thickness h and face area a, V = a·h and A ≈ 2a, so 2V/A ≈ h.
    """
    if resolution <= 0 or solid.is_empty():
        return solid
    components = solid.decompose()
    kept = [c for c in components if 2.0 * c.volume() >= resolution * c.surface_area()]
    if len(kept) == len(components):
        return solid
    if not kept:
        raise GeometryError(f"step '{step}': every component is thinner than the print resolution")
    return check_manifold_status(
        manifold3d.Manifold.batch_boolean(kept, manifold3d.OpType.Add), step
    )


def _yz_section(solid: manifold3d.Manifold) -> manifold3d.CrossSection:
    """Projection of a solid onto the y–z plane, in mm, as a filled CrossSection."""
    # (x, y, z) -> (y, z, x) so that manifold3d's projection plane (x–y) is the y–z plane.
    to_yzx = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]) * _MM
    projected = solid.transform(to_yzx).project()
    return manifold3d.CrossSection(projected.to_polygons(), manifold3d.FillRule.Positive)


def _centroid(section: manifold3d.CrossSection) -> np.ndarray:
    """Area centroid of a CrossSection (shoelace formula over its contours)."""
    area, moment = 0.0, np.zeros(2)
    for polygon in section.to_polygons():
        p, q = np.asarray(polygon), np.roll(np.asarray(polygon), -1, axis=0)
        cross = p[:, 0] * q[:, 1] - q[:, 0] * p[:, 1]
        area += 0.5 * cross.sum()
        moment += ((p + q) * cross[:, None]).sum(axis=0) / 6.0
    return moment / area


def _key_footprint(shadow: manifold3d.Manifold, min_size: float):
    """Rectangle (y0, y1, z0, z1), m, inside the cavity's y–z footprint, or None."""
    section = _yz_section(shadow)
    if section.is_empty():
        return None
    low_y, low_z, high_y, high_z = section.bounds()
    centre = _centroid(section)
    half = 0.5 * _KEY_FRACTION * np.array([high_y - low_y, high_z - low_z])
    while np.all(2 * half >= min_size * _MM):
        rectangle = manifold3d.CrossSection.square(tuple(2 * half)).translate(tuple(centre - half))
        outside = (rectangle - section).area()
        if outside <= 1e-9 * rectangle.area():
            y0, z0 = (centre - half) / _MM
            y1, z1 = (centre + half) / _MM
            return float(y0), float(y1), float(z0), float(z1)
        half *= _KEY_SHRINK
    return None


# --------------------------------------------------------------------------------------
# One side, in the left-finger frame (gripopt.part_shaped.sides)


def _slot(slot, cavity, blank, B, z_range, x_top, tag) -> manifold3d.Manifold | None:
    """The trapezoidal slot (d, w, α1, α2) across the width around the cavity's mouth;
    None without a slot (d = 0).

    The slot bottom is the mouth's z extent widened by w (w/2 on each side), so the
    walls' feet sit w/2 beyond the mouth and lean outward by αi/2: a funnel that guides
    a part arriving off its pose into the cavity. (A bottom narrower than the mouth
    would lie inside the cavity and cut nothing.)
    """
    if slot is None:
        return None
    d, w, alpha1, alpha2 = slot
    mouth = _yz_section(check_manifold_status(cavity ^ blank, f"sms ({tag}): cavity mouth"))
    _, z_low, _, z_high = (value / _MM for value in mouth.bounds())
    polygon = slot_polygon_xz(
        d, (z_high - z_low) + w, alpha1, alpha2, 0.5 * (z_low + z_high), z_range, x_top
    )
    if len(polygon) == 0:
        return None
    prism = _prism(polygon, B + 2e-3)  # wider than the blank: no skin at its sides
    return to_manifold(prism, f"sms ({tag}): slot prism")


def _sms_side(
    nominal,
    envelope,
    B,
    t,
    b,
    H,
    z_range,
    print_resolution,
    key_depth,
    key_clearance,
    tag,
    slot=None,
) -> FingerSide:
    T = H + t + b
    footprint = sides.footprint_box(B, z_range, sides.cutting_extent(nominal, envelope))
    x_face = sides.footprint_extreme_x(envelope, footprint, f"envelope ({tag})") + t
    x_contact = sides.footprint_extreme_x(nominal, footprint, f"nominal part ({tag})") + t
    # Both dipped t deep from their own extreme point (module docstring, "Two dips").
    hull = envelope.translate((-x_face, 0.0, 0.0))
    part = nominal.translate((-x_contact, 0.0, 0.0))
    blank = sides.blank_box(B, T, z_range)

    # Immersion region: envelope and dipped part inside the blank's x range, over the
    # footprint widened by b (material just beside the footprint, grown by b, still
    # reaches into the blank).
    margin = b + 1e-3
    region_box = box_solid(
        (-T, -0.5 * B - margin, z_range[0] - margin), (0.0, 0.5 * B + margin, z_range[1] + margin)
    )
    union = check_manifold_status(hull + part, f"sms ({tag}): envelope ∪ dipped part")
    region = check_manifold_status(union ^ region_box, f"sms ({tag}): immersion region")
    x_top = b + 1e-3  # past the face plane even after the copies move by -b
    shadow, triangle_sweep = cavity.shadow(
        region, x_top, f"sms ({tag}): undercut-free sweep of the region"
    )
    if shadow.is_empty():
        raise ValueError(f"sms ({tag}): the envelope does not dip into the finger (t = {t:g} m)")
    grown = cavity.grown(shadow, b, f"sms ({tag}): cavity grown by b")

    key_box = groove = None
    if key_depth > 0:
        footprint_yz = _key_footprint(
            check_manifold_status(shadow ^ blank, f"sms ({tag}): cavity footprint"),
            max(2 * print_resolution, 2 * key_clearance, 1e-4),
        )
        if footprint_yz is not None:
            y0, y1, z0, z1 = footprint_yz
            bottom = -t - b - key_depth
            key_box = box_solid((bottom, y0, z0), (x_top, y1, z1))
            c = key_clearance
            groove = box_solid((bottom - c, y0 - c, z0 - c), (x_top, y1 + c, z1 + c))

    removed = grown if groove is None else grown + groove
    filled = grown if key_box is None else grown + key_box
    # sms_cutout: the slot is cut into the rigid base's face around the cavity; the insert
    # keeps its part-shaped face, standing proud of the slot bottom.
    slot_solid = _slot(slot, grown, blank, B, z_range, x_top, tag)
    if slot_solid is not None:
        removed = check_manifold_status(removed + slot_solid, f"sms ({tag}): cavity ∪ slot")
    base_solid = check_manifold_status(blank - removed, f"sms ({tag}): blank minus cavity")
    base_solid = _drop_slivers(base_solid, print_resolution, f"sms ({tag}): base slivers")
    insert_solid = check_manifold_status(
        (filled ^ blank) - part, f"sms ({tag}): cavity minus dipped part"
    )
    insert_solid = _drop_slivers(insert_solid, print_resolution, f"sms ({tag}): insert slivers")
    base = sides.checked_mesh(base_solid, f"sms ({tag}): rigid base")
    insert = sides.checked_mesh(insert_solid, f"sms ({tag}): insert")

    # The simulated body: base ∪ insert with the key clearance closed.
    body_solid = check_manifold_status(blank - part, f"sms ({tag}): body")
    if slot_solid is not None:
        body_solid = check_manifold_status(
            body_solid - (slot_solid - filled), f"sms ({tag}): body minus slot"
        )
    sides.checked_mesh(body_solid, f"sms ({tag}): body")  # a valid solid, or the design's error
    z = np.linspace(z_range[0], z_range[1], N_SECTION_SAMPLES)
    recess = removed ^ sides.blank_box(1.01 * B, T, z_range)
    removed_mesh = sides.checked_mesh(
        check_manifold_status(recess, f"sms ({tag}): recess"), f"sms ({tag}): recess"
    )
    return FingerSide(
        base=base,
        insert=insert,
        pieces=sides.body_pieces(body_solid),
        volume=float(base_solid.volume() + insert_solid.volume()),
        face_offset=x_face,
        contact_offset=x_contact,
        section_thickness=sides.section_depth(removed_mesh, T, B, z),
        collision_model=collision_model_name([TRIANGLE_SWEEP] * triangle_sweep),
    )


# --------------------------------------------------------------------------------------
# Public API


def sms_fingers(
    nominal: trimesh.Trimesh,
    envelope: trimesh.Trimesh,
    *,
    B: float,
    t: float,
    b: float,
    H: float,
    finger_length: float,
    tcp_offset: float,
    print_resolution: float,
    key_depth: float = 1e-3,
    key_clearance: float = 1e-4,
    slot: tuple[float, float, float, float] | None = None,
) -> ConformalFingers:
    """SMS fingers: rigid base with an undercut-free cavity and a compliant insert.

    SMS paper §3.4, docs/concepts.md. Per side, the face plane sits t inside the envelope's
    extreme x within the finger footprint. Rigid base = blank of thickness H + t + b
    minus the cavity (the envelope's immersion region, and the dipped nominal part,
    swept along the opening direction and grown by b) and the key groove; insert = the
    cavity and key, inside the blank, minus the nominal part dipped t deep. The
    construction and its approximations are listed in the module docstring.

    Parameters
    ----------
    nominal : trimesh.Trimesh
        Nominal part in the TCP frame at the grasp pose, m; watertight.
    envelope : trimesh.Trimesh
        SMS envelope in the TCP frame (union of the part, its variants and its posed
        copies, `gripopt.part_shaped.envelope.sms_envelope`), m; watertight.
    B : float, m
        Finger width along y (B* of §3.3).
    t : float, m
        Immersion depth along x (t* of §3.3), > 0.
    b : float, m
        Insert thickness behind the contact, > 0.
    H : float, m
        Rigid finger thickness from the stiffness hierarchy (§3.3, eq. 4); the blank is
        H + t + b thick.
    finger_length : float, m
        Finger length L along z.
    tcp_offset : float, m
        Distance from the finger base to the TCP.
    print_resolution : float, m
        Components thinner than this are dropped, >= 0.
    key_depth : float, m
        How far the form-fit key reaches into the base below the deepest cavity floor,
        in [0, H); 0 for no key.
    key_clearance : float, m
        Gap between the key and its groove, >= 0.
    slot : (d, w, alpha1, alpha2) or None, m and rad
        ``sms_cutout``: a trapezoidal slot of depth d in the base's face across the
        width, around the cavity's mouth: its bottom is the mouth's z extent plus w,
        its walls lean outward by αi/2 (the cutout family's convention); the insert is
        not cut. None or d = 0: the plain ``sms`` finger, exactly.

    Returns
    -------
    fingers : ConformalFingers

    Raises
    ------
    ValueError
        If a parameter is outside its range, or the envelope does not reach the
        footprint.
    GeometryError
        If a manifold3d step fails or gives an invalid solid (the message names it).
    """
    parameters = dict(
        B=B,
        t=t,
        b=b,
        H=H,
        finger_length=finger_length,
        tcp_offset=tcp_offset,
        print_resolution=print_resolution,
        key_depth=key_depth,
        key_clearance=key_clearance,
        slot=slot,
    )
    pair = [sms_finger_side(nominal, envelope, side, **parameters) for side in SIDES]
    return join_sides(*pair, finger_length=finger_length, tcp_offset=tcp_offset)


def sms_finger_side(
    nominal: trimesh.Trimesh,
    envelope: trimesh.Trimesh,
    side: str,
    *,
    B: float,
    t: float,
    b: float,
    H: float,
    finger_length: float,
    tcp_offset: float,
    print_resolution: float,
    key_depth: float = 1e-3,
    key_clearance: float = 1e-4,
    slot: tuple[float, float, float, float] | None = None,
) -> FingerSide:
    """One side (``"left"`` or ``"right"``) of :func:`sms_fingers`, with the same
    parameters; :func:`join_sides` pairs the two."""
    name = "sms_fingers"
    side = sides.check_side(name, side)
    B = _check_range(name, "B", B, 0.0, math.inf, low_open=True)
    t = _check_range(name, "t", t, 0.0, math.inf, low_open=True)
    b = _check_range(name, "b", b, 0.0, math.inf, low_open=True)
    H = _check_range(name, "H", H, 0.0, math.inf, low_open=True)
    print_resolution = _check_range(name, "print_resolution", print_resolution, 0.0, math.inf)
    key_depth = _check_range(name, "key_depth", key_depth, 0.0, H, high_open=True)
    key_clearance = _check_range(name, "key_clearance", key_clearance, 0.0, math.inf)
    z_range = sides.finger_z_range(name, finger_length, tcp_offset)
    part = sides.side_frame(nominal, side, "nominal part")
    hull = sides.side_frame(envelope, side, "SMS envelope")
    if slot is not None and slot[0] <= 0:
        slot = None
    return _sms_side(
        part, hull, B, t, b, H, z_range, print_resolution, key_depth, key_clearance, side, slot
    )
