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


def vector_from_matrix(matrix: np.ndarray) -> np.ndarray:
    """(7,) ``[x y z qx qy qz qw]`` from a (4, 4) pose."""
    return np.concatenate([matrix[:3, 3], Rotation.from_matrix(matrix[:3, :3]).as_quat()])


def matrix_from_vector(vector: np.ndarray) -> np.ndarray:
    """(4, 4) pose from ``[x y z qx qy qz qw]``."""
    vector = np.asarray(vector, float)
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_quat(vector[3:]).as_matrix()
    matrix[:3, 3] = vector[:3]
    return matrix


def rotation_angle_between(a: np.ndarray, b: np.ndarray) -> float:
    """Angle (rad) of the rotation between the orientations of two (7,) poses."""
    relative = Rotation.from_quat(a[3:]).inv() * Rotation.from_quat(b[3:])
    return float(relative.magnitude())
