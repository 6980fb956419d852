"""The jaw interface of a finger: holes cut into the printed body, and where they may go.

A finger is bolted to its jaw through the holes of its *mount* (docs/mount.md). The holes
are cut into the printed meshes only; the simulator's collision pieces stay those of the
unmounted body, which is exact because a feasible mount changes no surface the part can
touch (:func:`mount_problems` checks that). Every length is in metres, in the
*left-finger frame* of `gripopt.geometry.finger`: inner face x = 0, material at x <= 0,
width along y, length along z from the base end.

A hole runs along x (through the finger in the closing direction, from the jaw at the
outer face x = -T) or along z (into the base end, where the jaw is). It is through, or
blind to ``depth`` from the jaw face. A through hole may have a counterbore at its head
end, the face opposite the jaw (the inner face for x, the tip for z).

Cylinders are polygons of :data:`N_SEGMENTS` sides. The cut hole's corners lie on its
circle (the printed hole is never wider than asked); the region a feasibility check keeps
clear is the circumscribed polygon of the wall's circle (never narrower than asked).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.mesh import GeometryError, from_manifold, to_manifold
from gripopt.geometry.repair import check_volume

__all__ = ["Hole", "mount_problems", "mounted_mesh"]

#: Sides of the polygon of every hole (a 5.5 mm hole: 0.007 mm from chord to circle).
N_SEGMENTS = 64

#: Volume below which an overlap of two solids is boolean round-off, m^3 (0.001 mm^3).
OVERLAP_VOLUME = 1e-12

#: How far a cutting solid reaches past the faces it opens on, m: far enough that no
#: skin is left, small against any finger.
_OVERSHOOT = 1e-3


@dataclass(frozen=True)
class Hole:
    """One hole of a mount, in the left-finger frame.

    Attributes
    ----------
    label : str
        How the user reads it: ``"hole 1"``, ``"pin 2"``.
    axis : {"x", "z"}
    at : (float, float), m
        The hole's centre line in the plane normal to the axis: (y, z) for axis x,
        (x, y) for axis z.
    diameter : float, m
    depth : float or None, m
        Blind depth from the jaw face; None: through the finger.
    counterbore_diameter, counterbore_depth : float, m
        A counterbore at a through hole's head end; 0 for none.
    """

    label: str
    axis: str
    at: tuple[float, float]
    diameter: float
    depth: float | None = None
    counterbore_diameter: float = 0.0
    counterbore_depth: float = 0.0

    def segments(self, bounds: np.ndarray) -> list[tuple[float, float, float]]:
        """The hole as coaxial cylinders ``(radius, start, end)``, m, along its axis
        coordinate, in a body of ``bounds`` ((2, 3), the bounding box): the bore from
        the jaw face, and the counterbore at the head end."""
        low, high = self._axial_range(bounds)
        end = high if self.depth is None else low + self.depth
        segments = [(0.5 * self.diameter, low, end)]
        if self.counterbore_diameter > 0:
            segments.append((0.5 * self.counterbore_diameter, high - self.counterbore_depth, high))
        return segments

    def centre(self, bounds: np.ndarray) -> np.ndarray:
        """(3,) where the hole enters the body at the jaw face, m."""
        low, _ = self._axial_range(bounds)
        a, b = self.at
        return np.array([low, a, b] if self.axis == "x" else [a, b, low])

    def direction(self) -> np.ndarray:
        """(3,) unit vector of the hole's axis, from the jaw face into the finger."""
        return np.array([1.0, 0.0, 0.0] if self.axis == "x" else [0.0, 0.0, 1.0])

    @property
    def outer_radius(self) -> float:
        return 0.5 * max(self.diameter, self.counterbore_diameter)

    def describe(self) -> str:
        """``hole 1 (Ø5.5 mm at y 0 mm, z -65 mm)``: z in the finger frame (from the TCP)."""
        names = ("y", "z") if self.axis == "x" else ("x", "y")
        place = ", ".join(f"{n} {v * 1e3:.6g} mm" for n, v in zip(names, self.at))
        return f"{self.label} (Ø{self.diameter * 1e3:.6g} mm at {place})"

    def _axial_range(self, bounds: np.ndarray) -> tuple[float, float]:
        index = 0 if self.axis == "x" else 2
        return float(bounds[0][index]), float(bounds[1][index])


