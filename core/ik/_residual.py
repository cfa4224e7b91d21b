"""Task residuals of the three target kinds, as casadi expressions of the tendon vector.

The residual e = [e_p; e_o] is what the tip still has to move: e_p = p_desired - p (m) and
e_o the axis-angle vector (base frame, rad) rotating the current tip frame (pose targets) or
the current tip axis (position + axis targets) onto the desired one. ``J_task`` maps tendon
changes onto e's rows; for position + axis targets its orientation rows are projected
perpendicular to the tip axis (a twist does not move the axis).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca

from core._symbolic import kinematic_model, vee
from core.errors import InvalidInput
from core.ik.types import ORIENTATION_LENGTH_SCALE
from core.robot import Robot
from core.targets import TargetKind


def _ratio_angle_over_sin(s: ca.SX, c: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(angle, angle / s) for angle = atan2(s, c), smooth as s -> 0 with c > 0."""
    angle = ca.atan2(s, c)
    ratio = ca.if_else(s > 1e-7, angle / ca.fmax(s, 1e-7), 1.0 + angle**2 / 6.0)
    return angle, ratio


@dataclass(frozen=True)
class TaskResidual:
    """Symbolic residual of one target kind.

    Attributes:
        q: Tendon vector symbol (3N).
        p_des: Desired position symbol (3).
        R_des: Desired rotation symbol (3x3); only its third column is used for
            position + axis targets, none of it for position targets.
        e: Residual (6): [e_p (m); e_o (rad)].
        J: d(-e)/dq approximation (6 x 3N): the geometric Jacobian, projected for axis targets.
        position_error: |e_p| (m).
        orientation_error: |e_o| (rad).
        p: Tip position (3). R: Tip rotation (3x3).
    """

    q: ca.SX
    p_des: ca.SX
    R_des: ca.SX
    e: ca.SX
    J: ca.SX
    position_error: ca.SX
    orientation_error: ca.SX
    p: ca.SX
    R: ca.SX

    @property
    def e_scaled(self) -> ca.SX:
        """Residual with the orientation rows in metres (times 0.1 m/rad)."""
        return ca.vertcat(self.e[:3], ORIENTATION_LENGTH_SCALE * self.e[3:])

    @property
    def J_scaled(self) -> ca.SX:
        """Jacobian matching :attr:`e_scaled`."""
        return ca.vertcat(self.J[:3, :], ORIENTATION_LENGTH_SCALE * self.J[3:, :])


@functools.lru_cache(maxsize=64)
def task_residual(robot: Robot, kind: TargetKind) -> TaskResidual:
    """Build the residual of ``kind`` targets for ``robot`` (memoized)."""
    model = kinematic_model(robot)
    q, p, R, J = model.q, model.p, model.R, model.J
    p_des = ca.SX.sym("p_des", 3)
    R_des = ca.SX.sym("R_des", 3, 3)
    e_p = p_des - p
    Jv, Jw = J[:3, :], J[3:, :]
    if kind == "pose":
        w = 0.5 * vee(R_des @ R.T - R @ R_des.T)
        s = ca.sqrt(ca.sumsqr(w))
        c = 0.5 * (ca.trace(R_des @ R.T) - 1.0)
        angle, ratio = _ratio_angle_over_sin(s, c)
        e_o = w * ratio
        J_o = Jw
    elif kind == "position_axis":
        z, z_d = R[:, 2], R_des[:, 2]
        w = ca.cross(z, z_d)
        s = ca.sqrt(ca.sumsqr(w))
        angle, ratio = _ratio_angle_over_sin(s, ca.dot(z, z_d))
        e_o = w * ratio
        J_o = (ca.SX.eye(3) - z @ z.T) @ Jw
    elif kind == "position":
        angle = ca.SX(0.0)
        e_o = ca.SX.zeros(3, 1)
        J_o = ca.SX.zeros(3, robot.n_tendons)
    else:
        raise InvalidInput(
            "target kind", f"must be 'pose', 'position_axis' or 'position', got {kind}"
        )
    return TaskResidual(
        q=q,
        p_des=p_des,
        R_des=R_des,
        e=ca.vertcat(e_p, e_o),
        J=ca.vertcat(Jv, J_o),
        position_error=ca.sqrt(ca.sumsqr(e_p)),
        orientation_error=angle,
        p=p,
        R=R,
    )


@functools.lru_cache(maxsize=64)
def residual_function(robot: Robot, kind: TargetKind) -> ca.Function:
    """(q, p_des, R_des) -> packed [e (6); pos_err; ori_err; p (3); vec(R) (9); vec(J)]."""
    t = task_residual(robot, kind)
    packed = ca.vertcat(t.e, t.position_error, t.orientation_error, t.p, ca.vec(t.R), ca.vec(t.J))
    return ca.Function("residual", [t.q, t.p_des, t.R_des], [packed], {"cse": True})
