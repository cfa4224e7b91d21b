"""The damped least-squares step skips the eigenvalue sweeps only where they cannot matter."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from core.ik._dls_step import dls_step_function, smallest_eigenvalue_sx
from core.ik._residual import task_residual
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.rotations import frame_with_z
from core.targets import TargetKind

ROBOT = Robot()


def one_expression_update(q: ca.SX, e: ca.SX, J: ca.SX, lam2: ca.SX, params: ca.SX) -> ca.SX:
    """q_next of one damped step with both solves always done (the second one without the
    columns of tendons at a bound that the first pushes further out), trust region, bounds."""
    m = J.shape[0]

    def solve(Jm: ca.SX) -> ca.SX:
        return Jm.T @ ca.solve(Jm @ Jm.T + (lam2 + 1e-14) * ca.SX.eye(m), e)

    lb = ca.DM(ROBOT.tendon_lower.reshape(-1))
    ub = ca.DM(ROBOT.tendon_upper.reshape(-1))
    dq = solve(J)
    blocked = ca.logic_or(ca.logic_and(q <= lb, dq < 0), ca.logic_and(q >= ub, dq > 0))
    dq = solve(J @ ca.diag(1 - blocked))
    scale = ca.fmin(1.0, params[0] / ca.fmax(ca.mmax(ca.fabs(dq)), 1e-300))
    return ca.fmin(ca.fmax(q + scale * dq, lb), ub)


def swept_step(kind: TargetKind) -> tuple[ca.Function, ca.Function]:
    """(step, lambda²) with the sweeps always run: the step in its one-expression form."""
    t = task_residual(ROBOT, kind)
    q, R_des = t.q, t.R_des
    params = ca.SX.sym("params", 4)
    if kind == "position":
        e, J = t.e[:3], t.J[:3, :]
    else:
        B = ca.horzcat(R_des[:, 0], R_des[:, 1]).T
        e, J = ca.vertcat(t.e[:3], B @ t.e[3:]), ca.vertcat(t.J[:3, :], B @ t.J[3:, :])
    eps, lam_max = params[1], params[2]
    s_min = ca.sqrt(ca.fmax(smallest_eigenvalue_sx(J @ J.T), 0.0))
    lam2 = ca.if_else(s_min > eps, 0.0, (1.0 - (s_min / eps) ** 2) * lam_max**2)
    pose = ca.vertcat(t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    packed = ca.vertcat(one_expression_update(q, e, J, lam2, params), pose)
    inputs = [q, t.p_des, R_des, params]
    return ca.Function("swept", inputs, [packed]), ca.Function("lam2", inputs, [lam2])


@pytest.mark.parametrize("kind", ["position", "position_axis"])
def test_the_step_is_bit_identical_to_the_always_swept_step(kind: TargetKind) -> None:
    gated = dls_step_function(ROBOT, kind, fixed=False)
    swept, lam2 = swept_step(kind)
    rng = np.random.default_rng(3)
    lower, upper = ROBOT.tendon_lower.reshape(-1), ROBOT.tendon_upper.reshape(-1)
    damped = 0
    for i in range(300):
        # The default singular-region size (0.05) and larger ones, so that the sweeps run.
        params = np.array([0.02, (0.05, 0.3, 1.0)[i % 3], 0.05, 0.0])
        # Straight and nearly straight arms lie in the singular region (damping on).
        q = np.zeros(9) if i % 5 == 0 else rng.uniform(lower, upper) * rng.uniform() ** 3
        T = forward_kinematics(ROBOT, rng.uniform(lower, upper))
        args = (q, T[:3, 3], frame_with_z(T[:3, 2]), params)
        np.testing.assert_array_equal(np.array(gated(*args)), np.array(swept(*args)))
        damped += float(lam2(*args)) > 0.0
    assert 10 < damped < 250
