"""Skin Model Shape (SMS) envelope and the (B, t) finger selection (docs/concepts.md, stage 1).

SMS paper §3.1–3.3: the worst-case mesh is the union of the nominal part and its
end-of-life variants; the SMS envelope is the union of the worst-case mesh under the
pose transforms within the uncertainty bounds; a grid over the finger width B and the
immersion depth t is checked for contact area (eqs. 1–2), gripper stroke, support
clearance and patch alignment; (B*, t*) minimises B² + t² (eq. 3); the rigid finger
thickness follows from a stiffness hierarchy (eq. 4).

Everything is in SI units and in the TCP frame of docs/concepts.md: x = closing direction (the
left finger at -x closes towards +x), y = finger width direction, z = approach direction.
Meshes are trimesh; manifold3d does the booleans, and its ``status()`` is checked after
every one: a failed step raises :class:`SMSError` naming it, never a silent bad mesh.

Decisions where the paper is silent (also in the functions' docstrings):

- The factorial pose set gets the identity pose added (the nominal placement is one of
  the poses the envelope must hold; the union of the corner poses does not contain it).
- A finger dips from the part's first touch: the extreme point along ∓x is taken inside
  the finger's footprint (|y| ≤ B/2, z in the finger's z range), not over the whole part.
- Grid checks run in the order :data:`CONSTRAINTS` (stroke, support, area, alignment);
  a cell's ``reason`` is the first one violated, and every violation is kept as well.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import manifold3d
import numpy as np
import trimesh

from gripopt.common.errors import GripoptError
from gripopt.common.perturb import perturbations
from gripopt.common.poses import matrix_from_delta
from gripopt.geometry.mesh import from_manifold, to_manifold

__all__ = [
    "CONSTRAINTS",
    "FeasibilityGrid",
    "SMSError",
    "Selection",
    "check_variants_overlap",
    "contact_patches",
    "feasibility_grid",
    "finger_thickness",
    "insert_stiffness",
    "minimum_area",
    "pose_transforms",
    "select_fingers",
    "sms_envelope",
    "worst_case_mesh",
]

CONSTRAINTS: tuple[str, ...] = ("stroke", "support", "area", "alignment")
"""The grid constraints in the order they are checked; a cell's reason is the first one
it violates. Gripper kinematics come first (a finger that cannot be placed has no
contact to rate), area before alignment (the centroid of a too-small or empty patch
says nothing)."""

MIN_OVERLAP_FRACTION = 0.5
"""A variant must share at least this fraction of the smaller volume with the nominal."""

RELATIVE_TOLERANCE = 1e-9
"""Relative slack of the area comparison and of ties in B² + t² (float round-off, not
engineering tolerance: a cell exactly at Amin is feasible)."""

#: Length unit of the slicing frame, in m. manifold3d's cross-sections (Clipper2) round
#: coordinates to a fixed number of decimals, which in metres costs ~1e-6 of a patch
#: area; in micrometres the rounding is far below any engineering tolerance.
SLICE_UNIT = 1e-6

# Cyclic axis permutation (x, y, z) -> (y, z, x), scaled to SLICE_UNIT: the solid's y–z
# plane becomes manifold3d's x–y projection plane, and the old x (closing direction)
# becomes z. A cyclic permutation is a proper rotation, so the winding stays outward.
_YZX = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]) / SLICE_UNIT

_REMEDIES = {
    "stroke": "use a gripper with a larger stroke, narrow the B range (a wider finger "
    "meets a wider section of the part) or lower the t range (the rigid fingers meet "
    "when 2t reaches the part's x-extent)",
    "support": "end the finger above the clearance band (finger_z_range tip <= support_z "
    "- safety_offset: the fingers then dip into the part from their first touch above it), "
    "lower the t range, reduce the safety offset or grasp the part farther from the support",
    "area": "lower the holding force F_H, raise p_allow (an insert material rated for more "
    "pressure) or the friction estimate μ, widen the B range or raise the t range",
    "alignment": "widen the alignment tolerance, centre the grasp on the part or narrow "
    "the B range",
}


class SMSError(GripoptError, ValueError):
    """An SMS step failed: a boolean, an input in the wrong frame, an empty feasible set.

    ``grid`` holds the evaluated :class:`FeasibilityGrid` when the feasible set was empty
    (so the feasibility map can still be written), else ``None``.
    """

    def __init__(self, message: str, grid: FeasibilityGrid | None = None):
        super().__init__(message)
        self.grid = grid


# --------------------------------------------------------------------------------------
# manifold3d helpers: every result is checked


def _checked(solid: manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    status = solid.status()
    if status != manifold3d.Error.NoError:
        raise SMSError(f"SMS step '{step}' failed in manifold3d: {status.name}")
    return solid


def _solid(mesh: trimesh.Trimesh | manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    if isinstance(mesh, manifold3d.Manifold):
        return _checked(mesh, step)
    try:
        return to_manifold(mesh, step)
    except RuntimeError as error:
        raise SMSError(
            f"SMS step '{step}': the mesh is not a closed 2-manifold ({error})"
        ) from None


def _box(low: Sequence[float], high: Sequence[float]) -> manifold3d.Manifold:
    low, high = np.asarray(low, float), np.asarray(high, float)
    return manifold3d.Manifold.cube(tuple(high - low)).translate(tuple(low))


# --------------------------------------------------------------------------------------
# Envelope (SMS paper §3.1)


def worst_case_mesh(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Union of the nominal part and its variants (SMS paper §3.1, docs/concepts.md).

    Parameters
    ----------
    meshes : sequence of trimesh.Trimesh, m
        The nominal part first, then its variants, all closed and already in the
        TCP/grasp frame (see :func:`check_variants_overlap`).

    Returns
    -------
    worst_case : trimesh.Trimesh, m
        The overlay of all realisations: every point that is material in any of them.

    Raises
    ------
    SMSError
        If ``meshes`` is empty, a mesh is not a closed 2-manifold, or the union fails.
    """
    if len(meshes) == 0:
        raise SMSError("worst_case_mesh needs at least the nominal part, got no meshes")
    solids = [
        _solid(mesh, f"worst-case mesh: conversion of mesh {i}") for i, mesh in enumerate(meshes)
    ]
    union = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add)
    return from_manifold(_checked(union, "worst-case mesh: union of nominal and variants"))


