"""Forward kinematics, backbone and Jacobian of the arm (paper A1.2, A1.4), numpy in/out."""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from core._symbolic import backbone_function, kinematic_model, segment_sx
from core.errors import InvalidInput
from core.robot import Robot


@functools.cache
def _segment_function() -> ca.Function:
    S, theta, phi = ca.SX.sym("S"), ca.SX.sym("theta"), ca.SX.sym("phi")
    R, p = segment_sx(S, theta * ca.cos(phi), theta * ca.sin(phi))
    return ca.Function("segment", [S, theta, phi], [R, p])


def segment_transform(length: float, theta: float, phi: float) -> NDArray[np.float64]:
    """T(s, theta, phi) of one module (paper A1.2), exact and smooth through theta = 0.

    Args:
        length: Arc length s (m).
        theta: Bending angle (rad).
        phi: Bending direction (rad).

    Returns:
        4x4 homogeneous transform of the module tip in its base frame.
    """
    if not np.all(np.isfinite([length, theta, phi])):
        raise InvalidInput("segment_transform", "length, theta and phi must be finite")
    R, p = _segment_function()(length, theta, phi)
    T = np.eye(4)
    T[:3, :3] = R.full()
    T[:3, 3] = p.full().ravel()
    return T


def _flat(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    return robot.check_tendons(tendons).reshape(-1)


def forward_kinematics(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """T_base_tip (4x4) from tendon extensions (N, 3) or (3N,) (m) (paper A1.4)."""
    p, R = kinematic_model(robot).tip(_flat(robot, tendons))
    T = np.eye(4)
    T[:3, :3] = R.full()
    T[:3, 3] = p.full().ravel()
    return T


def module_frames(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """T_base_module_i for i = 0..N, shape (N + 1, 4, 4); index 0 is the base (identity)."""
    blocks = kinematic_model(robot).frames(_flat(robot, tendons)).full()
    n = robot.n_modules
    frames = np.empty((n + 1, 4, 4))
    frames[0] = np.eye(4)
    frames[1:] = blocks.reshape(4, n, 4).transpose(1, 0, 2)
    return frames


def backbone_points(
    robot: Robot, tendons: ArrayLike, *, points_per_module: int = 10
) -> NDArray[np.float64]:
    """Backbone points in the base frame, shape (N * M + 1, 3), base first (m).

    Args:
        robot: The robot.
        tendons: Tendon extensions (N, 3) or (3N,) (m).
        points_per_module: M, equally spaced in arc length along each module.
    """
    if points_per_module < 1:
        raise InvalidInput("points_per_module", f"must be >= 1, got {points_per_module}")
    pts = backbone_function(robot, int(points_per_module))(_flat(robot, tendons))
    return np.asarray(pts.full()).T


def jacobian(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """Geometric Jacobian (6 x 3N) of the tip w.r.t. tendon extensions.

    Rows 0-2: d(tip position)/dl (m/m); rows 3-5: angular velocity in the base frame per unit
    tendon rate (rad/m). Exact (casadi automatic differentiation).
    """
    _, _, J = kinematic_model(robot).tip_jacobian(_flat(robot, tendons))
    return np.asarray(J.full())
