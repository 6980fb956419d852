"""The part as the grasp planner sees it: its PCA frame and size, the surface points a
finger can touch (vertices and area-weighted samples), the kd-tree of facet normals, and
the approach and closing directions of the candidate grasps.

FGAFD paper, §III.A; the decisions (grid, directions, normals) are in the module docstring
of :mod:`gripopt.planning.grasps`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import cKDTree

__all__ = [
    "PartSurface",
    "grasp_directions",
    "part_surface",
    "principal_frame",
]

#: Roll steps about the approach axis: closing directions every 180° / N_ROLLS.
N_ROLLS = 6

#: Surface samples per cell area (cell = step × step), and their bounds.
SAMPLES_PER_CELL = 8
#: Surface samples per cell area (cell = step × step), and their bounds.
SAMPLES_PER_CELL = 8
SAMPLE_BOUNDS = (2_000, 100_000)

#: Points used for the exact (perturbed) closes: a random subset of the surface points.
MAX_EXACT_POINTS = 30_000


def principal_frame(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """PCA frame of a part's surface and its bounding box extents in that frame.

    FGAFD paper, §III.A: PCA over the facet centres. The centres are weighted by facet
    area so that the frame does not depend on how the surface is tessellated.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Part in metres.

    Returns
    -------
    frame : (4, 4) float
        Pose of the PCA frame in the mesh frame: origin at the area-weighted surface
        centroid, columns 0–2 the principal axes by decreasing variance, right-handed;
        each of the first two axes points so that its largest component is positive
        (a deterministic sign).
    extents : (3,) float, m
        Side lengths of the vertices' bounding box along the principal axes.
    """
    centres = mesh.triangles_center
    weights = mesh.area_faces / mesh.area_faces.sum()
    centroid = weights @ centres
    offsets = centres - centroid
    covariance = (offsets * weights[:, None]).T @ offsets
    _, vectors = np.linalg.eigh(covariance)
    axes = vectors[:, ::-1].copy()  # eigh sorts ascending; PCA wants the largest first
    for k in range(2):
        if axes[np.argmax(np.abs(axes[:, k])), k] < 0:
            axes[:, k] *= -1
    axes[:, 2] = np.cross(axes[:, 0], axes[:, 1])
    frame = np.eye(4)
    frame[:3, :3] = axes
    frame[:3, 3] = centroid
    projected = (mesh.vertices - centroid) @ axes
    return frame, projected.max(axis=0) - projected.min(axis=0)


@dataclass(frozen=True, eq=False)
class PartSurface:
    """The part as the planner sees it: points, the normal tree, centre and size."""

    points: np.ndarray  # (n, 3) m, vertices and surface samples, mesh frame
    exact_points: np.ndarray  # (k, 3) m, subset used by the exact closes
    tree: cKDTree  # over normal_points
    normals: np.ndarray  # (m, 3) facet normal of each point of the tree
    centre_of_mass: np.ndarray  # (3,) m
    size: float  # m, largest side of the PCA bounding box
    frame: np.ndarray  # (4, 4) PCA frame
    horizontal_covariance: np.ndarray  # (2, 2) m^2, of the surface projected on z = 0


def part_surface(mesh: trimesh.Trimesh, cell: float, rng: np.random.Generator) -> PartSurface:
    frame, extents = principal_frame(mesh)
    n_samples = int(np.clip(SAMPLES_PER_CELL * mesh.area / cell**2, *SAMPLE_BOUNDS))
    samples, face_index = trimesh.sample.sample_surface(mesh, n_samples, seed=rng)
    points = np.vstack([mesh.vertices, samples])
    # The paper's (facet centre, normal) pairs, densified with the samples (module doc).
    normal_points = np.vstack([mesh.triangles_center, samples])
    normals = np.vstack([mesh.face_normals, mesh.face_normals[face_index]])
    if len(points) > MAX_EXACT_POINTS:
        # Vertices first: they hold the sharp extremes a random subset would miss.
        keep = np.concatenate(
            [
                np.arange(min(len(mesh.vertices), MAX_EXACT_POINTS // 2)),
                len(mesh.vertices)
                + rng.choice(
                    n_samples,
                    MAX_EXACT_POINTS - min(len(mesh.vertices), MAX_EXACT_POINTS // 2),
                    replace=False,
                ),
            ]
        )
        exact_points = points[keep]
    else:
        exact_points = points
    centre = mesh.center_mass if mesh.is_volume else mesh.centroid
    weights = mesh.area_faces / mesh.area_faces.sum()
    flat = mesh.triangles_center[:, :2] - weights @ mesh.triangles_center[:, :2]
    return PartSurface(
        points=points,
        exact_points=exact_points,
        tree=cKDTree(normal_points),
        normals=normals,
        centre_of_mass=np.asarray(centre, float),
        size=float(extents.max()),
        frame=frame,
        horizontal_covariance=(flat * weights[:, None]).T @ flat,
    )


def grasp_directions(surface: PartSurface, support: bool) -> np.ndarray:
    """(k, 3, 3) rotations whose rows are the TCP axes (closing, width, approach) in the
    mesh frame — each is the rotation part of ``tcp_from_part``."""
    axes = surface.frame[:3, :3].T  # rows = principal axes
    pairs = []
    if support:
        down = np.array([0.0, 0.0, -1.0])
        # Horizontal principal axes: the PCA of the surface projected on the table.
        _, vectors = np.linalg.eigh(surface.horizontal_covariance)
        first = np.array([*vectors[:, 1], 0.0])
        pairs.append((down, first, np.cross(down, first)))
    else:
        for k in range(3):
            for sign in (1.0, -1.0):
                approach = sign * axes[k]
                first = axes[(k + 1) % 3]
                pairs.append((approach, first, np.cross(approach, first)))
    rotations = []
    for approach, first, second in pairs:
        for roll in np.arange(N_ROLLS) * (math.pi / N_ROLLS):
            closing = math.cos(roll) * first + math.sin(roll) * second
            width = np.cross(approach, closing)  # x × y = z: right-handed
            rotations.append(np.stack([closing, width, approach]))
    return np.array(rotations)