def check_variants_overlap(
    nominal: trimesh.Trimesh,
    variants: Sequence[trimesh.Trimesh],
    min_fraction: float = MIN_OVERLAP_FRACTION,
) -> None:
    """Raise if a variant does not overlap the nominal part: it is then in another frame.

    A worn or damaged variant differs from the nominal part locally, so the two share
    most of their volume; a variant that shares less than ``min_fraction`` of the smaller
    volume was almost certainly exported in a different frame or unit.

    Parameters
    ----------
    nominal : trimesh.Trimesh, m
    variants : sequence of trimesh.Trimesh, m
        Numbered from 1 in messages, as in the trial sets (0 = the nominal part).
    min_fraction : float
        Least intersection volume / min(volume of nominal, volume of variant).

    Raises
    ------
    SMSError
        Naming the first variant that fails, with its overlap fraction.
    """
    nominal_solid = _solid(nominal, "variant overlap: conversion of the nominal part")
    nominal_volume = nominal_solid.volume()
    for i, variant in enumerate(variants, start=1):
        solid = _solid(variant, f"variant overlap: conversion of variant {i}")
        common = _checked(nominal_solid ^ solid, f"variant overlap: intersection with variant {i}")
        smaller = min(nominal_volume, solid.volume())
        fraction = common.volume() / smaller if smaller > 0 else 0.0
        if fraction < min_fraction:
            raise SMSError(
                f"variant {i} shares only {100 * fraction:.0f} % of its volume with the nominal "
                f"part (at least {100 * min_fraction:.0f} % expected): it is probably in a "
                "different frame or unit — export every variant in the nominal part's frame"
            )


