"""Printability checks of a finger mesh: closed solid, thinnest wall, print orientation,
overhangs, volume and mass.

Every finger STL gripopt writes gets a :class:`PrintCheck`, reported to the user so that a
design that would print badly (open surface, a wall thinner than the nozzle can lay down,
a ceiling that needs supports) is caught before it reaches the slicer. Everything is in
metres and kilograms, in the mesh's own frame; no assumption is made about that frame.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import trimesh
from trimesh.ray.ray_triangle import RayMeshIntersector

__all__ = ["PrintCheck", "check_printability", "print_orientation", "thinnest_wall"]

#: The six axis-aligned build directions in their tie-break order, with the name of the
#: face that then lies on the bed ("-x down" is "+x up").
_ORIENTATIONS: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("-x down", (1.0, 0.0, 0.0)),
    ("+x down", (-1.0, 0.0, 0.0)),
    ("-y down", (0.0, 1.0, 0.0)),
    ("+y down", (0.0, -1.0, 0.0)),
    ("-z down", (0.0, 0.0, 1.0)),
    ("+z down", (0.0, 0.0, -1.0)),
)

#: A face lies flat on the bed when its normal is within this angle (rad) of straight down...
_BED_ANGLE = 1e-6
#: ...and its lowest vertex is within this height (m) of the part's lowest point.
_BED_HEIGHT = 1e-9

#: Overhang areas that agree within this (m², or relative) tie; the build height decides.
_AREA_TIE_ABS = 1e-12
_AREA_TIE_REL = 1e-9
#: Build heights that agree within this (m) tie; the fixed order decides.
_HEIGHT_TIE = 1e-9

#: Ray origins start this fraction of the mesh scale inside the surface, so that the ray
#: does not find the surface it starts on. Far below trimesh's 1e-6 m "forward" slack,
#: which is why hits behind the origin are filtered here again.
_INWARD_OFFSET = 1e-9

#: Candidate (ray, triangle) pairs one ray call may hold at worst (every face a candidate
#: of every ray): about 0.4 GB in trimesh's narrow phase.
_PAIRS_PER_CALL = 1_000_000


@dataclass(frozen=True)
class PrintCheck:
    """Printability of one finger mesh (all lengths in the mesh frame, SI units)."""

    watertight: bool  # closed and consistently wound
    thinnest_wall: float  # m; the smallest wall thickness found (inf if none measured)
    thinnest_wall_at: tuple[float, float, float]  # m, the surface point it was found at (NaN: none)
    orientation: str  # the mesh-frame face on the bed, e.g. "-x down"
    up: tuple[float, float, float]  # (3,) unit build direction in the mesh frame
    overhang_area: float  # m², downward faces beyond the overhang angle, bed faces excluded
    overhang_fraction: float  # overhang_area / total surface area
    build_height: float  # m, the extent along ``up``
    volume: float  # m³
    mass: float  # kg, volume * density

    def as_dict(self) -> dict:
        """The check as plain values (bool, float, str, lists of float), SI units.

        Keys are the field names; tuples become lists so that ``yaml.safe_dump`` and
        ``json.dumps`` take the result as it is. An unmeasured ``thinnest_wall`` stays
        ``inf`` (YAML ``.inf``, JSON ``Infinity``), its point NaN.
        """
        document = asdict(self)
        document["watertight"] = bool(self.watertight)
        document["orientation"] = str(self.orientation)
        for key in ("thinnest_wall_at", "up"):
            document[key] = [float(value) for value in getattr(self, key)]
        for key in (
            "thinnest_wall",
            "overhang_area",
            "overhang_fraction",
            "build_height",
            "volume",
            "mass",
        ):
            document[key] = float(getattr(self, key))
        return document

    def problems(self, min_wall: float) -> list[str]:
        """Sentences for every check that fails, empty when the part is fine to print.

        Parameters
        ----------
        min_wall : float, m
            The thinnest wall the printer and material can make reliably.

        Returns
        -------
        problems : list of str
            At most one sentence each for an open surface, a wall below ``min_wall`` and
            overhangs. Overhangs are named once they amount to at least 1 mm² (as
            rounded in the message): below that, a slicer bridges them.
        """
        problems = []
        if not self.watertight:
            problems.append(
                "the mesh is not watertight (open edges or inconsistent winding): a slicer "
                "may fill it wrongly, and its volume and mass are unreliable"
            )
        if self.thinnest_wall < min_wall:
            x, y, z = (1e3 * value for value in self.thinnest_wall_at)
            problems.append(
                f"thinnest wall {1e3 * self.thinnest_wall:.2f} mm, below the "
                f"{1e3 * min_wall:g} mm minimum, at ({x:.2f}, {y:.2f}, {z:.2f}) mm"
            )
        if round(1e6 * self.overhang_area) >= 1:
            problems.append(
                f"overhangs of {1e6 * self.overhang_area:.0f} mm² when printed "
                f"{self.orientation}: supports are needed"
            )
        return problems

    def summary(self, name: str) -> str:
        """One line for the user, e.g. ``"left.stl: watertight, thinnest wall 3.00 mm,
        print -x down (build height 20.0 mm), overhangs 0 mm², 50.0 cm³, 50.5 g"``.

        Parameters
        ----------
        name : str
            What the line is about (the STL's file name).
        """
        closed = "watertight" if self.watertight else "NOT watertight"
        if math.isfinite(self.thinnest_wall):
            wall = f"thinnest wall {1e3 * self.thinnest_wall:.2f} mm"
        else:
            wall = "thinnest wall not measured"
        return (
            f"{name}: {closed}, {wall}, print {self.orientation} "
            f"(build height {1e3 * self.build_height:.1f} mm), "
            f"overhangs {1e6 * self.overhang_area:.0f} mm², "
            f"{1e6 * self.volume:.1f} cm³, {1e3 * self.mass:.1f} g"
        )


def check_printability(
    mesh: trimesh.Trimesh,
    density: float,
    *,
    n_samples: int = 2000,
    seed: int = 0,
    max_overhang_angle: float = math.radians(45.0),
) -> PrintCheck:
    """Run all printability checks on a finger mesh.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The finger, m, in any frame.
    density : float, kg/m³
        Density of the finger material (printed part, infill included).
    n_samples : int
        Random surface samples for the wall thickness, on top of every face centroid
        (see :func:`thinnest_wall`).
    seed : int
        Seed of those samples; the same mesh and seed give the same check bit for bit.
    max_overhang_angle : float, rad
        Steepest printable overhang, measured from vertical.

    Returns
    -------
    check : PrintCheck
        ``volume`` is ``abs(mesh.volume)``, meaningful only when ``watertight``.

    Raises
    ------
    ValueError
        If the mesh has no faces or ``density`` is not a positive finite number.
    """
    if not (np.isfinite(density) and density > 0):
        raise ValueError(f"density must be a positive number of kg/m³; got {density!r}")
    _require_faces(mesh)
    orientation, up, overhang_area = print_orientation(mesh, max_overhang_angle)
    wall, wall_at = thinnest_wall(mesh, n_samples=n_samples, seed=seed)
    heights = np.asarray(mesh.triangles, dtype=float) @ up
    total_area = float(mesh.area)
    # trimesh divides by the volume for the centre of mass: a flat or open mesh warns.
    with np.errstate(invalid="ignore", divide="ignore"):
        volume = abs(float(mesh.volume))
    return PrintCheck(
        watertight=bool(mesh.is_watertight and mesh.is_winding_consistent),
        thinnest_wall=float(wall),
        thinnest_wall_at=tuple(float(value) for value in wall_at),
        orientation=orientation,
        up=tuple(float(value) for value in up),
        overhang_area=float(overhang_area),
        overhang_fraction=float(overhang_area / total_area) if total_area > 0 else 0.0,
        build_height=float(heights.max() - heights.min()),
        volume=volume,
        mass=volume * float(density),
    )


def print_orientation(
    mesh: trimesh.Trimesh, max_overhang_angle: float = math.radians(45.0)
) -> tuple[str, np.ndarray, float]:
    """The axis-aligned print orientation with the least overhang.

    Of the six orientations that put a mesh-frame axis up or down, the one with the least
    overhang area: faces facing downward at more than ``max_overhang_angle`` from vertical
    (``normal · up < -sin(max_overhang_angle)``), except those lying on the bed (normal
    within 1e-6 rad of straight down, lowest vertex within 1e-9 m of the part's lowest
    point). Areas within 1e-12 m² or a relative 1e-9 of the smallest tie; among tied
    orientations the smaller build height wins (heights within 1e-9 m tie), then the fixed
    order "+x up" ("-x down"), "-x up" ("+x down"), "+y up" ("-y down"), "-y up"
    ("+y down"), "+z up" ("-z down"), "-z up" ("+z down").

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The part, m.
    max_overhang_angle : float, rad
        Steepest printable overhang, measured from vertical.

    Returns
    -------
    orientation : str
        The mesh-frame face that lies on the bed, e.g. "-x down".
    up : (3,) float
        The build direction in the mesh frame (unit vector; (1, 0, 0) for "-x down").
    overhang_area : float, m²
        The overhang area in that orientation.
    """
    _require_faces(mesh)
    triangles = np.asarray(mesh.triangles, dtype=float)
    areas = np.array(
        [_overhang_area(mesh, np.array(up), max_overhang_angle) for _, up in _ORIENTATIONS]
    )
    # ±axis orientations share one extent exactly (negation is exact in floating point).
    flat = triangles.reshape(-1, 3)
    heights = np.repeat(flat.max(axis=0) - flat.min(axis=0), 2)
    tied = areas <= areas.min() + max(_AREA_TIE_ABS, _AREA_TIE_REL * areas.min())
    lowest = heights[tied].min()
    best = int(np.flatnonzero(tied & (heights <= lowest + _HEIGHT_TIE))[0])
    name, up = _ORIENTATIONS[best]
    return name, np.array(up), float(areas[best])


def _overhang_area(
    mesh: trimesh.Trimesh, up: np.ndarray, max_overhang_angle: float = math.radians(45.0)
) -> float:
    """Area of the faces that need support when printed with ``up`` as build direction.

    A face overhangs when it faces downward at more than ``max_overhang_angle`` from
    vertical (``normal · up < -sin(max_overhang_angle)``), unless it lies on the bed:
    its normal within 1e-6 rad of straight down and its lowest vertex within 1e-9 m of
    the part's lowest point.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The part, m.
    up : (3,) float
        Unit build direction in the mesh frame.
    max_overhang_angle : float, rad

    Returns
    -------
    area : float, m²
    """
    up = np.asarray(up, dtype=float)
    facing = np.asarray(mesh.face_normals, dtype=float) @ up
    heights = np.asarray(mesh.triangles, dtype=float) @ up  # (n_faces, 3) vertex heights
    on_bed = (facing < -math.cos(_BED_ANGLE)) & (heights.min(axis=1) <= heights.min() + _BED_HEIGHT)
    hanging = (facing < -math.sin(max_overhang_angle)) & ~on_bed
    return float(np.asarray(mesh.area_faces, dtype=float)[hanging].sum())


def thinnest_wall(
    mesh: trimesh.Trimesh, *, n_samples: int = 2000, seed: int = 0
) -> tuple[float, np.ndarray]:
    """The thinnest wall of a solid, measured by rays cast inward from its surface.

    From each sample point a ray runs along the inward normal of its face; the wall
    there is the distance to the next surface crossing. The sample points are every
    face centroid plus ``n_samples`` area-weighted random surface points drawn with
    ``numpy.random.default_rng(seed)``, so the same mesh and seed give the same result
    bit for bit. Rays start ``1e-9 * mesh.scale`` inside the surface and hits on their
    own face or behind their origin are dropped; rays that hit nothing (an open mesh)
    are ignored. The rays go to trimesh's (pure numpy) ray intersector in batches of at
    most ``1e6 / n_faces`` rays, which bounds its memory to about 0.4 GB.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        A closed solid with outward normals, m.
    n_samples : int
        Random surface samples on top of the face centroids.
    seed : int

    Returns
    -------
    thickness : float, m
        The smallest wall found; ``inf`` if no ray hit the surface.
    at : (3,) float, m
        The surface point the thinnest wall was measured from (NaN if none).
    """
    _require_faces(mesh)
    if n_samples < 0:
        raise ValueError(f"n_samples must be >= 0; got {n_samples}")
    triangles = np.asarray(mesh.triangles, dtype=float)
    normals = np.asarray(mesh.face_normals, dtype=float)
    areas = np.asarray(mesh.area_faces, dtype=float)
    # Degenerate faces have no normal (trimesh gives zeros) and so no inward direction.
    usable = np.flatnonzero(np.linalg.norm(normals, axis=1) > 0.5)
    if len(usable) == 0:
        return math.inf, np.full(3, np.nan)

    rng = np.random.default_rng(seed)
    cumulative = np.cumsum(areas[usable])
    picks = np.searchsorted(cumulative, rng.random(n_samples) * cumulative[-1], side="right")
    sampled = usable[np.minimum(picks, len(usable) - 1)]
    u, v = rng.random((2, n_samples))
    # Reflect points of the parallelogram's far half back into the triangle: uniform.
    outside = u + v > 1.0
    u[outside], v[outside] = 1.0 - u[outside], 1.0 - v[outside]
    corner = triangles[sampled]
    random_points = (
        corner[:, 0]
        + u[:, None] * (corner[:, 1] - corner[:, 0])
        + v[:, None] * (corner[:, 2] - corner[:, 0])
    )

    faces = np.concatenate([usable, sampled])
    points = np.concatenate([triangles[usable].mean(axis=1), random_points])
    directions = -normals[faces]
    origins = points + _INWARD_OFFSET * float(mesh.scale) * directions

    # The pure-numpy intersector, named rather than taken from ``mesh.ray``: with embreex
    # installed that would be Embree, in float32, and walls would change with the machine.
    intersector = RayMeshIntersector(mesh)
    # Rays go in batches: trimesh's broad phase holds every candidate (ray, triangle) pair
    # of a call at once, ~400 B each and up to all faces per ray (one call for all rays
    # took 13 GB on a 20,000-face sphere); batches of bounded pairs are faster, too.
    batch = max(1, _PAIRS_PER_CALL // len(mesh.faces))
    best_wall, best_ray = math.inf, -1
    for start in range(0, len(points), batch):
        chunk = slice(start, start + batch)
        locations, index_ray, index_tri = intersector.intersects_location(
            origins[chunk], directions[chunk], multiple_hits=True
        )
        if len(index_ray) == 0:
            continue
        index_ray = index_ray + start
        forward = np.einsum("ij,ij->i", locations - origins[index_ray], directions[index_ray])
        # trimesh keeps hits up to 1e-6 m behind the origin, which would find the start face.
        keep = (forward > 0.0) & (index_tri != faces[index_ray])
        if not keep.any():
            continue
        rays = index_ray[keep]
        distances = np.einsum("ij,ij->i", locations[keep] - points[rays], directions[rays])
        # Ties go to the lowest ray index (trimesh returns hits in no fixed ray order), and
        # batches run in ray order: the result does not depend on the batch size.
        smallest = distances.min()
        if smallest < best_wall:
            best_wall, best_ray = float(smallest), int(rays[distances == smallest].min())
    if best_ray < 0:
        return math.inf, np.full(3, np.nan)
    return best_wall, points[best_ray].copy()


def _require_faces(mesh: trimesh.Trimesh) -> None:
    if len(mesh.faces) == 0:
        raise ValueError("the mesh has no faces: nothing to check for printing")
