"""Small rotation helpers on numpy arrays: axis-angle errors, frames with a given z axis."""

from __future__ import annotations

import math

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


def frame_with_z(z: ArrayLike) -> NDArray[np.float64]:
    """A rotation (3, 3) whose z column is the unit vector ``z``; x is ``helper × z``
    normalized, with helper the base x axis (the y axis when ``z`` is near x).

    Bit for bit :func:`frames_with_z` of ``z`` in a batch: the norm is the same numpy dot
    product (numpy may use fused multiply-adds that plain float arithmetic would not).
    """
    zx, zy, zz = np.asarray(z, dtype=float).tolist()
    x0, x1, x2 = (0.0, -zz, zy) if abs(zx) < 0.9 else (zz, 0.0, -zx)
    x = np.array((x0, x1, x2))
    s = math.sqrt(x.dot(x))
    x0, x1, x2 = x0 / s, x1 / s, x2 / s
    return np.array(
        (
            (x0, zy * x2 - zz * x1, zx),
            (x1, zz * x0 - zx * x2, zy),
            (x2, zx * x1 - zy * x0, zz),
        )
    )


def frames_with_z(z: ArrayLike) -> NDArray[np.float64]:
    """:func:`frame_with_z` of each row of ``z`` (B, 3) -> (B, 3, 3), vectorized and bit for
    bit the same (the norms are the same dot products, :func:`numpy.vecdot`)."""
    z = np.asarray(z, dtype=float)
    zx, zy, zz = z[:, 0], z[:, 1], z[:, 2]
    near_x = np.abs(zx) >= 0.9
    zero = np.zeros_like(zx)
    x = np.stack(
        [np.where(near_x, zz, zero), np.where(near_x, zero, -zz), np.where(near_x, -zx, zy)],
        axis=1,
    )
    x /= np.sqrt(np.vecdot(x, x))[:, None]
    y = np.stack(
        [
            zy * x[:, 2] - zz * x[:, 1],
            zz * x[:, 0] - zx * x[:, 2],
            zx * x[:, 1] - zy * x[:, 0],
        ],
        axis=1,
    )
    return np.stack([x, y, z], axis=2)