def pose_transforms(
    bounds: np.ndarray, mode: str = "factorial", sweep_points: int = 11
) -> np.ndarray:
    """Pose transforms of the SMS envelope within the bounds (SMS paper §3.1, §4.3).

    The translations along x (closing direction: the compliant insert absorbs them) and
    z (approach: no change of the contact section) are left out, as in the paper; their
    bounds are ignored. The identity is always included — the factorial corners alone do
    not contain the nominal placement.

    Parameters
    ----------
    bounds : (6,) float
        Half-ranges of δ = (x, y, z, Rx, Ry, Rz), m and rad.
    mode : {"factorial", "sweep"}
        ``factorial``: every ±bound combination of the remaining axes (the paper's 2^4 =
        16 poses for y, Rx, Ry, Rz); ``sweep``: one axis at a time over ``sweep_points``
        values in [-bound, bound].
    sweep_points : int
        Values per axis for ``sweep``.

    Returns
    -------
    transforms : (k, 4, 4) float
        Homogeneous transforms (XYZ fixed-axis rotations,
        :func:`~gripopt.common.poses.matrix_from_delta`), the identity first, no duplicates.
    """
    bounds = np.array(bounds, dtype=float)
    if bounds.shape != (6,) or not np.all(np.isfinite(bounds)) or np.any(bounds < 0):
        raise SMSError(f"pose_transforms needs 6 finite bounds >= 0, got {bounds!r}")
    if mode not in ("factorial", "sweep"):
        raise SMSError(
            "The 'mode' parameter of pose_transforms must be 'factorial' or 'sweep'. "
            f"Got {mode!r} instead."
        )
    bounds[[0, 2]] = 0.0
    # The rng is unused by the deterministic generators.
    deltas = perturbations(mode, bounds, "uniform", 0, None, sweep_points)
    deltas = np.unique(np.vstack([np.zeros((1, 6)), deltas]), axis=0)
    # np.unique sorts; put the identity first again for readers of the pose list.
    deltas = deltas[np.argsort(np.any(deltas != 0, axis=1), kind="stable")]
    return np.stack([matrix_from_delta(delta) for delta in deltas])


def sms_envelope(worst_case: trimesh.Trimesh, transforms: np.ndarray) -> trimesh.Trimesh:
    """The SMS envelope: union of the worst-case mesh in every pose (SMS paper §3.1, Fig. 2b).

    Parameters
    ----------
    worst_case : trimesh.Trimesh, m
        From :func:`worst_case_mesh`, TCP frame.
    transforms : (k, 4, 4) float
        From :func:`pose_transforms`; applied to the part in the TCP frame.

    Returns
    -------
    envelope : trimesh.Trimesh, m
        Contains every posed copy (a conservative bound of the admissible surfaces at
        the sampled poses; between samples it is an approximation, as in the paper).

    Raises
    ------
    SMSError
        If the mesh is not a closed 2-manifold or the union fails.
    """
    transforms = np.asarray(transforms, dtype=float)
    if transforms.ndim != 3 or transforms.shape[1:] != (4, 4) or len(transforms) == 0:
        raise SMSError(f"sms_envelope needs (k, 4, 4) transforms, got shape {transforms.shape}")
    solid = _solid(worst_case, "SMS envelope: conversion of the worst-case mesh")
    posed = [
        _checked(solid.transform(np.ascontiguousarray(matrix[:3, :4])), f"SMS envelope: pose {i}")
        for i, matrix in enumerate(transforms)
    ]
    union = manifold3d.Manifold.batch_boolean(posed, manifold3d.OpType.Add)
    return from_manifold(_checked(union, "SMS envelope: union of the posed copies"))


# --------------------------------------------------------------------------------------
# Contact patches and the closed-form sizing (SMS paper §3.3)


def minimum_area(F_H: float, mu: float, p_allow: float) -> float:
    """Least contact area per side, m² (SMS paper, eq. 2): Amin = F_H / (2 μ p_allow).

    Parameters
    ----------
    F_H : float, N
        Required holding force.
    mu : float
        Friction coefficient insert–part (> 0).
    p_allow : float, Pa
        Allowable contact pressure of the compliant insert (> 0).
    """
    if not (mu > 0 and p_allow > 0 and F_H >= 0):
        raise SMSError(
            f"minimum_area needs F_H >= 0, mu > 0, p_allow > 0; got {F_H}, {mu}, {p_allow}"
        )
    return F_H / (2.0 * mu * p_allow)


def insert_stiffness(E_insert: float, A: float, b: float) -> float:
    """Insert stiffness k_insert = E_insert·A/b, N/m (SMS paper, eq. 4).

    Parameters
    ----------
    E_insert : float, Pa
        Young's modulus of the compliant insert.
    A : float, m²
        Contact area.
    b : float, m
        Insert thickness.
    """
    return E_insert * A / b


