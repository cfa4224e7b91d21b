"""Symbolic (casadi SX) constant-curvature kinematics of the whole arm.

Everything is written in the bending coordinates (S, u, v) with u = theta cos phi and
v = theta sin phi. The segment rotation is the exponential of the bending vector
omega = (-v, u, 0) (a rotation by theta about (-sin phi, cos phi, 0)), and the tip position is
``S * [f2(t) u, f2(t) v, f1(t)]`` with t = theta², f1 = sin(theta)/theta and
f2 = (1 - cos theta)/theta². Both f1 and f2 are entire functions of t; below a small t we use
their Taylor series, so values and derivatives are exact and finite at theta = 0.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca

from core.robot import Robot

_SERIES_BELOW = 1e-3  # theta² threshold; the 4-term series error is < 1e-17 there.


def _sinc_of_sq(t: ca.SX) -> ca.SX:
    """sin(sqrt t)/sqrt t, smooth for t >= 0."""
    series = 1.0 - t / 6.0 + t**2 / 120.0 - t**3 / 5040.0
    th = ca.sqrt(ca.fmax(t, _SERIES_BELOW))
    return ca.if_else(t < _SERIES_BELOW, series, ca.sin(th) / th)


def _versine_of_sq(t: ca.SX) -> ca.SX:
    """(1 - cos sqrt t)/t, smooth for t >= 0."""
    series = 0.5 - t / 24.0 + t**2 / 720.0 - t**3 / 40320.0
    ts = ca.fmax(t, _SERIES_BELOW)
    return ca.if_else(t < _SERIES_BELOW, series, (1.0 - ca.cos(ca.sqrt(ts))) / ts)


def _skew(w: ca.SX) -> ca.SX:
    return ca.vertcat(
        ca.horzcat(0, -w[2], w[1]),
        ca.horzcat(w[2], 0, -w[0]),
        ca.horzcat(-w[1], w[0], 0),
    )


def segment_sx(length: ca.SX, u: ca.SX, v: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Rotation (3x3) and position (3x1) of one module tip in the module base frame."""
    t = u**2 + v**2
    a = _sinc_of_sq(t)
    b = _versine_of_sq(t)
    K = _skew(ca.vertcat(-v, u, 0))
    R = ca.SX.eye(3) + a * K + b * (K @ K)
    p = length * ca.vertcat(b * u, b * v, a)
    return R, p


def _bending_sx(robot: Robot, q: ca.SX) -> list[tuple[ca.SX, ca.SX, ca.SX]]:
    """(S, u, v) per module from the flat tendon vector (paper A1.3, linear form)."""
    out = []
    for i, module in enumerate(robot.modules):
        l1, l2, l3 = q[3 * i], q[3 * i + 1], q[3 * i + 2]
        r = module.radius
        S = module.min_length + (l1 + l2 + l3) / 3.0
        u = (l2 + l3 - 2.0 * l1) / (3.0 * r)
        v = math.sqrt(3.0) * (l3 - l2) / (3.0 * r)
        out.append((S, u, v))
    return out


def vee(Omega: ca.SX) -> ca.SX:
    """The vector of a skew-symmetric 3x3 matrix."""
    return ca.vertcat(Omega[2, 1], Omega[0, 2], Omega[1, 0])


@dataclass(frozen=True)
class KinematicModel:
    """Compiled casadi functions for one robot. Built once per robot by :func:`kinematic_model`.

    Attributes:
        robot: The robot these functions describe.
        tip: q (3N) -> [p (3), R (3x3)] of the tip in the base frame.
        tip_jacobian: q -> [p, R, J (6 x 3N)]; J rows are linear velocity then angular
            velocity, both in the base frame.
        frames: q -> (4 x 4N) horizontally stacked T_base_module_i for i = 1..N.
        symbols: q (SX 3N), p (SX 3), R (SX 3x3) expressions, for building other functions.
    """

    robot: Robot
    tip: ca.Function
    tip_jacobian: ca.Function
    frames: ca.Function
    q: ca.SX
    p: ca.SX
    R: ca.SX
    J: ca.SX


def backbone_sx(robot: Robot, q: ca.SX, points_per_module: int) -> ca.SX:
    """Backbone points (3 x (N*M + 1)), base first, M equally spaced points per module."""
    R_acc = ca.SX.eye(3)
    p_acc = ca.SX.zeros(3, 1)
    cols = [p_acc]
    for S, u, v in _bending_sx(robot, q):
        for k in range(1, points_per_module + 1):
            s = k / points_per_module
            _, p_k = segment_sx(s * S, s * u, s * v)
            cols.append(p_acc + R_acc @ p_k)
        R_i, p_i = segment_sx(S, u, v)
        p_acc = p_acc + R_acc @ p_i
        R_acc = R_acc @ R_i
    return ca.horzcat(*cols)


@functools.lru_cache(maxsize=32)
def kinematic_model(robot: Robot) -> KinematicModel:
    """Build (and memoize) the casadi kinematics of ``robot``."""
    n = robot.n_tendons
    q = ca.SX.sym("q", n)
    R_acc = ca.SX.eye(3)
    p_acc = ca.SX.zeros(3, 1)
    frame_blocks = []
    for S, u, v in _bending_sx(robot, q):
        R_i, p_i = segment_sx(S, u, v)
        p_acc = p_acc + R_acc @ p_i
        R_acc = R_acc @ R_i
        frame_blocks.append(
            ca.vertcat(ca.horzcat(R_acc, p_acc), ca.horzcat(ca.SX.zeros(1, 3), ca.SX.ones(1, 1)))
        )
    p, R = p_acc, R_acc
    Jv = ca.jacobian(p, q)
    dR = ca.jacobian(ca.vec(R), q)
    Jw = ca.horzcat(*[vee(ca.reshape(dR[:, k], 3, 3) @ R.T) for k in range(n)])
    J = ca.vertcat(Jv, Jw)
    opts = {"cse": True}
    return KinematicModel(
        robot=robot,
        tip=ca.Function("tip", [q], [p, R], opts),
        tip_jacobian=ca.Function("tip_jacobian", [q], [p, R, J], opts),
        frames=ca.Function("frames", [q], [ca.horzcat(*frame_blocks)], opts),
        q=q,
        p=p,
        R=R,
        J=J,
    )


@functools.lru_cache(maxsize=64)
def backbone_function(robot: Robot, points_per_module: int) -> ca.Function:
    """q -> backbone points (3 x (N*M + 1)) as a memoized casadi function."""
    q = ca.SX.sym("q", robot.n_tendons)
    return ca.Function("backbone", [q], [backbone_sx(robot, q, points_per_module)], {"cse": True})
