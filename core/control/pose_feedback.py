"""Jacobian-based pose feedback on top of the IK feed-forward (paper "Feedback control", Fig. 6).

The paper multiplies the measured tip-pose error by the robot Jacobian to drive the error to
zero in configuration space. Here that correction is integrated into a tendon offset, so a
constant model error (radius errors, slack, gravity sag) is removed at steady state:

    e      = task error between the desired and the *measured* tip pose
    dq     = J^T (J J^T + lambda^2 I)^-1 K e          (damped least squares, paper A1.5)
    offset = clip(offset + dt * dq)                    (anti-windup: bounds and a limit)
    command = feed_forward + offset

J is evaluated on the model at the commanded tendons. For a position + axis target (the paper's
"end plate parallel to the ground") the orientation rows act on the tip axis only, so the
uncontrollable twist is never asked for. Pure numpy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.kinematics import jacobian
from core.robot import Robot
from core.rotations import axis_angle_between, rotation_vector
from core.targets import Target


@dataclass(frozen=True)
class FeedbackGains:
    """Gains of the pose feedback.

    Attributes:
        position_gain: Position error gain K_p (1/s): the error decays like exp(-K_p t).
        orientation_gain: Orientation error gain K_o (1/s).
        orientation_scale: Weight of 1 rad of orientation error against 1 m of position
            error in the least-squares step (m/rad).
        damping: Damping lambda of the least-squares step (m).
        max_offset: Largest correction per tendon (m).
    """

    position_gain: float = 3.0
    orientation_gain: float = 3.0
    orientation_scale: float = 0.1
    damping: float = 0.005
    max_offset: float = 0.02

    def __post_init__(self) -> None:
        for name in ("position_gain", "orientation_gain", "orientation_scale", "max_offset"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise InvalidInput(
                    "feedback gains", f"{name} must be a finite number > 0, got {value}"
                )
        if not math.isfinite(self.damping) or self.damping < 0:
            raise InvalidInput("feedback gains", f"damping must be >= 0, got {self.damping}")


def _transform(T: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = np.asarray(T, dtype=float)
    if arr.shape != (4, 4):
        raise InvalidInput(name, f"expected a 4x4 transform, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(name, "values must be finite (got NaN or inf)")
    return arr


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def pose_errors(T_base_tip: ArrayLike, target: Target) -> tuple[float, float]:
    """Position error (m) and orientation error (rad) of a tip pose against ``target``.

    The orientation error is the angle between tip axes for a position + axis target, the
    full rotation angle for a pose target and 0 for a position target.
    """
    T = _transform(T_base_tip, "T_base_tip")
    position_error = float(np.linalg.norm(target.position - T[:3, 3]))
    if target.kind == "pose":
        assert target.rotation is not None
        return position_error, float(np.linalg.norm(rotation_vector(target.rotation @ T[:3, :3].T)))
    if target.kind == "position_axis":
        assert target.axis is not None
        return position_error, axis_angle_between(T[:3, 2], target.axis)
    return position_error, 0.0


def task_error(
    T_base_tip: ArrayLike, target: Target, *, gains: FeedbackGains
) -> NDArray[np.float64]:
    """Gain-weighted task error K e: position rows (m/s), orientation rows (scaled, m/s)."""
    T = _transform(T_base_tip, "T_base_tip")
    rows = [gains.position_gain * (target.position - T[:3, 3])]
    if target.kind == "pose":
        assert target.rotation is not None
        e_rot = rotation_vector(target.rotation @ T[:3, :3].T)
        rows.append(gains.orientation_gain * gains.orientation_scale * e_rot)
    elif target.kind == "position_axis":
        assert target.axis is not None
        rows.append(gains.orientation_gain * gains.orientation_scale * (target.axis - T[:3, 2]))
    return np.concatenate(rows)


def task_jacobian(
    robot: Robot, tendons: ArrayLike, T_base_tip: ArrayLike, target: Target, *, gains: FeedbackGains
) -> NDArray[np.float64]:
    """Rows of the tip Jacobian matching :func:`task_error`, shape (3|6, 3N).

    Position rows are d(p)/dq; pose rows the angular velocity; position + axis rows
    d(z)/dq = -[z]x J_w with z the measured tip axis.
    """
    J = jacobian(robot, tendons)
    rows = [J[:3]]
    if target.kind == "pose":
        rows.append(gains.orientation_scale * J[3:])
    elif target.kind == "position_axis":
        z = _transform(T_base_tip, "T_base_tip")[:3, 2]
        rows.append(gains.orientation_scale * (-_skew(z) @ J[3:]))
    return np.vstack(rows)


def feedback_step(
    robot: Robot,
    *,
    feed_forward: ArrayLike,
    offset: ArrayLike,
    T_measured: ArrayLike,
    target: Target,
    dt: float,
    gains: FeedbackGains | None = None,
) -> NDArray[np.float64]:
    """One feedback update: the new tendon offset (N, 3) (m) to add to ``feed_forward``.

    Args:
        robot: The robot model the IK uses.
        feed_forward: IK tendons for ``target`` (N, 3) (m).
        offset: Current correction (N, 3) (m); zeros at the start.
        T_measured: Measured tip pose in the base frame (4, 4), e.g. from motion capture.
        target: The desired tip pose.
        dt: Time since the previous update (s), > 0.
        gains: Feedback gains.

    Returns:
        The updated offset, limited to ``gains.max_offset`` and so that
        ``feed_forward + offset`` stays inside the tendon bounds.

    Raises:
        ValueError: bad shapes, non-finite values, out-of-bound feed-forward or bad ``dt``.
    """
    gains = gains or FeedbackGains()
    if not math.isfinite(dt) or dt <= 0:
        raise InvalidInput("feedback_step", f"dt must be a finite number > 0, got {dt}")
    ff = robot.check_tendons(feed_forward, name="feed_forward")
    off = np.asarray(offset, dtype=float)
    if off.shape == (robot.n_tendons,):
        off = off.reshape(ff.shape)
    if off.shape != ff.shape:
        raise InvalidInput("offset", f"expected shape {ff.shape}, got {off.shape}")
    if not np.all(np.isfinite(off)):
        raise InvalidInput("offset", "values must be finite (got NaN or inf)")
    command = np.clip(ff + off, robot.tendon_lower, robot.tendon_upper)
    e = task_error(T_measured, target, gains=gains)
    J = task_jacobian(robot, command, T_measured, target, gains=gains)
    JJt = J @ J.T + gains.damping**2 * np.eye(J.shape[0])
    dq = J.T @ np.linalg.solve(JJt, e)
    new = np.clip(off + dt * dq.reshape(ff.shape), -gains.max_offset, gains.max_offset)
    return np.clip(ff + new, robot.tendon_lower, robot.tendon_upper) - ff