def finger_thickness(
    E_insert: float,
    A_star: float,
    b: float,
    L: float,
    E_finger: float,
    B_star: float,
    alpha: float = 2.0,
) -> float:
    """Least rigid-finger thickness H, m (SMS paper, eq. 4).

    The finger (cantilever, k_finger = 3 E_finger I / L³ with I = B* H³ / 12) and the
    insert (k_insert = E_insert A* / b) act as springs in series; the stiffness hierarchy
    k_finger = α k_insert keeps the compliance in the insert:
    H = L (α · 12 · k_insert / (3 E_finger B*))^(1/3). The total finger thickness along
    x is H + t* + b (:attr:`Selection.total_thickness`).

    Parameters
    ----------
    E_insert : float, Pa
    A_star : float, m²
        Contact area of the selected cell.
    b : float, m
        Insert thickness.
    L : float, m
        Finger length (cantilever from the coupling to the contact).
    E_finger : float, Pa
        Young's modulus of the rigid finger (as printed, e.g. gyroid infill).
    B_star : float, m
        Selected finger width.
    alpha : float
        Stiffness ratio k_finger / k_insert (2 in the paper).
    """
    k_insert = insert_stiffness(E_insert, A_star, b)
    return L * (alpha * 12.0 * k_insert / (3.0 * E_finger * B_star)) ** (1.0 / 3.0)


