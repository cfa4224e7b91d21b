"""One bounded SQP iteration of the optimization IK (paper eq. 2), compiled with casadi.

Each iteration solves the local quadratic program

    min_dq  1/2 dq' H dq + c' dq    s.t.  J dq = e (Costs 2, 3)    lb <= q + dq <= ub

in closed form on the set of free tendons (tendons a step would push past a bound are fixed
at that bound, in up to three passes), with a Levenberg-Marquardt regularization
mu = |e|² + 1e-10 of the constraint block so that unreachable targets and the twist a
continuum arm cannot make are met in the least-squares sense (best effort). Cost 1 drops the
constraint and minimizes w_p |e_p|² + w_o (0.1 m/rad · |e_o|)² instead (Gauss-Newton with
LM damping). The step is finally scaled into the trust region |dq|_inf <= radius.

A pass that fixes no tendon leaves the next pass the same problem, whose dq it would
reproduce bit for bit; for Costs 1 and 3 the later passes are therefore separate kernels
behind conditional calls, run only after a pass that fixed a tendon (see
:func:`_skips_later_passes` for why not Cost 2).
"""

from __future__ import annotations

import functools
from typing import Literal

import casadi as ca

from core.errors import InvalidInput
from core.ik._bounded_update import bounded_update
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


def _local_problem(
    robot: Robot, cost: OptimizationCost, q: ca.SX, q_prev: ca.SX, e: ca.SX, J: ca.SX, params: ca.SX
) -> tuple[ca.SX | None, ca.SX, ca.SX, bool]:
    """(H (None: identity), c, mu, equality) of the local QP of ``cost`` at q."""
    n = robot.n_tendons
    w_p, w_o = params[1], params[2]
    mu = ca.sumsqr(e) + 1e-10
    if cost == "cost1":
        wts = ca.vertcat(w_p, w_p, w_p, w_o, w_o, w_o)
        Wt = ca.diag(wts)
        H = J.T @ Wt @ J + (mu + 1e-6) * ca.SX.eye(n)
        return H, -J.T @ Wt @ e, mu, False
    if cost == "cost2":
        Hc = curvature_hessian(robot.n_modules)
        H = ca.SX(Hc) + CURVATURE_PROXIMAL_WEIGHT * ca.SX.eye(n)
        return H, Hc @ q, mu, True
    if cost == "cost3":
        return None, q - q_prev, mu, True
    raise InvalidInput("cost", f"must be 'cost1', 'cost2' or 'cost3', got {cost!r}")


def _active_set_pass(
    robot: Robot,
    problem: tuple[ca.SX | None, ca.SX, ca.SX, bool],
    q: ca.SX,
    e: ca.SX,
    J: ca.SX,
    free: ca.SX,
    dq_fixed: ca.SX,
) -> tuple[ca.SX, ca.SX, ca.SX, ca.SX]:
    """One pass on the free tendons: (dq, free, dq_fixed, newly fixed) after it."""
    H, c, mu, equality = problem
    lb = ca.DM(robot.tendon_lower.reshape(-1))
    ub = ca.DM(robot.tendon_upper.reshape(-1))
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
    return dq, free * (1 - newly), dq_fixed, newly


def _skips_later_passes(cost: OptimizationCost) -> bool:
    """Whether the step runs active-set passes 2.. only when the pass before fixed a tendon.

    Not for Cost 2: its pass 1's P = (H_c + rho I)^-1 is a constant folded when the graph is
    built; a later pass on all tendons solves it at run time and rounds differently, so it
    is not pass 1 repeated and all passes run.
    """
    return cost != "cost2"


def _task_rows(kind: TargetKind) -> int:
    """Rows of e_scaled / J_scaled that are not identically zero (position targets: 3)."""
    return 3 if kind == "position" else 6


