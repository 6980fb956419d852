"""The kinematic close of a parallel-jaw grasp: two flat finger boxes moved along the
closing axis to first contact, with no dynamics and no simulator; the contact patches,
the rejections, and the contact quality and friction-cone angles of the result.

FGAFD paper, §III.A (eqs. 1–2). Two closes: on (y, z) cells over a whole grid of
candidates at once (the screening), and exactly on the surface points for given part
poses (the nominal and perturbed poses of the shortlist). Frames, rejections, normals,
quality and friction are described in the module docstring of
:mod:`gripopt.planning.grasps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import ndimage

from gripopt.planning.surface import PartSurface

__all__ = [
    "Jaws",
    "close_exactly",
    "cone_angles",
    "nominal_quality",
    "screen_cells",
    "wedge_angle",
]

#: m. Points this close to the extreme along x are touched by the flat finger face (the
#: contact patch): the finger pad's compliance and the print's flatness, roughly.
CONTACT_TOLERANCE = 2e-4

#: m. Open fingers keep this far from the part on each side, and fingertips this far
#: from the support plane.
CLEARANCE = 1e-3

#: m. The narrowest grasp: the two contact patches at least this far apart. Without it a
#: part far wider than the stroke was "grasped" at width 0 where one corner alone dipped
#: into the fingers' footprint (the two fingers closing on one point).
MIN_WIDTH = 1e-3


@dataclass(frozen=True)
class Jaws:
    stroke: float
    width: float  # B
    length: float  # L
    thickness: float
    tcp_offset: float

    @property
    def reach(self) -> float:
        """m, from the TCP to the fingertip along z."""
        return self.length - self.tcp_offset


def _extreme_per_cell(cells: np.ndarray, values: np.ndarray, n_cells: int, largest: bool):
    """Index of the point with the smallest (or largest) value in each cell, -1 if empty."""
    order = np.lexsort((-values if largest else values, cells))
    first = np.ones(len(order), bool)
    first[1:] = cells[order[1:]] != cells[order[:-1]]
    index = np.full(n_cells, -1)
    index[cells[order[first]]] = order[first]
    return index


def _window_reduce(padded: np.ndarray, window: tuple[int, int], reduce) -> np.ndarray:
    """Extreme of every ``window`` of a 2-D array (one axis at a time: separable)."""
    along_y = reduce(sliding_window_view(padded, window[0], axis=0), axis=-1)
    return reduce(sliding_window_view(along_y, window[1], axis=1), axis=-1)


def screen_cells(
    points: np.ndarray, rotation: np.ndarray, gripper: Jaws, support: bool, cell: float
):
    """Close the fingers at every grid position of one direction pair (cell resolution).

    Returns
    -------
    tcp : (m, 3) float, m
        TCP positions of the feasible candidates, in the direction pair's axes (the
        TCP frame's axes with the origin at the part's origin).
    quality_inputs : tuple
        (left, right) patch centroids (m, 3) in the same axes, for the nominal quality.
    n_candidates : int
    """
    local = points @ rotation.T  # (u, v, w): along closing, width, approach
    u, v, w = local.T
    low = local.min(axis=0)
    n_v = int(math.floor((v.max() - low[1]) / cell)) + 1
    n_w = int(math.floor((w.max() - low[2]) / cell)) + 1
    n_reach = int(math.ceil(gripper.reach / cell))
    iv = ((v - low[1]) / cell).astype(int)
    iw = ((w - low[2]) / cell).astype(int)
    flat = iv * n_w + iw
    n_cells = n_v * n_w
    left_index = _extreme_per_cell(flat, u, n_cells, largest=False).reshape(n_v, n_w)
    right_index = _extreme_per_cell(flat, u, n_cells, largest=True).reshape(n_v, n_w)
    is_occupied = left_index >= 0
    u_min = np.where(is_occupied, u[left_index], np.inf)
    u_max = np.where(is_occupied, u[right_index], -np.inf)

    # Footprints: cells whose centres are within B/2 of the finger centre (y) and between
    # base and tip (z). The tip of candidate j is at the top of cell j; j runs past the
    # part by the reach so the TCP itself also visits every cell. In the padded arrays
    # the window of candidate (i, j) starts at (i, j).
    k_width = int(math.floor(gripper.width / (2 * cell)))
    n_tips = n_w + n_reach
    k_length = max(1, min(int(round(gripper.length / cell)), n_tips))
    pad = ((k_width, k_width), (k_length - 1, n_reach))
    window = (2 * k_width + 1, k_length)
    u_min_padded = np.pad(u_min, pad, constant_values=np.inf)
    u_max_padded = np.pad(u_max, pad, constant_values=-np.inf)
    # Separable window extremes over every candidate at once.
    left = _window_reduce(u_min_padded, window, np.min)
    right = _window_reduce(u_max_padded, window, np.max)
    tips = low[2] + (np.arange(n_tips) + 1) * cell
    bases = tips - gripper.length
    # Lowest occupied z in each finger's width band: anything below the base is a
    # collision with the finger's approach path or the gripper body.
    column_low = np.where(
        is_occupied.any(axis=1), low[2] + cell * np.argmax(is_occupied, axis=1), np.inf
    )
    band_low = ndimage.minimum_filter1d(column_low, 2 * k_width + 1, mode="constant", cval=np.inf)
    is_feasible = np.isfinite(left) & (right - left <= gripper.stroke - 2 * CLEARANCE)
    is_feasible &= band_low[:, None] >= bases[None, :] - 1e-12
    # The grid visits tips inside the volume and TCPs inside it; the rest is dropped.
    is_tip_inside = tips <= w.max() + cell
    is_tcp_inside = (tips - gripper.reach >= low[2]) & (tips - gripper.reach <= w.max())
    is_visited = is_tip_inside | is_tcp_inside
    is_feasible &= is_visited[None, :]
    # Tips from which a finger covers the whole part along z all close alike: keep the
    # one whose TCP is nearest the part's middle (the others only repeat it).
    is_full = (np.arange(n_tips) >= n_w - 1) & (np.arange(n_tips) - k_length + 1 <= 0)
    if is_full.any():
        middle = 0.5 * (low[2] + w.max())
        best = np.flatnonzero(is_full)[np.argmin(np.abs(tips[is_full] - gripper.reach - middle))]
        is_full[best] = False
        is_feasible &= ~is_full[None, :]
    if support:
        is_feasible &= (tips <= w.max() - CLEARANCE + 1e-9)[None, :]  # 1e-9: round-off
    n_candidates = int(n_v * np.count_nonzero(is_visited))
    iy, jt = np.nonzero(is_feasible)
    if len(iy) == 0:
        return np.zeros((0, 3)), (np.zeros((0, 3)), np.zeros((0, 3))), n_candidates

    # Contact patches of the feasible candidates: the cells within the tolerance of the
    # window's extreme. The contact point is their centroid (x from the cells' extremes,
    # y and z from the cell centres: within half a cell, and averaged).
    v_offsets = (np.arange(window[0]) - k_width) * cell
    w_offsets = (np.arange(window[1]) - (window[1] - 1)) * cell  # up to the tip cell
    patches = []
    for padded, extreme, sign in ((u_min_padded, left, 1.0), (u_max_padded, right, -1.0)):
        views = sliding_window_view(padded, window)
        centroids = np.empty((len(iy), 3))
        # Chunks keep the gathered windows to ~10^6 cells.
        chunk = max(1, 1_000_000 // (window[0] * window[1]))
        for first in range(0, len(iy), chunk):
            rows, columns = iy[first : first + chunk], jt[first : first + chunk]
            values = views[rows, columns]
            bound = extreme[rows, columns]
            is_patch = sign * (values - bound[:, None, None]) <= CONTACT_TOLERANCE
            weights = is_patch / is_patch.sum(axis=(1, 2))[:, None, None]
            centroids[first : first + chunk] = np.column_stack(
                [
                    np.where(is_patch, values, 0.0).reshape(len(rows), -1).sum(axis=1)
                    / is_patch.sum(axis=(1, 2)),
                    low[1] + (rows + 0.5) * cell + weights.sum(axis=2) @ v_offsets,
                    low[2] + (columns + 0.5) * cell + weights.sum(axis=1) @ w_offsets,
                ]
            )
        patches.append(centroids)
    y_centres = low[1] + (iy + 0.5) * cell
    tcp = np.column_stack(
        [0.5 * (left[iy, jt] + right[iy, jt]), y_centres, tips[jt] - gripper.reach]
    )
    return tcp, tuple(patches), n_candidates


def nominal_quality(
    surface: PartSurface, rotation: np.ndarray, left: np.ndarray, right: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Quality of grasps given their contact points in direction-pair axes (eq. 1–2),
    and their (k, 2) cone angles (:func:`cone_angles`)."""
    closing = rotation[0]
    normals_left = surface.normals[surface.tree.query(left @ rotation)[1]]
    normals_right = surface.normals[surface.tree.query(right @ rotation)[1]]
    line = right - left
    length = np.linalg.norm(line, axis=1)
    antipodality = np.abs(line[:, 0]) / np.where(length > 0, length, 1.0)
    antipodality[length == 0] = 1.0
    quality = np.abs(normals_left @ closing) * np.abs(normals_right @ closing) * antipodality
    return quality, cone_angles(closing, normals_left, normals_right)


