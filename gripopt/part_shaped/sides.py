"""A pair of part-shaped fingers and what both families (``nominal_cut``,
:mod:`gripopt.part_shaped.nominal_cut`; ``sms``, :mod:`gripopt.part_shaped.insert`) build
one side from: the rigid *blank*, a box of width B (|y| ≤ B/2) over the finger's z range
[-tcp_offset, L - tcp_offset], the dip of a part into it along the closing direction
from the side's extreme point, the side's result (:class:`FingerSide`) and the pair
(:class:`ConformalFingers`, :func:`join_sides`).

Frames. Every mesh is returned in the *left-finger frame* of `gripopt.geometry.finger`:
the TCP frame shifted along x so that the blank's inner face plane (its most inward
plane, before the part is subtracted) is x = 0, material at x ≤ 0, the part's recess
going into x < 0; y and z as in the TCP frame. A left-finger point p maps to the TCP frame
as p + (face_offset_left, 0, 0). The right finger is built from the part's right side:
part and envelope are rotated 180° about z, (x, y, z) -> (-x, -y, z), which turns their
right side into a left side, and the same left-side construction runs; its meshes and
pieces are therefore in the same left-finger convention and map to the TCP frame as
(x, y, z) -> (face_offset_right - x, -y, z) — the rotation the simulator already applies
to the right finger of the flat and cutout families. An asymmetric part gives two
different fingers, hence two sets of convex pieces.

Decisions shared by both families (also stated where they act):

- **Where a finger dips from.** As in `gripopt.part_shaped.stage1`, a side's extreme point is
  taken inside the finger's footprint (|y| ≤ B/2, z in the finger's z range), not over
  the whole part: the finger touches first there.
- **Simulated body.** One body per finger: the blank minus the dipped nominal part (base
  ∪ insert with the key clearance closed), cut exactly into convex pieces along its own
  face planes (`gripopt.geometry.mesh.exact_convex_pieces`), whatever the part: a
  finely curved or toothed part gives more pieces, never approximate ones. Beyond
  :data:`MAX_EXACT_PIECES` the design is one that cannot be built (f = 0, with the
  reason).
- **Collision model on the record.** Each finger names how its body became collision
  shapes (``collision_model``, `gripopt.geometry.finger.collision_model_name`): ``exact``,
  or the fallback it took, ``triangle-sweep`` (the cavity's sweep rebuilt prism by
  prism). Every evaluation stores the name, so two designs of a run
  simulated on different models can be told apart.
- **Bending section.** ``section_thickness`` is the rigid base's depth along x at each z,
  the minimum over the width (the recess, cavity and groove of the finger taken as if
  they spanned the whole width, like a cutout slot): conservative for the cantilever
  stress index.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.finger import (
    EXACT_PIECES,
    N_SECTION_SAMPLES,
    _check_range,
    collision_model_name,
)
from gripopt.geometry.mesh import (
    GeometryError,
    box_solid,
    check_manifold_status,
    exact_convex_pieces,
    from_manifold,
    to_manifold,
)
from gripopt.geometry.repair import check_volume

__all__ = [
    "ConformalFingers",
    "FingerSide",
    "join_sides",
]

SIDES = ("left", "right")

#: (x, y, z) -> (-x, -y, z): turns the part's right side into a left side (and back).
_ROTATE_Z_180 = np.diag([-1.0, -1.0, 1.0])

#: A finger body that needs more exact convex pieces than this cannot be built: the
#: simulator tests each piece near the part every step (the most measured: 879 a side,
#: a 2,552-face random mesh; docs/sms.md, "Exact pieces, whatever the part").
MAX_EXACT_PIECES = 2000


@dataclass(frozen=True)
class ConformalFingers:
    """Left and right part-shaped fingers: rigid bases, inserts, simulator pieces.

    All meshes and pieces are in the left-finger frame (module docstring): face plane
    x = 0, material at x ≤ 0. Left finger to TCP frame: x + face_offset_left; right
    finger to TCP frame: (face_offset_right − x, −y, z).

    Attributes
    ----------
    left_base, right_base : trimesh.Trimesh
        Rigid finger of each side, m; watertight, outward normals.
    left_insert, right_insert : trimesh.Trimesh or None
        Compliant insert of each side, m (``None`` for ``nominal_cut``); its contact face
        is the nominal part's surface, dipped t deep.
    left_pieces, right_pieces : tuple of (n, 3) float arrays, m
        Convex pieces (vertices) of the simulated body of each finger (base ∪ insert),
        exactly the body.
    volume : float, m^3
        Material volume of one finger, base plus insert, the larger of the two sides.
    face_offset_left, face_offset_right : float, m
        TCP-frame x of each finger's face plane: the envelope's extreme x on that side
        within the footprint, plus t inward (left: x_min + t, right: x_max − t).
    contact_offset_left, contact_offset_right : float, m
        TCP-frame x of the face plane at which the nominal part at its grasp pose touches
        the contact face exactly (nominal extreme ± t); equals ``face_offset`` for
        ``nominal_cut``. The two differ by the envelope's margin over the part along x,
        which the insert absorbs.
    section_z : (n,) float, m
        Increasing z samples from the finger base to its tip.
    section_thickness : (n,) float, m
        Depth along x of the rigid base at ``section_z``, the minimum over the width
        (conservative for the cantilever stress index T, docs/concepts.md).
    collision_model : str
        How the two bodies became collision pieces: ``exact``, or the fallback either
        side took (``triangle-sweep``; module docstring).
    """

    left_base: trimesh.Trimesh
    right_base: trimesh.Trimesh
    left_insert: trimesh.Trimesh | None
    right_insert: trimesh.Trimesh | None
    left_pieces: tuple[np.ndarray, ...]
    right_pieces: tuple[np.ndarray, ...]
    volume: float
    face_offset_left: float
    face_offset_right: float
    contact_offset_left: float
    contact_offset_right: float
    section_z: np.ndarray
    section_thickness: np.ndarray
    collision_model: str = EXACT_PIECES


@dataclass(frozen=True)
class FingerSide:
    """One finger of a pair, built in the left-finger frame (:func:`join_sides` pairs two).

    The two sides of a pair are independent, so they can be built in two processes."""

    base: trimesh.Trimesh
    insert: trimesh.Trimesh | None
    pieces: tuple[np.ndarray, ...]
    volume: float
    face_offset: float  # in the (possibly rotated) frame the side was built in
    contact_offset: float
    section_thickness: np.ndarray
    collision_model: str = EXACT_PIECES  # exact, or the fallbacks taken (module docstring)


def checked_mesh(solid: manifold3d.Manifold, step: str) -> trimesh.Trimesh:
    """Checked manifold3d result as a trimesh mesh that is a valid solid."""
    mesh = from_manifold(check_manifold_status(solid, step))
    problems = check_volume(mesh)
    if problems:
        raise GeometryError(f"step '{step}' gave an invalid solid: {'; '.join(problems)}")
    return mesh


def footprint_extreme_x(solid: manifold3d.Manifold, footprint: manifold3d.Manifold, what: str):
    """Lowest x of ``solid`` inside the finger footprint (the point the finger touches first)."""
    region = check_manifold_status(solid ^ footprint, f"footprint of the {what}")
    if region.is_empty():
        raise ValueError(
            f"the {what} does not reach into the finger's footprint (|y| <= B/2 over the "
            "finger's z range): the finger would not touch it"
        )
    return float(region.bounding_box()[0])


def section_depth(removed: trimesh.Trimesh, T: float, B: float, z: np.ndarray):
    """Rigid depth along x at each z: from the back x = -T to the first removed point.

    Rays along +x from behind the blank over a grid of y across the width; the minimum
    over y is the bending depth of a section whose recess spans the full width.
    """
    ys = np.linspace(-0.49 * B, 0.49 * B, 11)
    yy, zz = np.meshgrid(ys, z)
    origins = np.column_stack([np.full(yy.size, -T - 1e-3), yy.ravel(), zz.ravel()])
    directions = np.tile([1.0, 0.0, 0.0], (len(origins), 1))
    locations, ray_index, _ = removed.ray.intersects_location(
        origins, directions, multiple_hits=True
    )
    # x of the first removed point along each ray; rays that miss keep the face plane.
    first = np.zeros(len(origins))
    np.minimum.at(first, ray_index, locations[:, 0])
    depth = np.clip(first + T, 0.0, T).reshape(yy.shape)
    return depth.min(axis=1)


def blank_box(B: float, T: float, z_range: tuple[float, float]) -> manifold3d.Manifold:
    return box_solid((-T, -0.5 * B, z_range[0]), (0.0, 0.5 * B, z_range[1]))


def footprint_box(B: float, z_range, extent: float) -> manifold3d.Manifold:
    return box_solid((-extent, -0.5 * B, z_range[0]), (extent, 0.5 * B, z_range[1]))


def cutting_extent(*solids: manifold3d.Manifold) -> float:
    """A length past every solid's bounding box, for cutting boxes that cut only inside."""
    boxes = np.array([s.bounding_box() for s in solids])
    return 1.0 + float(np.abs(boxes).max())


