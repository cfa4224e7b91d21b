"""One damped least-squares iteration (paper eq. 1) with Chiaverini's variable damping (A1.5),
compiled with casadi.

    dq = J' (J J' + lambda² I)^-1 e,   lambda² = 0 if sigma_min > eps,
                                       else (1 - (sigma_min / eps)²) lambda_max²

sigma_min² is the smallest eigenvalue of J J', found by unrolled cyclic Jacobi sweeps (exact
to machine precision for these 3x3 to 6x6 matrices). Position + axis targets use the 5 task
rows [e_p; x_d·e_o; y_d·e_o] so that J J' has full rank away from true singularities. Tendons
at a bound that the step pushes further out are frozen and the step is redone without them
(only when a tendon is blocked: with none, the redone solve would be the first one, bit for
bit); the step is then scaled into the trust region and clipped to the bounds.

The Jacobi sweeps (dozens of atan2/cos/sin) only run when they can matter: a Cholesky-style
test first checks that J J' - (1 + 1e-4) eps² I is positive definite, i.e. that sigma_min is
certainly above eps, where lambda is 0 whatever the sweeps would find; the step is then the
same, bit for bit, as with the sweeps, at a fraction of the cost.
"""

from __future__ import annotations

import functools

import casadi as ca

from core.ik._bounded_update import bounded_update
from core.ik._residual import task_residual
from core.robot import Robot
from core.targets import TASK_DOF, TargetKind

_JACOBI_SWEEPS = 6


def smallest_eigenvalue_sx(A: ca.SX) -> ca.SX:
    """Smallest eigenvalue of a small symmetric SX matrix (cyclic Jacobi, fixed sweeps)."""
    m = A.shape[0]
    a = [[A[i, j] for j in range(m)] for i in range(m)]
    for _ in range(_JACOBI_SWEEPS):
        for p in range(m - 1):
            for q in range(p + 1, m):
                apq = a[p][q]
                theta = 0.5 * ca.atan2(2.0 * apq, a[q][q] - a[p][p])
                c, s = ca.cos(theta), ca.sin(theta)
                for k in range(m):
                    if k in (p, q):
                        continue
                    akp, akq = a[k][p], a[k][q]
                    a[k][p] = a[p][k] = c * akp - s * akq
                    a[k][q] = a[q][k] = s * akp + c * akq
                app, aqq = a[p][p], a[q][q]
                a[p][p] = c * c * app - 2.0 * s * c * apq + s * s * aqq
                a[q][q] = s * s * app + 2.0 * s * c * apq + c * c * aqq
                a[p][q] = a[q][p] = ca.SX(0.0)
    smallest = a[0][0]
    for i in range(1, m):
        smallest = ca.fmin(smallest, a[i][i])
    return smallest


_UNDAMPED_MARGIN = 1.0 + 1e-4
"""sigma_min² must exceed eps² by this factor for the quick test to skip the sweeps: far more
than the rounding of either test, so both always agree there."""


def shifted_positive_definite_sx(A: ca.SX, shift: ca.SX) -> ca.SX:
    """1 where the small symmetric A - shift·I is positive definite (all LDL' pivots > 0)."""
    m = A.shape[0]
    L = [[ca.SX(0.0)] * m for _ in range(m)]
    d: list[ca.SX] = []
    ok = ca.SX(1.0)
    for j in range(m):
        dj = A[j, j] - shift
        for k in range(j):
            dj = dj - L[j][k] * L[j][k] * d[k]
        d.append(dj)
        ok = ca.logic_and(ok, dj > 0)
        for i in range(j + 1, m):
            lij = A[i, j]
            for k in range(j):
                lij = lij - L[i][k] * L[j][k] * d[k]
            L[i][j] = lij / dj
    return ok


