"""Stage 1 of the Skin Model Shape (SMS) fingers: the (B, t) grid and the finger selection
(SMS paper §3.3, eqs. 1–4; docs/concepts.md, stage 1).

SMS paper §3.1–3.3: the worst-case mesh is the union of the nominal part and its
end-of-life variants; the SMS envelope is the union of the worst-case mesh under the
pose transforms within the uncertainty bounds (:mod:`gripopt.part_shaped.envelope`); a
grid over the finger width B and the immersion depth t is checked for contact area
(eqs. 1–2; the patches, :mod:`gripopt.part_shaped.patches`), gripper stroke, support
clearance and patch alignment; (B*, t*) minimises B² + t² (eq. 3); the rigid finger
thickness follows from a stiffness hierarchy (eq. 4; :mod:`gripopt.part_shaped.sizing`).

Everything is in SI units and in the TCP frame of docs/concepts.md: x = closing direction (the
left finger at -x closes towards +x), y = finger width direction, z = approach direction.
Meshes are trimesh; manifold3d does the booleans, and its ``status()`` is checked after
every one: a failed step raises :class:`SMSError` naming it, never a silent bad mesh
(:mod:`gripopt.part_shaped.sms_error`).

Decisions where the paper is silent (also in the functions' docstrings): grid checks run
in the order :data:`CONSTRAINTS` (stroke, support, area, alignment); a cell's ``reason``
is the first one violated, and every violation is kept as well. (The envelope's and the
patches' own decisions are in their modules.)
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import manifold3d
import numpy as np
import trimesh

from gripopt.part_shaped.patches import EnvelopeSlicer
from gripopt.part_shaped.sizing import finger_thickness, insert_stiffness, minimum_area
from gripopt.part_shaped.sms_error import SMSError

__all__ = [
    "CONSTRAINTS",
    "FeasibilityGrid",
    "SMSError",
    "Selection",
    "feasibility_grid",
    "select_fingers",
]

CONSTRAINTS: tuple[str, ...] = ("stroke", "support", "area", "alignment")
"""The grid constraints in the order they are checked; a cell's reason is the first one
it violates. Gripper kinematics come first (a finger that cannot be placed has no
contact to rate), area before alignment (the centroid of a too-small or empty patch
says nothing)."""

RELATIVE_TOLERANCE = 1e-9
"""Relative slack of the area comparison and of ties in B² + t² (float round-off, not
engineering tolerance: a cell exactly at Amin is feasible)."""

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
    slicer = EnvelopeSlicer(envelope, finger_z_range)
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