def _cylinder(
    hole: Hole, radius: float, start: float, end: float, circumscribed: bool = False
) -> manifold3d.Manifold:
    """A polygonal cylinder on the hole's axis from ``start`` to ``end`` (axis coordinate)."""
    if circumscribed:
        radius /= math.cos(math.pi / N_SEGMENTS)
    solid = manifold3d.Manifold.cylinder(end - start, radius, radius, N_SEGMENTS)
    a, b = hole.at
    if hole.axis == "z":
        return solid.translate((a, b, start))
    # manifold3d's cylinder runs along z: turn it onto x (z -> x, x -> -z).
    return solid.rotate((0.0, 90.0, 0.0)).translate((start, a, b))


def _cut_solid(hole: Hole, bounds: np.ndarray) -> manifold3d.Manifold:
    """What ``hole`` removes, reaching past the faces it opens on."""
    low, high = hole._axial_range(bounds)
    pieces = []
    for radius, start, end in hole.segments(bounds):
        start = start - _OVERSHOOT if start <= low else start
        end = end + _OVERSHOOT if end >= high else end
        pieces.append(_cylinder(hole, radius, start, end))
    return manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add)


def _clear_solid(hole: Hole, bounds: np.ndarray, min_wall: float) -> manifold3d.Manifold:
    """The region that must stay material: ``min_wall`` around the hole, and past a
    blind hole's or a counterbore's bottom."""
    low, high = hole._axial_range(bounds)
    pieces = []
    for radius, start, end in hole.segments(bounds):
        start = start - _OVERSHOOT if start <= low else start - min_wall
        end = end + _OVERSHOOT if end >= high else end + min_wall
        pieces.append(_cylinder(hole, radius + min_wall, start, end, circumscribed=True))
    return manifold3d.Manifold.batch_boolean(pieces, manifold3d.OpType.Add)


def mounted_mesh(body: trimesh.Trimesh, holes: Sequence[Hole]) -> trimesh.Trimesh:
    """``body`` with the mount's holes cut, a checked watertight mesh (m).

    Raises
    ------
    GeometryError
        If the boolean gives no valid solid.
    """
    if not holes:
        return body
    bounds = np.asarray(body.bounds)
    solid = to_manifold(body, "finger body")
    for hole in holes:
        solid = solid - _cut_solid(hole, bounds)
    mesh = from_manifold(solid)
    problems = check_volume(mesh)
    if problems:
        raise GeometryError(f"the mount's holes leave no valid solid: {'; '.join(problems)}")
    return mesh