@functools.lru_cache(maxsize=64)
def dls_step_function(robot: Robot, kind: TargetKind, *, fixed: bool) -> ca.Function:
    """Compiled step (q, p_des, R_des, params) -> [q_next; pos_err; ori_err; p; vec(R)].

    params = [trust_radius (m), eps, lambda_max, fixed_lambda]; ``fixed`` selects the
    fixed-damping variant (lambda = fixed_lambda always).
    """
    t = task_residual(robot, kind)
    q, R_des = t.q, t.R_des
    params = ca.SX.sym("params", 4)
    if kind == "position":
        e, J = t.e[:3], t.J[:3, :]
    elif kind == "position_axis":
        B = ca.horzcat(R_des[:, 0], R_des[:, 1]).T  # tangent plane of the desired axis
        e = ca.vertcat(t.e[:3], B @ t.e[3:])
        J = ca.vertcat(t.J[:3, :], B @ t.J[3:, :])
    else:
        e, J = t.e, t.J
    assert J.shape[0] == TASK_DOF[kind]
    pose = ca.vertcat(t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    redo = _redo_if_blocked(robot, e.sparsity(), J.sparsity())
    qm = ca.MX.sym("q", q.sparsity())
    pm = ca.MX.sym("p_des", 3)
    Rm = ca.MX.sym("R_des", 3, 3)
    parm = ca.MX.sym("params", 4)
    if fixed:
        lam2 = params[3] ** 2
        dq, blocked = _first_solve(robot, q, e, J, lam2)
        head = ca.Function(
            "dls_first",
            [q, t.p_des, R_des, params],
            [e, J, lam2, dq, blocked, pose],
            {"cse": True},
        )
        e_m, J_m, lam2_m, dq_m, blocked_m, pose_m = head(qm, pm, Rm, parm)
        q_next_m = redo(qm, e_m, J_m, lam2_m, parm, dq_m, blocked_m)
        return ca.Function("dls_step", [qm, pm, Rm, parm], [ca.vertcat(q_next_m, pose_m)])

    # Variable damping: the task, the damping (sweeps only where needed) and the update as
    # kernels joined by conditional calls.
    task = ca.Function("dls_task", [q, t.p_des, R_des], [e, J, pose], {"cse": True})
    J_in = ca.SX.sym("J", J.sparsity())
    e_in = ca.SX.sym("e", e.sparsity())
    q_in = ca.SX.sym("q", q.sparsity())
    lam2_in = ca.SX.sym("lam2")
    p_in = ca.SX.sym("params", 4)
    eps, lam_max = p_in[1], p_in[2]
    A = J_in @ J_in.T
    clear = ca.Function(
        "dls_clear",
        [J_in, p_in],
        [shifted_positive_definite_sx(A, eps * eps * _UNDAMPED_MARGIN)],
        {"cse": True},
    )
    s_min = ca.sqrt(ca.fmax(smallest_eigenvalue_sx(A), 0.0))
    lam2 = ca.if_else(s_min > eps, 0.0, (1.0 - (s_min / eps) ** 2) * lam_max**2)
    swept = ca.Function("dls_lambda2", [J_in, p_in], [ca.densify(lam2)], {"cse": True})
    undamped = ca.Function("dls_undamped", [J_in, p_in], [ca.densify(ca.SX(0.0))])
    damping = ca.Function.if_else("dls_damping", undamped, swept)
    first = ca.Function(
        "dls_first",
        [q_in, e_in, J_in, lam2_in],
        list(_first_solve(robot, q_in, e_in, J_in, lam2_in)),
        {"cse": True},
    )
    e_m, J_m, pose_m = task(qm, pm, Rm)
    lam2_m = damping(clear(J_m, parm), J_m, parm)
    dq_m, blocked_m = first(qm, e_m, J_m, lam2_m)
    q_next_m = redo(qm, e_m, J_m, lam2_m, parm, dq_m, blocked_m)
    return ca.Function("dls_step", [qm, pm, Rm, parm], [ca.vertcat(q_next_m, pose_m)])


def _solve_step(J: ca.SX, e: ca.SX, lam2: ca.SX) -> ca.SX:
    """dq = J' (J J' + (lambda² + 1e-14) I)^-1 e."""
    m = J.shape[0]
    return J.T @ ca.solve(J @ J.T + (lam2 + 1e-14) * ca.SX.eye(m), e)


def _first_solve(robot: Robot, q: ca.SX, e: ca.SX, J: ca.SX, lam2: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(dq on all tendons, 0/1 blocked: tendons at a bound that dq pushes further out)."""
    lb = ca.DM(robot.tendon_lower.reshape(-1))
    ub = ca.DM(robot.tendon_upper.reshape(-1))
    dq = _solve_step(J, e, lam2)
    blocked = ca.logic_or(ca.logic_and(q <= lb, dq < 0), ca.logic_and(q >= ub, dq > 0))
    return dq, blocked


def _redo_if_blocked(robot: Robot, e_sparsity: ca.Sparsity, J_sparsity: ca.Sparsity) -> ca.Function:
    """(q, e, J, lambda², params, dq, blocked) -> q_next: the step redone without the
    blocked tendons' columns where a tendon is blocked (with none blocked that solve is the
    first one, bit for bit, so it is skipped), then the trust region and the bounds."""
    n = robot.n_tendons
    q = ca.SX.sym("q", n)
    e = ca.SX.sym("e", e_sparsity)
    J = ca.SX.sym("J", J_sparsity)
    lam2 = ca.SX.sym("lam2")
    params = ca.SX.sym("params", 4)
    dq = ca.SX.sym("dq", n)
    blocked = ca.SX.sym("blocked", n)
    inputs = [q, e, J, lam2, params, dq, blocked]
    redo = _solve_step(J @ ca.diag(1 - blocked), e, lam2)
    run = ca.Function(
        "dls_redo", inputs, [bounded_update(robot, q, redo, params[0])], {"cse": True}
    )
    keep = ca.Function("dls_keep", inputs, [bounded_update(robot, q, dq, params[0])])
    switch = ca.Function.if_else("dls_redo_switch", run, keep)
    m = [ca.MX.sym(f"x{i}", x.sparsity()) for i, x in enumerate(inputs)]
    return ca.Function("dls_redo_if_blocked", m, [switch(ca.mmax(m[-1]), *m)])
