"""The contact patches of an SMS finger pair (SMS paper §3.3, eq. 1): for a finger width B
and an immersion depth t, the part of the envelope each finger dips into, projected
onto the y–z plane; A(B, t) is the smaller of the two areas.

The envelope is sliced once per (B, t) grid (:class:`EnvelopeSlicer`) in a frame scaled to
:data:`SLICE_UNIT`. One decision where the paper is silent: a finger dips from the part's
first touch, the extreme point along ∓x taken inside the finger's footprint
(|y| ≤ B/2, z in the finger's z range), not over the whole part.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d
import numpy as np
import trimesh

from gripopt.geometry.mesh import box_solid
from gripopt.part_shaped.sms_error import SMSError, checked, checked_solid

__all__ = ["EnvelopeSlicer", "contact_patches"]

#: Length unit of the slicing frame, in m. manifold3d's cross-sections (Clipper2) round
#: coordinates to a fixed number of decimals, which in metres costs ~1e-6 of a patch
#: area; in micrometres the rounding is far below any engineering tolerance.
SLICE_UNIT = 1e-6

# Cyclic axis permutation (x, y, z) -> (y, z, x), scaled to SLICE_UNIT: the solid's y–z
# plane becomes manifold3d's x–y projection plane, and the old x (closing direction)
# becomes z. A cyclic permutation is a proper rotation, so the winding stays outward.
_YZX = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]]) / SLICE_UNIT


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


class EnvelopeSlicer:
    """Cuts one envelope into footprints and immersion slabs, reusing the footprint per B.

    Works on the envelope with its axes permuted to (y, z, x) and scaled to
    :data:`SLICE_UNIT`, so that the y–z plane of the patches is manifold3d's projection
    plane; arguments and results are in metres.
    """

    def __init__(self, envelope: trimesh.Trimesh | manifold3d.Manifold, finger_z_range):
        solid = checked_solid(envelope, "contact patches: conversion of the envelope")
        if solid.is_empty():
            raise SMSError("contact patches: the envelope is empty")
        self.solid = checked(solid.transform(_YZX), "contact patches: axis permutation")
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
            swept = checked(
                self.solid
                ^ box_solid((-half, self.low[1], self.low[2]), (half, self.z_tip, self.high[2])),
                f"contact patches: swept footprint B={B:g} m",
            )
            x_extent = 0.0
            if not swept.is_empty():
                box = swept.bounding_box()
                x_extent = (box[5] - box[2]) * SLICE_UNIT
            region = checked(
                swept
                ^ box_solid((-half, self.z_base, self.low[2]), (half, self.z_tip, self.high[2])),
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
            slab = checked(
                region
                ^ box_solid(
                    (self.low[0], self.low[1], low_x), (self.high[0], self.high[1], high_x)
                ),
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
    patches = EnvelopeSlicer(envelope, finger_z_range).patches(float(B), float(t))
    return patches.area_left, patches.area_right, patches.centroid_left, patches.centroid_right
