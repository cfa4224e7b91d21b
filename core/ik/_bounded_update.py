"""The last part of every compiled IK step: the step scaled into the trust region, then
clipped to the tendon bounds."""

from __future__ import annotations

import casadi as ca

from core.robot import Robot


def bounded_update(robot: Robot, q: ca.SX, dq: ca.SX, radius: ca.SX) -> ca.SX:
    """q + s dq with s = min(1, radius / |dq|_inf) (radius in m), clipped to the bounds."""
    lb = ca.DM(robot.tendon_lower.reshape(-1))
    ub = ca.DM(robot.tendon_upper.reshape(-1))
    scale = ca.fmin(1.0, radius / ca.fmax(ca.mmax(ca.fabs(dq)), 1e-300))
    return ca.fmin(ca.fmax(q + scale * dq, lb), ub)
