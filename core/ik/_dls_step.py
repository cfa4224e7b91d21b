"""One damped least-squares iteration (paper eq. 1) with Chiaverini's variable damping (A1.5),
compiled with casadi.

    dq = J' (J J' + lambda² I)^-1 e,   lambda² = 0 if sigma_min > eps,
                                       else (1 - (sigma_min / eps)²) lambda_max²

sigma_min² is the smallest eigenvalue of J J', found by unrolled cyclic Jacobi sweeps (exact
to machine precision for these 3x3 to 6x6 matrices). Position + axis targets use the 5 task
rows [e_p; x_d·e_o; y_d·e_o] so that J J' has full rank away from true singularities. Tendons
at a bound that the step pushes further out are frozen and the step is redone without them;
the step is then scaled into the trust region and clipped to the bounds.
"""

from __future__ import annotations

import functools

import casadi as ca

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


@functools.lru_cache(maxsize=64)
def dls_step_function(robot: Robot, kind: TargetKind, *, fixed: bool) -> ca.Function:
    """Compiled step (q, p_des, R_des, params) -> [q_next; pos_err; ori_err; p; vec(R)].

    params = [trust_radius (m), eps, lambda_max, fixed_lambda]; ``fixed`` selects the
    fixed-damping variant (lambda = fixed_lambda always).
    """
    t = task_residual(robot, kind)
    q, R_des = t.q, t.R_des
    params = ca.SX.sym("params", 4)
    radius, eps, lam_max, lam_fixed = params[0], params[1], params[2], params[3]
    if kind == "position":
        e, J = t.e[:3], t.J[:3, :]
    elif kind == "position_axis":
        B = ca.horzcat(R_des[:, 0], R_des[:, 1]).T  # tangent plane of the desired axis
        e = ca.vertcat(t.e[:3], B @ t.e[3:])
        J = ca.vertcat(t.J[:3, :], B @ t.J[3:, :])
    else:
        e, J = t.e, t.J
    assert J.shape[0] == TASK_DOF[kind]
    m = J.shape[0]
    if fixed:
        lam2 = lam_fixed**2
    else:
        s_min = ca.sqrt(ca.fmax(smallest_eigenvalue_sx(J @ J.T), 0.0))
        lam2 = ca.if_else(s_min > eps, 0.0, (1.0 - (s_min / eps) ** 2) * lam_max**2)
    reg = lam2 + 1e-14

    def step(Jm: ca.SX) -> ca.SX:
        return Jm.T @ ca.solve(Jm @ Jm.T + reg * ca.SX.eye(m), e)

    lb = ca.DM(robot.tendon_lower.reshape(-1))
    ub = ca.DM(robot.tendon_upper.reshape(-1))
    dq = step(J)
    blocked = ca.logic_or(ca.logic_and(q <= lb, dq < 0), ca.logic_and(q >= ub, dq > 0))
    dq = step(J @ ca.diag(1 - blocked))
    scale = ca.fmin(1.0, radius / ca.fmax(ca.mmax(ca.fabs(dq)), 1e-300))
    q_next = ca.fmin(ca.fmax(q + scale * dq, lb), ub)
    packed = ca.vertcat(q_next, t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    return ca.Function("dls_step", [q, t.p_des, R_des, params], [packed], {"cse": True})