def body_pieces(solid: manifold3d.Manifold) -> tuple[np.ndarray, ...]:
    """The simulated body's exact convex pieces (module docstring, "Simulated body")."""
    try:
        return exact_convex_pieces(solid, MAX_EXACT_PIECES)
    except GeometryError as error:  # the design's to score 0, not the run's end
        raise GeometryError(
            f"the finger body could not be cut into convex pieces: {error}"
        ) from None


def _rotated(solid: manifold3d.Manifold) -> manifold3d.Manifold:
    matrix = np.hstack([_ROTATE_Z_180, np.zeros((3, 1))])
    return check_manifold_status(solid.transform(matrix), "rotation of the right side")


def side_frame(mesh: trimesh.Trimesh, side: str, what: str) -> manifold3d.Manifold:
    """``mesh`` as a solid in the frame a side is built in: the right side's is rotated
    180° about z."""
    solid = to_manifold(mesh, f"conversion of the {what}")
    return solid if side == "left" else _rotated(solid)


def check_side(function: str, side: str) -> str:
    if side not in SIDES:
        raise ValueError(
            f"The 'side' parameter of {function} must be 'left' or 'right'. Got {side!r}."
        )
    return side


def finger_z_range(function: str, finger_length: float, tcp_offset: float):
    finger_length = _check_range(
        function, "finger_length", finger_length, 0.0, math.inf, low_open=True
    )
    tcp_offset = _check_range(function, "tcp_offset", tcp_offset, -math.inf, math.inf)
    return (-tcp_offset, finger_length - tcp_offset)


def join_sides(
    left: FingerSide, right: FingerSide, *, finger_length: float, tcp_offset: float
) -> ConformalFingers:
    """The pair of fingers from its two sides (each built by a ``*_finger_side`` function
    with the same parameters)."""
    z_range = finger_z_range("join_sides", finger_length, tcp_offset)
    z = np.linspace(*z_range, N_SECTION_SAMPLES)
    section = np.minimum(left.section_thickness, right.section_thickness)
    for array in (z, section, *left.pieces, *right.pieces):
        array.setflags(write=False)
    return ConformalFingers(
        left_base=left.base,
        right_base=right.base,
        left_insert=left.insert,
        right_insert=right.insert,
        left_pieces=left.pieces,
        right_pieces=right.pieces,
        volume=max(left.volume, right.volume),
        face_offset_left=left.face_offset,
        # Built in the rotated frame, where TCP x = -x': the face plane x'_face maps to -x'_face.
        face_offset_right=-right.face_offset,
        contact_offset_left=left.contact_offset,
        contact_offset_right=-right.contact_offset,
        section_z=z,
        section_thickness=section,
        collision_model=collision_model_name(
            left.collision_model.split("+") + right.collision_model.split("+")
        ),
    )
