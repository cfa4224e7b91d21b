"""Tendon extensions <-> constant-curvature arc parameters (paper A1.3).

Module i has three tendons at angles sigma_j = 2 pi (j - 1) / 3 on radius r; ``l_j >= 0`` is
the extension beyond the minimum module length L0. The map to the *bending coordinates*
(e, u, v) = (mean extension, theta cos phi, theta sin phi) is linear, which is what makes the
kinematics exact and smooth through theta = 0; (S, theta, phi) are derived from it.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.robot import Robot

SIGMA = 2.0 * np.pi * np.arange(3) / 3.0
"""Tendon angles sigma_j around the module axis (rad)."""

_TENDONS_TO_BENDING = np.array(
    [[1.0, -2.0, 0.0], [1.0, 1.0, -np.sqrt(3.0)], [1.0, 1.0, np.sqrt(3.0)]]
)


def bending_coordinates(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """Per-module (e, u, v): mean extension (m) and bending vector theta·(cos phi, sin phi).

    Args:
        robot: The robot.
        tendons: Tendon extensions, shape (N, 3) or (3N,) (m).

    Returns:
        Array of shape (N, 3).
    """
    l = robot.check_tendons(tendons)
    r = robot.radii
    e = l.mean(axis=1)
    u = (l[:, 1] + l[:, 2] - 2.0 * l[:, 0]) / (3.0 * r)
    v = np.sqrt(3.0) * (l[:, 2] - l[:, 1]) / (3.0 * r)
    return np.stack([e, u, v], axis=1)


def arc_parameters(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """Arc parameters (S, theta, phi) per module from tendon extensions (paper A1.3).

    Args:
        robot: The robot.
        tendons: Tendon extensions, shape (N, 3) or (3N,) (m).

    Returns:
        Array (N, 3): arc length S (m), bending angle theta >= 0 (rad), bending direction
        phi in (-pi, pi] (rad; 0 when the module is straight).
    """
    return arc_parameters_unchecked(robot, robot.check_tendons(tendons))


def arc_parameters_unchecked(robot: Robot, tendons: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`arc_parameters` for tendons already known to be valid, shape (..., N, 3)."""
    # Columns: 3·mean extension, 3r·u and 3r·v (paper A1.3 in linear form).
    euv = tendons @ _TENDONS_TO_BENDING
    r3 = 3.0 * robot.radii
    u = euv[..., 1] / r3
    v = euv[..., 2] / r3
    arcs = np.empty(euv.shape)
    np.add(robot.min_lengths, euv[..., 0] / 3.0, out=arcs[..., 0])
    np.hypot(u, v, out=arcs[..., 1])
    np.arctan2(v, u, out=arcs[..., 2])
    return arcs


def tendons_from_arcs(robot: Robot, arcs: ArrayLike) -> NDArray[np.float64]:
    """Tendon extensions from arc parameters: ``l_j = S - L0 - r theta cos(phi - sigma_j)``.

    Args:
        robot: The robot.
        arcs: Shape (N, 3): S (m), theta (rad), phi (rad).

    Returns:
        Tendon extensions (N, 3) (m). They are *not* clipped: an arc the module cannot make
        gives extensions outside [0, Lmax - L0]; see :func:`arcs_within_bounds`.

    Raises:
        ValueError: wrong shape or non-finite values.
    """
    a = np.asarray(arcs, dtype=float)
    if a.shape != (robot.n_modules, 3):
        raise InvalidInput("arcs", f"expected shape ({robot.n_modules}, 3), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInput("arcs", "values must be finite (got NaN or inf)")
    ext = a[:, 0] - robot.min_lengths
    return ext[:, None] - (robot.radii * a[:, 1])[:, None] * np.cos(a[:, 2][:, None] - SIGMA)


def arcs_within_bounds(robot: Robot, arcs: ArrayLike, *, slack: float = 1e-9) -> bool:
    """Whether every module can make its arc with in-bound tendon extensions."""
    l = tendons_from_arcs(robot, arcs)
    return bool(np.all(l >= robot.tendon_lower - slack) and np.all(l <= robot.tendon_upper + slack))