def cone_angles(
    closing: np.ndarray, normals_left: np.ndarray, normals_right: np.ndarray
) -> np.ndarray:
    """(k, 2) angles, rad, between the closing direction ((3,) or (k, 3), unit) and the
    face normal at the left and right contact (each (k, 3), unit, either orientation).

    The antipodal test of a parallel-jaw grasp: the flat fingers push along the closing
    direction, so the two pushes share that line, and a face takes a push only within
    its friction cone, atan μ about its normal. A grasp whose angles both lie within
    atan μ holds by friction alone; one beyond it at either contact is squeezed out
    (the wedge of a cone's flanks). (The line between the two patch centroids is no
    stand-in for it: on parallel faces of unequal extent the centroids sit off the
    closing axis, and that line would tilt where the pushes do not.)
    """
    angles = np.empty(np.shape(normals_left)[:-1] + (2,))
    for side, normals in enumerate((normals_left, normals_right)):
        cosine = np.abs(np.einsum("...i,...i->...", closing, normals))
        angles[..., side] = np.arccos(np.clip(cosine, 0.0, 1.0))
    return angles


def wedge_angle(normals_left: np.ndarray, normals_right: np.ndarray) -> np.ndarray:
    """Angle, rad, between the two faces under the fingers (0: parallel faces)."""
    cosine = np.abs(np.einsum("...i,...i->...", normals_left, normals_right))
    return np.arccos(np.clip(cosine, 0.0, 1.0))


