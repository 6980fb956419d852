"""Rigid poses as arrays: (4, 4) matrices and (7,) ``[x y z qx qy qz qw]`` vectors.

Rotations of perturbations and grasp poses are XYZ fixed-axis angles (roll about x,
then pitch about the fixed y, then yaw about the fixed z), i.e. scipy's ``"xyz"``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation


def matrix_from_xyz_angles(translation, angles) -> np.ndarray:
    """(4, 4) pose from a translation (m) and XYZ fixed-axis angles (rad)."""
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_euler("xyz", np.asarray(angles, float)).as_matrix()
    matrix[:3, 3] = translation
    return matrix


def matrix_from_delta(delta: np.ndarray) -> np.ndarray:
    """(4, 4) pose of a perturbation δ = (x, y, z, Rx, Ry, Rz), m and rad."""
    delta = np.asarray(delta, float)
    return matrix_from_xyz_angles(delta[:3], delta[3:])


def vectors_from_matrices(matrices: np.ndarray) -> np.ndarray:
    """(n, 7) ``[x y z qx qy qz qw]`` from (n, 4, 4) poses."""
    matrices = np.asarray(matrices, float)
    return np.concatenate(
        [matrices[:, :3, 3], Rotation.from_matrix(matrices[:, :3, :3]).as_quat()], axis=1
    )


def matrices_from_vectors(vectors: np.ndarray) -> np.ndarray:
    """(n, 4, 4) poses from (n, 7) ``[x y z qx qy qz qw]``."""
    vectors = np.asarray(vectors, float).reshape(-1, 7)
    matrices = np.zeros((len(vectors), 4, 4))
    matrices[:, 3, 3] = 1.0
    matrices[:, :3, :3] = Rotation.from_quat(vectors[:, 3:]).as_matrix()
    matrices[:, :3, 3] = vectors[:, :3]
    return matrices


def rotation_angles_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) angles (rad) of the rotations between the orientations of (n, 7) poses ``a``
    and ``b`` (``b`` may be one (7,) pose)."""
    a = np.asarray(a, float).reshape(-1, 7)
    b = np.broadcast_to(np.asarray(b, float), a.shape)
    return (Rotation.from_quat(a[:, 3:]).inv() * Rotation.from_quat(b[:, 3:])).magnitude()


# One pose at a time: the same arithmetic as the batches above, row for row (scipy's
# rotations treat one as a batch of one), so a batch and a loop agree bit for bit.


def vector_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """(7,) ``[x y z qx qy qz qw]`` from a (4, 4) pose."""
    return vectors_from_matrices(np.asarray(matrix, float)[None])[0]


def matrix_from_vector(vector: np.ndarray) -> np.ndarray:
    """(4, 4) pose from ``[x y z qx qy qz qw]``."""
    return matrices_from_vectors(vector)[0]


def rotation_angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) of the rotation between the orientations of two (7,) poses."""
    return float(rotation_angles_between(a, b)[0])
