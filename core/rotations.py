"""Small rotation helpers (axis-angle errors) on numpy arrays."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def rotation_vector(R: ArrayLike) -> NDArray[np.float64]:
    """Axis-angle vector (rad) of a rotation matrix, accurate near 0 and pi."""
    R = np.asarray(R, dtype=float)
    w = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = float(np.linalg.norm(w))
    c = 0.5 * (np.trace(R) - 1.0)
    angle = float(np.arctan2(s, c))
    if s > 1e-6:
        return w * (angle / s)
    if c > 0.0:  # near identity: angle ≈ s
        return w * (1.0 + angle**2 / 6.0)
    # Near pi: the axis is the dominant column of (R + I) / 2.
    B = 0.5 * (R + np.eye(3))
    k = int(np.argmax(np.diag(B)))
    axis = B[:, k] / np.sqrt(max(B[k, k], 1e-300))
    axis /= np.linalg.norm(axis)
    return axis * angle


def rotation_angle_between(R_a: ArrayLike, R_b: ArrayLike) -> float:
    """Angle (rad) of the rotation taking frame ``R_a`` to frame ``R_b``."""
    return float(np.linalg.norm(rotation_vector(np.asarray(R_b) @ np.asarray(R_a).T)))


def axis_angle_between(a: ArrayLike, b: ArrayLike) -> float:
    """Angle (rad) between two 3-vectors."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    return float(np.arctan2(np.linalg.norm(np.cross(a, b)), np.dot(a, b)))