def close_exactly(
    surface: PartSurface, tcp_from_parts: np.ndarray, gripper: Jaws, support: bool, friction: float
):
    """Close the fingers at given part poses on the points themselves.

    Parameters
    ----------
    tcp_from_parts : (k, 4, 4) float
        Part poses in the TCP frame; the fingers open symmetrically about x = 0.
    friction : float
        μ of the friction test.

    Returns
    -------
    quality : (k,) float
        Eq. 2 per pose; 0 where the close fails (no contact, collision, support) or the
        closing direction leaves a friction cone.
    contacts : (k, 2, 3) float, m
        Left and right contact points in the part's mesh frame (NaN where failed).
    width : (k,) float, m
    angles : (k, 2) float, rad
        Cone angles of the contacts (:func:`cone_angles`; NaN where the close failed).
    wedges : (k,) float, rad
        :func:`wedge_angle` of the faces (NaN where the close failed).
    """
    points = surface.exact_points
    local = points @ tcp_from_parts[:, :3, :3].transpose(0, 2, 1)
    local += tcp_from_parts[:, None, :3, 3]
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    tip = gripper.reach
    base = -gripper.tcp_offset
    in_band = np.abs(y) <= gripper.width / 2
    in_footprint = in_band & (z >= base) & (z <= tip)
    is_ok = in_footprint.any(axis=1)
    is_ok &= ~(in_band & (z < base)).any(axis=1)
    if support:
        is_ok &= z.max(axis=1) - CLEARANCE + 1e-9 >= tip  # 1e-9 m: round-off
    x_left = np.where(in_footprint, x, np.inf).min(axis=1)
    x_right = np.where(in_footprint, x, -np.inf).max(axis=1)
    # Symmetric open fingers: the part must clear both (the perturbation moves it).
    is_ok &= (x_left >= -gripper.stroke / 2) & (x_right <= gripper.stroke / 2)
    is_ok &= x_right - x_left >= MIN_WIDTH
    patch_left = (in_footprint & (x <= x_left[:, None] + CONTACT_TOLERANCE)).astype(float)
    patch_right = (in_footprint & (x >= x_right[:, None] - CONTACT_TOLERANCE)).astype(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        # Float matmuls: einsum over a bool operand takes a slow generic path.
        left = (patch_left[:, None, :] @ local)[:, 0] / patch_left.sum(1)[:, None]
        right = (patch_right[:, None, :] @ local)[:, 0] / patch_right.sum(1)[:, None]
    quality = np.zeros(len(tcp_from_parts))
    contacts = np.full((len(tcp_from_parts), 2, 3), np.nan)
    angles = np.full((len(tcp_from_parts), 2), np.nan)
    wedges = np.full(len(tcp_from_parts), np.nan)
    width = np.where(is_ok, x_right - x_left, np.nan)
    for k in np.flatnonzero(is_ok):
        # Back to the part frame for the normal lookup (a few poses: a plain loop).
        rotation = tcp_from_parts[k, :3, :3]
        offset = tcp_from_parts[k, :3, 3]
        in_part = (np.stack([left[k], right[k]]) - offset) @ rotation
        contacts[k] = in_part
        normals = surface.normals[surface.tree.query(in_part)[1]] @ rotation.T
        line = right[k] - left[k]
        length = np.linalg.norm(line)
        antipodality = abs(line[0]) / length if length > 0 else 1.0
        angles[k] = cone_angles(np.array([1.0, 0.0, 0.0]), normals[0], normals[1])
        wedges[k] = wedge_angle(normals[0], normals[1])
        inside = angles[k].max() <= math.atan(friction)
        quality[k] = abs(normals[0, 0]) * abs(normals[1, 0]) * antipodality * inside
    return quality, contacts, width, angles, wedges
