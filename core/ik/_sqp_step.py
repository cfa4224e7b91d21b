"""One bounded SQP iteration of the optimization IK (paper eq. 2), compiled with casadi.

Each iteration solves the local quadratic program

    min_dq  1/2 dq' H dq + c' dq    s.t.  J dq = e (Costs 2, 3)    lb <= q + dq <= ub

in closed form on the set of free tendons (tendons a step would push past a bound are fixed
at that bound, in up to three passes), with a Levenberg-Marquardt regularization
mu = |e|² + 1e-10 of the constraint block so that unreachable targets and the twist a
continuum arm cannot make are met in the least-squares sense (best effort). Cost 1 drops the
constraint and minimizes w_p |e_p|² + w_o (0.1 m/rad · |e_o|)² instead (Gauss-Newton with
LM damping). The step is finally scaled into the trust region |dq|_inf <= radius.
"""

from __future__ import annotations

import functools
from typing import Literal

import casadi as ca

from core.errors import InvalidInput
from core.ik._residual import task_residual
from core.ik.types import ORIENTATION_LENGTH_SCALE
from core.robot import Robot
from core.targets import TargetKind

OptimizationCost = Literal["cost1", "cost2", "cost3"]

CURVATURE_PROXIMAL_WEIGHT = 1.0
"""rho of the proximal term rho/2 |dq|² in Cost 2 iterations. Cost 2 ignores the mean
extension of each module, so without it a step would slide along those cheap directions far
beyond where the linearized pose constraint holds; at a fixed point the term vanishes."""

_ACTIVE_SET_PASSES = 3


def curvature_hessian(n_modules: int) -> ca.DM:
    """H with 1/2 q' H q = Cost 2 = sum (l1-l2)² + (l1-l3)² + (l2-l3)² (block 2(3I - 11'))."""
    block = 2.0 * (3.0 * ca.DM.eye(3) - ca.DM.ones(3, 3))
    return ca.diagcat(*([block] * n_modules))


def _free_inverse(H: ca.SX | None, free: ca.SX) -> ca.SX:
    """Inverse of H restricted to the free variables, zero-padded (free is a 0/1 vector).

    ``H=None`` stands for the identity (Cost 3), whose restricted inverse is diag(free).
    """
    W = ca.diag(free)
    if H is None:
        return W
    M = W @ H @ W + ca.diag(1.0 - free)
    return W @ ca.solve(M, W) @ W


@functools.lru_cache(maxsize=64)
def sqp_step_function(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> ca.Function:
    """Compiled step (q, q_prev, p_des, R_des, params) -> packed output.

    params = [trust_radius (m), w_p, w_o]. The packed output is
    [q_next (3N); position_error; orientation_error; p (3); vec(R) (9)], the errors and
    pose taken at the *input* q.
    """
    t = task_residual(robot, kind)
    n = robot.n_tendons
    q = t.q
    q_prev = ca.SX.sym("q_prev", n)
    params = ca.SX.sym("params", 3)
    radius, w_p, w_o = params[0], params[1], params[2]
    lb = ca.DM(robot.tendon_lower.reshape(-1))
    ub = ca.DM(robot.tendon_upper.reshape(-1))
    e, J = t.e_scaled, t.J_scaled
    mu = ca.sumsqr(e) + 1e-10

    if cost == "cost1":
        wts = ca.vertcat(w_p, w_p, w_p, w_o, w_o, w_o)
        Wt = ca.diag(wts)
        H = J.T @ Wt @ J + (mu + 1e-6) * ca.SX.eye(n)
        c = -J.T @ Wt @ e
        equality = False
    elif cost == "cost2":
        Hc = curvature_hessian(robot.n_modules)
        H = ca.SX(Hc) + CURVATURE_PROXIMAL_WEIGHT * ca.SX.eye(n)
        c = Hc @ q
        equality = True
    elif cost == "cost3":
        H = None
        c = q - q_prev
        equality = True
    else:
        raise InvalidInput("cost", f"must be 'cost1', 'cost2' or 'cost3', got {cost!r}")

    free = ca.SX.ones(n, 1)
    dq_fixed = ca.SX.zeros(n, 1)
    dq = ca.SX.zeros(n, 1)
    for _ in range(_ACTIVE_SET_PASSES):
        P = _free_inverse(H, free)
        c_eff = c + (dq_fixed if H is None else H @ dq_fixed)
        if equality:
            r = e - J @ dq_fixed
            JPJ = J @ P @ J.T
            # Scale the regularization to H's metric so it damps Costs 2 and 3 alike.
            mu_h = mu * ca.trace(JPJ) / (ca.trace(J @ J.T) + 1e-12)
            S = JPJ + mu_h * ca.SX.eye(6)
            dq_free = -P @ c_eff + P @ J.T @ ca.solve(S, J @ P @ c_eff + r)
        else:
            dq_free = -P @ c_eff
        dq = dq_fixed + dq_free
        q_new = q + dq
        out = ca.logic_or(q_new < lb, q_new > ub)
        newly = ca.logic_and(out, free)
        dq_fixed = dq_fixed + newly * (ca.fmin(ca.fmax(q_new, lb), ub) - q)
        free = free * (1 - newly)
    scale = ca.fmin(1.0, radius / ca.fmax(ca.mmax(ca.fabs(dq)), 1e-300))
    q_next = ca.fmin(ca.fmax(q + scale * dq, lb), ub)
    packed = ca.vertcat(q_next, t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    return ca.Function("sqp_step", [q, q_prev, t.p_des, t.R_des, params], [packed], {"cse": True})


__all__ = ["ORIENTATION_LENGTH_SCALE", "OptimizationCost", "sqp_step_function"]