def _later_passes(robot: Robot, kind: TargetKind, cost: OptimizationCost, k: int) -> ca.Function:
    """(q, q_prev, e, J, params, dq, free, dq_fixed, newly) -> q_next, from the state after
    active-set pass k - 1: pass k runs only when pass k - 1 newly fixed a tendon (otherwise
    it would reproduce that pass's dq exactly, and so would every pass after it).

    e and J are the rows of e_scaled / J_scaled that are not identically zero; the rest are
    rebuilt as the same constant zeros, so the passes are the same expressions as pass 1's.
    """
    n, rows = robot.n_tendons, _task_rows(kind)
    q, q_prev = ca.SX.sym("q", n), ca.SX.sym("q_prev", n)
    e_in, J_in = ca.SX.sym("e", rows), ca.SX.sym("J", rows, n)
    params = ca.SX.sym("params", 3)
    dq, free, dq_fixed, newly = (ca.SX.sym(s, n) for s in ("dq", "free", "dq_fixed", "newly"))
    inputs = [q, q_prev, e_in, J_in, params, dq, free, dq_fixed, newly]
    e = ca.vertcat(e_in, ca.SX.zeros(6 - rows, 1))
    J = ca.vertcat(J_in, ca.SX.zeros(6 - rows, n))
    problem = _local_problem(robot, cost, q, q_prev, e, J, params)
    passed = _active_set_pass(robot, problem, q, e, J, free, dq_fixed)
    name = f"sqp_pass_{k}"
    keep = ca.Function(name + "_skip", inputs, [bounded_update(robot, q, dq, params[0])])
    if k == _ACTIVE_SET_PASSES:
        run = ca.Function(
            name, inputs, [bounded_update(robot, q, passed[0], params[0])], {"cse": True}
        )
    else:
        sx_pass = ca.Function(name, inputs, [ca.vertcat(*passed)], {"cse": True})
        later = _later_passes(robot, kind, cost, k + 1)
        m = [ca.MX.sym(f"x{i}", x.sparsity()) for i, x in enumerate(inputs)]
        packed = sx_pass(*m)
        state = [packed[i * n : (i + 1) * n] for i in range(4)]
        run = ca.Function(name + "_on", m, [later(*m[:5], *state)])
    switch = ca.Function.if_else(name + "_switch", run, keep)
    m = [ca.MX.sym(f"x{i}", x.sparsity()) for i, x in enumerate(inputs)]
    return ca.Function(name + "_if_needed", m, [switch(ca.mmax(m[-1]), *m)])


@functools.lru_cache(maxsize=64)
def sqp_step_function(robot: Robot, kind: TargetKind, cost: OptimizationCost) -> ca.Function:
    """Compiled step (q, q_prev, p_des, R_des, params) -> packed output.

    params = [trust_radius (m), w_p, w_o]. The packed output is
    [q_next (3N); position_error; orientation_error; p (3); vec(R) (9)], the errors and
    pose taken at the *input* q.
    """
    t = task_residual(robot, kind)
    n, rows = robot.n_tendons, _task_rows(kind)
    q = t.q
    q_prev = ca.SX.sym("q_prev", n)
    params = ca.SX.sym("params", 3)
    e, J = t.e_scaled, t.J_scaled
    problem = _local_problem(robot, cost, q, q_prev, e, J, params)
    first = _active_set_pass(robot, problem, q, e, J, ca.SX.ones(n, 1), ca.SX.zeros(n, 1))
    pose = ca.vertcat(t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    if not _skips_later_passes(cost):
        passed = first
        for _ in range(_ACTIVE_SET_PASSES - 1):
            passed = _active_set_pass(robot, problem, q, e, J, passed[1], passed[2])
        packed = ca.vertcat(bounded_update(robot, q, passed[0], params[0]), pose)
        return ca.Function(
            "sqp_step", [q, q_prev, t.p_des, t.R_des, params], [packed], {"cse": True}
        )
    # Pass 1 on all tendons (free = ones, constant-folded) in the task kernel; the later
    # passes as kernels behind conditionals on whether the pass before fixed a tendon.
    head = ca.Function(
        "sqp_pass_1",
        [q, q_prev, t.p_des, t.R_des, params],
        [ca.densify(e[:rows]), ca.densify(J[:rows, :]), ca.densify(ca.vertcat(*first)), pose],
        {"cse": True},
    )
    m = [
        ca.MX.sym(f"x{i}", x.sparsity())
        for i, x in enumerate((q, q_prev, t.p_des, t.R_des, params))
    ]
    e_m, J_m, packed, pose_m = head(*m)
    state = [packed[i * n : (i + 1) * n] for i in range(4)]
    q_next = _later_passes(robot, kind, cost, 2)(m[0], m[1], e_m, J_m, m[4], *state)
    return ca.Function("sqp_step", m, [ca.vertcat(q_next, pose_m)])


__all__ = ["ORIENTATION_LENGTH_SCALE", "OptimizationCost", "sqp_step_function"]