def _area_and_centroid(section: manifold3d.CrossSection) -> tuple[float, np.ndarray]:
    """Area and centroid of a cross-section (shoelace over its contours; holes are
    wound clockwise by manifold3d and subtract)."""
    area = 0.0
    moment = np.zeros(2)
    for contour in section.to_polygons():
        x, y = contour[:, 0], contour[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        area += 0.5 * cross.sum()
        moment += np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / 6.0
    if area <= 0:
        return 0.0, np.full(2, np.nan)
    return area, moment / area


@dataclass(frozen=True)
class _Patches:
    """The two patches of one (B, t) cell, in the TCP frame (y, z), SI units."""

    area_left: float
    area_right: float
    centroid_left: np.ndarray  # (2,) y, z
    centroid_right: np.ndarray  # (2,) y, z
    x_extent: float  # extent of the part in the swept footprint, along x (stroke check)
    z_reach: float  # largest z the fingers must reach to cover both patches (support check)


class _Slicer:
    """Cuts one envelope into footprints and immersion slabs, reusing the footprint per B.

    Works on the envelope with its axes permuted to (y, z, x) and scaled to
    :data:`SLICE_UNIT`, so that the y–z plane of the patches is manifold3d's projection
    plane; arguments and results are in metres.
    """

    def __init__(self, envelope: trimesh.Trimesh | manifold3d.Manifold, finger_z_range):
        solid = _solid(envelope, "contact patches: conversion of the envelope")
        if solid.is_empty():
            raise SMSError("contact patches: the envelope is empty")
        self.solid = _checked(solid.transform(_YZX), "contact patches: axis permutation")
        box = np.asarray(self.solid.bounding_box())
        # Cutting boxes reach well past the solid so that only their inner faces cut.
        margin = 1.0 + float(np.max(box[3:] - box[:3]))
        self.low = box[:3] - margin  # slicing frame: (y, z, x) in SLICE_UNIT
        self.high = box[3:] + margin
        z_base, z_tip = (float(v) for v in finger_z_range)
        if not z_base < z_tip:
            raise SMSError(
                "The 'finger_z_range' parameter must be (z_base, z_tip) with z_base < z_tip. "
                f"Got {finger_z_range!r} instead."
            )
        self.z_base = max(z_base / SLICE_UNIT, self.low[1])
        self.z_tip = min(z_tip / SLICE_UNIT, self.high[1])
        self._footprints: dict[float, tuple[manifold3d.Manifold, float]] = {}

    def _footprint(self, B: float) -> tuple[manifold3d.Manifold, float]:
        """The envelope inside |y| ≤ B/2 over the finger's z range, and the x-extent
        (m) of the envelope in the region the finger sweeps on its approach (z ≤ z_tip)."""
        if B not in self._footprints:
            half = 0.5 * B / SLICE_UNIT
            swept = _checked(
                self.solid
                ^ _box((-half, self.low[1], self.low[2]), (half, self.z_tip, self.high[2])),
                f"contact patches: swept footprint B={B:g} m",
            )
            x_extent = 0.0
            if not swept.is_empty():
                box = swept.bounding_box()
                x_extent = (box[5] - box[2]) * SLICE_UNIT
            region = _checked(
                swept ^ _box((-half, self.z_base, self.low[2]), (half, self.z_tip, self.high[2])),
                f"contact patches: footprint B={B:g} m",
            )
            self._footprints[B] = (region, x_extent)
        return self._footprints[B]

    def patches(self, B: float, t: float) -> _Patches:
        region, x_extent = self._footprint(B)
        if region.is_empty():
            nan = np.full(2, np.nan)
            return _Patches(0.0, 0.0, nan, nan, x_extent, -math.inf)
        box = region.bounding_box()
        x_min, x_max, depth = box[2], box[5], t / SLICE_UNIT
        results = []
        for side, low_x, high_x in (
            ("left", self.low[2], x_min + depth),
            ("right", x_max - depth, self.high[2]),
        ):
            slab = _checked(
                region
                ^ _box((self.low[0], self.low[1], low_x), (self.high[0], self.high[1], high_x)),
                f"contact patches: {side} immersion slab B={B:g} m, t={t:g} m",
            )
            if slab.is_empty():
                results.append((0.0, np.full(2, np.nan), -math.inf))
                continue
            area, centroid = _area_and_centroid(slab.project())
            results.append(
                (area * SLICE_UNIT**2, centroid * SLICE_UNIT, slab.bounding_box()[4] * SLICE_UNIT)
            )
        (area_l, centroid_l, reach_l), (area_r, centroid_r, reach_r) = results
        return _Patches(area_l, area_r, centroid_l, centroid_r, x_extent, max(reach_l, reach_r))


def contact_patches(
    envelope: trimesh.Trimesh | manifold3d.Manifold,
    B: float,
    t: float,
    finger_z_range: tuple[float, float] = (-math.inf, math.inf),
) -> tuple[float, float, np.ndarray, np.ndarray]:
    """Contact patches ΓL, ΓR of a finger pair of width B dipped t deep (SMS paper §3.3).

    Per side, the immersion region is the part of the envelope inside the finger's
    footprint (|y| ≤ B/2, z in ``finger_z_range``) within depth t of the footprint's
    extreme point along ∓x (left: x ≤ x_min + t; right: x ≥ x_max − t) — the finger
    dips from its first touch. The patch is the projection of that region onto the y–z
    plane: the area a finger face of width B pushed t deep touches.
    A(B, t) = min(|ΓL|, |ΓR|) (eq. 1).

    Parameters
    ----------
    envelope : trimesh.Trimesh or manifold3d.Manifold, m
        SMS envelope (or any closed part) in the TCP frame.
    B : float, m
        Finger width along y, centred on y = 0.
    t : float, m
        Immersion depth along x.
    finger_z_range : (float, float), m
        z of the finger base and tip in the TCP frame.

    Returns
    -------
    area_left, area_right : float, m²
    centroid_left, centroid_right : (2,) float, m
        (y, z) centroid of each patch; NaN for an empty patch.
    """
    patches = _Slicer(envelope, finger_z_range).patches(float(B), float(t))
    return patches.area_left, patches.area_right, patches.centroid_left, patches.centroid_right


# --------------------------------------------------------------------------------------
# The (B, t) grid and the selection (SMS paper §3.3, eqs. 1–4)


def _frozen(array) -> np.ndarray:
    array = np.array(array)
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class FeasibilityGrid:
    """Every (B, t) cell of the grid with its patches and why it is (in)feasible.

    Cells are ordered B-major (``B`` repeats each grid value ``len(grid_t)`` times).
    Arrays are read-only. Units SI (m, m²).
    """

    grid_B: np.ndarray  # (nB,) m
    grid_t: np.ndarray  # (nt,) m
    B: np.ndarray  # (n,) m
    t: np.ndarray  # (n,) m
    A: np.ndarray  # (n,) m², eq. 1
    area_left: np.ndarray  # (n,) m²
    area_right: np.ndarray  # (n,) m²
    centroid_left: np.ndarray  # (n, 2) m, (y, z)
    centroid_right: np.ndarray  # (n, 2) m, (y, z)
    x_extent: np.ndarray  # (n,) m, part x-extent in the finger's swept footprint
    z_reach: np.ndarray  # (n,) m, largest z of the immersion regions
    violations: np.ndarray  # (n, len(CONSTRAINTS)) bool, every constraint violated
    reasons: np.ndarray  # (n,) str, "feasible" or the first violated constraint
    Amin: float  # m², eq. 2

    @property
    def is_feasible(self) -> np.ndarray:
        """(n,) bool."""
        return self.reasons == "feasible"

    def counts(self) -> dict[str, int]:
        """Cells per reason, every reason listed (zeros included)."""
        return {
            reason: int(np.sum(self.reasons == reason)) for reason in ("feasible", *CONSTRAINTS)
        }


@dataclass(frozen=True, eq=False)
class Selection:
    """The stage-1 SMS finger: (B*, t*), its area and thickness, and the whole grid.

    Attributes
    ----------
    B, t : float, m
        Selected width and immersion depth (eq. 3).
    A : float, m²
        Contact area of the selected cell (eq. 1).
    Amin : float, m²
        Minimum area (eq. 2).
    k_insert : float, N/m
        Insert stiffness E_insert·A*/b.
    H : float, m
        Least rigid-finger thickness (eq. 4).
    total_thickness : float, m
        H + t* + b.
    grid : FeasibilityGrid
    inputs : mapping
        The constraint and sizing inputs (SI), read-only.
    """

    B: float
    t: float
    A: float
    Amin: float
    k_insert: float
    H: float
    total_thickness: float
    grid: FeasibilityGrid
    inputs: Mapping[str, object] = field(default_factory=dict)

    def counts(self) -> dict[str, int]:
        """Grid cells per reason."""
        return self.grid.counts()

    def to_document(self) -> dict:
        """A JSON-ready dict (``selection.json``): the choice, the inputs and every cell."""
        grid = self.grid

        def floats(array):
            # JSON has no NaN/inf: empty patches have no centroid, unreached z is null.
            return [None if not math.isfinite(v) else float(v) for v in np.ravel(array)]

        return {
            "units": "SI (m, m^2, N, Pa, N/m)",
            "selected": {
                "B": self.B,
                "t": self.t,
                "A": self.A,
                "Amin": self.Amin,
                "k_insert": self.k_insert,
                "H": self.H,
                "total_thickness": self.total_thickness,
            },
            "inputs": {
                key: (list(value) if isinstance(value, tuple) else value)
                for key, value in self.inputs.items()
            },
            "constraint_order": list(CONSTRAINTS),
            "counts": self.counts(),
            "grid": {"B": floats(grid.grid_B), "t": floats(grid.grid_t)},
            "cells": {
                "B": floats(grid.B),
                "t": floats(grid.t),
                "A": floats(grid.A),
                "area_left": floats(grid.area_left),
                "area_right": floats(grid.area_right),
                "centroid_left": [floats(row) for row in grid.centroid_left],
                "centroid_right": [floats(row) for row in grid.centroid_right],
                "x_extent": floats(grid.x_extent),
                "z_reach": floats(grid.z_reach),
                "reason": [str(reason) for reason in grid.reasons],
                "violations": {
                    name: [bool(v) for v in grid.violations[:, i]]
                    for i, name in enumerate(CONSTRAINTS)
                },
            },
        }


def feasibility_grid(
    envelope: trimesh.Trimesh | manifold3d.Manifold,
    grid_B: Sequence[float],
    grid_t: Sequence[float],
    *,
    F_H: float,
    mu: float,
    p_allow: float,
    stroke: float,
    support_z: float | None,
    safety_offset: float,
    finger_z_range: tuple[float, float],
    alignment_tolerance: float,
) -> FeasibilityGrid:
    """Evaluate every (B, t) cell against the constraints of the SMS paper §3.3.

    Constraints, checked in the order of :data:`CONSTRAINTS`:

    ``stroke``
        The jaws must realise both the open and the grasp position within the stroke:
        the envelope's x-extent inside the region the finger sweeps on its approach
        (|y| ≤ B/2, z ≤ finger tip) must not exceed ``stroke`` (the part fits between
        the open inner faces at ±stroke/2), and must exceed 2t (else the rigid fingers
        meet before the part is reached).
    ``support``
        The fingers must cover their patches yet clear the support plane by
        ``safety_offset``: the largest z of the two immersion regions must be at most
        ``support_z - safety_offset`` (the support lies at +z, docs/concepts.md; skipped when
        ``support_z`` is None). ``finger_z_range`` is the z range *available* to the
        finger; the finger is meant to end at the patches' reach (``z_reach``), not at
        the range's tip. To make the fingers stop short of the table instead, pass a
        range ending at ``support_z - safety_offset``: the patches are then cut there.
    ``area``
        A(B, t) = min(|ΓL|, |ΓR|) ≥ Amin = F_H / (2 μ p_allow) (eqs. 1–2).
    ``alignment``
        The (y, z) centroids of ΓL and ΓR lie within ``alignment_tolerance`` of each
        other (moment equilibrium of a symmetric pinch); an empty patch violates it.

    Parameters
    ----------
    envelope : trimesh.Trimesh or manifold3d.Manifold, m
        SMS envelope in the TCP frame.
    grid_B, grid_t : sequence of float, m
        Finger widths (> 0) and immersion depths (≥ 0) of the grid.
    F_H : float, N
    mu : float
    p_allow : float, Pa
    stroke : float, m
        Total opening of the two fingers.
    support_z : float or None, m
        TCP-frame z of the support plane (the part lies at z < support_z).
    safety_offset : float, m
        Clearance of the fingers to the support plane.
    finger_z_range : (float, float), m
        z of the finger base (coupling) and tip, TCP frame.
    alignment_tolerance : float, m

    Returns
    -------
    grid : FeasibilityGrid
    """
    grid_B = np.asarray(grid_B, dtype=float).ravel()
    grid_t = np.asarray(grid_t, dtype=float).ravel()
    if len(grid_B) == 0 or not np.all(grid_B > 0):
        raise SMSError(
            "The 'grid_B' parameter must be a non-empty list of widths > 0 m. "
            f"Got {grid_B.tolist()} instead."
        )
    if len(grid_t) == 0 or not np.all(grid_t >= 0):
        raise SMSError(
            "The 'grid_t' parameter must be a non-empty list of depths >= 0 m. "
            f"Got {grid_t.tolist()} instead."
        )
    Amin = minimum_area(F_H, mu, p_allow)
    slicer = _Slicer(envelope, finger_z_range)
    B_cells, t_cells = (array.ravel() for array in np.meshgrid(grid_B, grid_t, indexing="ij"))
    patches = [slicer.patches(B, t) for B, t in zip(B_cells, t_cells)]

    area_left = np.array([p.area_left for p in patches])
    area_right = np.array([p.area_right for p in patches])
    centroid_left = np.array([p.centroid_left for p in patches]).reshape(-1, 2)
    centroid_right = np.array([p.centroid_right for p in patches]).reshape(-1, 2)
    x_extent = np.array([p.x_extent for p in patches])
    z_reach = np.array([p.z_reach for p in patches])
    A = np.minimum(area_left, area_right)

    offset = np.linalg.norm(centroid_left - centroid_right, axis=1)
    violations = np.column_stack(
        [
            (x_extent > stroke) | (x_extent <= 2.0 * t_cells),
            np.zeros(len(A), bool) if support_z is None else z_reach > support_z - safety_offset,
            Amin * (1.0 - RELATIVE_TOLERANCE) > A,
            ~(offset <= alignment_tolerance),  # NaN (an empty patch) counts as misaligned
        ]
    )
    first = np.argmax(violations, axis=1)
    reasons = np.where(violations.any(axis=1), np.asarray(CONSTRAINTS)[first], "feasible")
    return FeasibilityGrid(
        grid_B=_frozen(grid_B),
        grid_t=_frozen(grid_t),
        B=_frozen(B_cells),
        t=_frozen(t_cells),
        A=_frozen(A),
        area_left=_frozen(area_left),
        area_right=_frozen(area_right),
        centroid_left=_frozen(centroid_left),
        centroid_right=_frozen(centroid_right),
        x_extent=_frozen(x_extent),
        z_reach=_frozen(z_reach),
        violations=_frozen(violations),
        reasons=_frozen(reasons.astype(str)),
        Amin=Amin,
    )


def _empty_set_message(grid: FeasibilityGrid) -> str:
    counts = grid.counts()
    n = len(grid.reasons)
    ranked = sorted(CONSTRAINTS, key=lambda name: -counts[name])
    dominant = ranked[0]
    removed = ", ".join(f"{name} {counts[name]}" for name in ranked if counts[name])
    best = int(np.argmax(grid.A))
    return (
        f"no (B, t) cell of the {len(grid.grid_B)}×{len(grid.grid_t)} grid is feasible "
        f"(cells removed by the first violated constraint: {removed} of {n}); "
        f"'{dominant}' removed the most — {_REMEDIES[dominant]}. Largest A on the grid: "
        f"{grid.A[best] * 1e6:.3g} mm² at B = {grid.B[best] * 1e3:.3g} mm, "
        f"t = {grid.t[best] * 1e3:.3g} mm (Amin = {grid.Amin * 1e6:.3g} mm²)"
    )


def select_fingers(
    envelope: trimesh.Trimesh | manifold3d.Manifold,
    grid_B: Sequence[float],
    grid_t: Sequence[float],
    *,
    F_H: float,
    mu: float,
    p_allow: float,
    stroke: float,
    support_z: float | None,
    safety_offset: float,
    finger_z_range: tuple[float, float],
    alignment_tolerance: float,
    E_insert: float,
    insert_thickness: float,
    E_finger: float,
    finger_length: float | None = None,
    alpha: float = 2.0,
) -> Selection:
    """Select (B*, t*) on a grid and size the finger (SMS paper §3.3, eqs. 1–4).

    (B*, t*) = argmin B² + t² over the feasible cells (eq. 3); cells whose B² + t² ties
    the minimum (to :data:`RELATIVE_TOLERANCE`) are resolved by the largest A. The
    constraints are those of :func:`feasibility_grid`.

    Parameters
    ----------
    envelope, grid_B, grid_t, F_H, mu, p_allow, stroke, support_z, safety_offset,
    finger_z_range, alignment_tolerance
        As in :func:`feasibility_grid`.
    E_insert : float, Pa
        Young's modulus of the compliant insert.
    insert_thickness : float, m
        Insert thickness b.
    E_finger : float, Pa
        Young's modulus of the rigid finger.
    finger_length : float or None, m
        Cantilever length L of eq. 4; None = the span of ``finger_z_range``.
    alpha : float
        Stiffness ratio k_finger / k_insert (eq. 4).

    Returns
    -------
    selection : Selection

    Raises
    ------
    SMSError
        If no cell is feasible: the message names the constraint that removed the most
        cells and what to relax; ``error.grid`` holds the evaluated grid.
    """
    grid = feasibility_grid(
        envelope,
        grid_B,
        grid_t,
        F_H=F_H,
        mu=mu,
        p_allow=p_allow,
        stroke=stroke,
        support_z=support_z,
        safety_offset=safety_offset,
        finger_z_range=finger_z_range,
        alignment_tolerance=alignment_tolerance,
    )
    feasible = np.flatnonzero(grid.is_feasible)
    if len(feasible) == 0:
        raise SMSError(_empty_set_message(grid), grid=grid)
    compactness = grid.B[feasible] ** 2 + grid.t[feasible] ** 2  # eq. 3
    tied = feasible[compactness <= compactness.min() * (1.0 + RELATIVE_TOLERANCE)]
    best = int(tied[np.argmax(grid.A[tied])])
    B, t, A = float(grid.B[best]), float(grid.t[best]), float(grid.A[best])
    if finger_length is None:
        finger_length = float(finger_z_range[1] - finger_z_range[0])
    k_insert = insert_stiffness(E_insert, A, insert_thickness)
    H = finger_thickness(E_insert, A, insert_thickness, finger_length, E_finger, B, alpha)
    inputs = {
        "F_H": F_H,
        "mu": mu,
        "p_allow": p_allow,
        "stroke": stroke,
        "support_z": support_z,
        "safety_offset": safety_offset,
        "finger_z_range": tuple(float(v) for v in finger_z_range),
        "alignment_tolerance": alignment_tolerance,
        "E_insert": E_insert,
        "insert_thickness": insert_thickness,
        "E_finger": E_finger,
        "finger_length": finger_length,
        "alpha": alpha,
    }
    return Selection(
        B=B,
        t=t,
        A=A,
        Amin=grid.Amin,
        k_insert=k_insert,
        H=H,
        total_thickness=H + t + insert_thickness,
        grid=grid,
        inputs=MappingProxyType(inputs),
    )