def mount_problems(
    body: trimesh.Trimesh,
    holes: Sequence[Hole],
    min_wall: float,
    contact_z_range: tuple[float, float] | None = None,
) -> list[str]:
    """Why the mount cannot go into ``body``: one sentence per problem, empty when it can.

    A hole must keep ``min_wall`` of material to the body's outer faces, to every other
    hole and past its bottom; the body's cutout or cavity (its bounding box minus the
    body) must not come within ``min_wall`` of a hole; and a hole that opens on the inner
    face must open outside ``contact_z_range`` widened by ``min_wall``, the z range the
    part can touch, so that the mount changes no contact surface.

    Parameters
    ----------
    body : trimesh.Trimesh
        The unmounted finger body, left-finger frame, m; watertight.
    holes : sequence of Hole
    min_wall : float, m
    contact_z_range : (float, float), m, optional
        The z range of the finger the part can touch.
    """
    bounds = np.asarray(body.bounds)
    problems = []
    for hole in holes:
        problems += _wall_problems(hole, bounds, min_wall)
    for i, first in enumerate(holes):
        for second in holes[i + 1 :]:
            if first.axis != second.axis:
                continue
            gap = math.dist(first.at, second.at) - first.outer_radius - second.outer_radius
            if gap < min_wall:
                problems.append(
                    f"{first.describe()} and {second.describe()} leave {gap * 1e3:.3g} mm "
                    f"of wall between them, less than min_wall ({min_wall * 1e3:.3g} mm)"
                )
    if contact_z_range is not None:
        problems += _contact_problems(holes, bounds, min_wall, contact_z_range)
    if problems:
        return problems  # the overlap test below would only repeat them
    blank = manifold3d.Manifold.cube(tuple(bounds[1] - bounds[0])).translate(tuple(bounds[0]))
    removed = blank - to_manifold(body, "finger body")
    if removed.volume() <= OVERLAP_VOLUME:
        return []
    for hole in holes:
        overlap = (removed ^ _clear_solid(hole, bounds, min_wall)).volume()
        if overlap > OVERLAP_VOLUME:
            problems.append(
                f"the finger's cutout or cavity breaks into {hole.describe()} or leaves less "
                f"than min_wall ({min_wall * 1e3:.3g} mm) of wall around it "
                f"({overlap * 1e9:.3g} mm³ of the wall is missing)"
            )
    return problems


def _wall_problems(hole: Hole, bounds: np.ndarray, min_wall: float) -> list[str]:
    """The hole against the body's outer faces: across its axis and along it."""
    across = (1, 2) if hole.axis == "x" else (0, 1)
    names = ("y", "z") if hole.axis == "x" else ("x", "y")
    problems = []
    for name, index, centre in zip(names, across, hole.at):
        low, high = bounds[0][index], bounds[1][index]
        if not low <= centre <= high:
            problems.append(
                f"{hole.describe()} lies outside the finger ({name} from {low * 1e3:.6g} to "
                f"{high * 1e3:.6g} mm)"
            )
            continue
        for face in (low, high):
            wall = abs(centre - face) - hole.outer_radius
            if wall < min_wall:
                problems.append(
                    f"{hole.describe()} leaves {max(wall, 0.0) * 1e3:.3g} mm of wall to the "
                    f"finger's {name} = {face * 1e3:.6g} mm face, less than min_wall "
                    f"({min_wall * 1e3:.3g} mm)"
                )
    low, high = hole._axial_range(bounds)
    length = high - low
    if hole.depth is not None and hole.depth + min_wall > length:
        problems.append(
            f"{hole.describe()} is {hole.depth * 1e3:.3g} mm deep in a finger "
            f"{length * 1e3:.3g} mm long along {hole.axis}: it leaves less than min_wall "
            f"({min_wall * 1e3:.3g} mm) at its bottom; make it shallower or through"
        )
    if hole.counterbore_depth > 0 and hole.counterbore_depth + min_wall > length:
        problems.append(
            f"{hole.describe()}'s counterbore ({hole.counterbore_depth * 1e3:.3g} mm deep) "
            f"leaves less than min_wall ({min_wall * 1e3:.3g} mm) of the finger's "
            f"{length * 1e3:.3g} mm along {hole.axis}"
        )
    return problems


def _contact_problems(holes, bounds, min_wall, contact_z_range) -> list[str]:
    """Holes that open on the inner face where the part can touch it."""
    problems = []
    z_low, z_high = contact_z_range
    for hole in holes:
        if hole.axis != "x" or hole.depth is not None:
            continue  # blind from the outer face, or in the base end: no contact face
        z = hole.at[1]
        if z + hole.outer_radius + min_wall > z_low and z - hole.outer_radius - min_wall < z_high:
            problems.append(
                f"{hole.describe()} opens on the inner face where the part can touch it "
                f"(z {z_low * 1e3:.3g} to {z_high * 1e3:.3g} mm): the mount would change a "
                "contact surface; move it toward the base"
            )
    return problems
