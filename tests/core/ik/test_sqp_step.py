"""The SQP step with its later active-set passes behind conditionals computes, bit for bit,
what all passes run every time compute."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from core.ik._bounded_update import bounded_update
from core.ik._residual import task_residual
from core.ik._sqp_step import (
    _ACTIVE_SET_PASSES,
    OptimizationCost,
    _active_set_pass,
    _local_problem,
    sqp_step_function,
)
from core.kinematics import forward_kinematics
from core.robot import Robot
from core.rotations import frame_with_z
from core.targets import TargetKind

ROBOT = Robot()


def every_pass_step(kind: TargetKind, cost: OptimizationCost) -> tuple[ca.Function, ca.Function]:
    """(step with every active-set pass always run, how many passes fixed a tendon)."""
    t = task_residual(ROBOT, kind)
    n = ROBOT.n_tendons
    q_prev = ca.SX.sym("q_prev", n)
    params = ca.SX.sym("params", 3)
    e, J = t.e_scaled, t.J_scaled
    problem = _local_problem(ROBOT, cost, t.q, q_prev, e, J, params)
    passed = _active_set_pass(ROBOT, problem, t.q, e, J, ca.SX.ones(n, 1), ca.SX.zeros(n, 1))
    fixing = ca.mmax(passed[3])
    for _ in range(_ACTIVE_SET_PASSES - 1):
        passed = _active_set_pass(ROBOT, problem, t.q, e, J, passed[1], passed[2])
        fixing = fixing + ca.mmax(passed[3])
    pose = ca.vertcat(t.position_error, t.orientation_error, t.p, ca.vec(t.R))
    packed = ca.vertcat(bounded_update(ROBOT, t.q, passed[0], params[0]), pose)
    inputs = [t.q, q_prev, t.p_des, t.R_des, params]
    return ca.Function("every_pass", inputs, [packed]), ca.Function("fixing", inputs, [fixing])


@pytest.mark.parametrize("kind", ["position", "position_axis"])
@pytest.mark.parametrize("cost", ["cost1", "cost3"])
def test_the_step_is_bit_identical_to_every_pass_run(
    kind: TargetKind, cost: OptimizationCost
) -> None:
    step = sqp_step_function(ROBOT, kind, cost)
    reference, fixing = every_pass_step(kind, cost)
    rng = np.random.default_rng(5)
    lower, upper = ROBOT.tendon_lower.reshape(-1), ROBOT.tendon_upper.reshape(-1)
    passes_fixing = []
    for i in range(150):
        q = rng.uniform(lower, upper)
        if i % 2:  # some tendons on their bounds, so that passes fix them
            q = np.clip(q + rng.choice([-1.0, 0.0, 1.0], q.shape) * 0.03, lower, upper)
        # Targets near the arm (passes often fix nothing) and anywhere in the workspace.
        near = np.clip(q + rng.normal(0.0, 0.002, q.shape), lower, upper)
        T = forward_kinematics(ROBOT, near if i % 3 else rng.uniform(lower, upper))
        params = np.array([0.005, 1.0, rng.uniform(0.0, 1.0)])
        args = (q, rng.uniform(lower, upper), T[:3, 3], frame_with_z(T[:3, 2]), params)
        np.testing.assert_array_equal(np.array(step(*args)), np.array(reference(*args)))
        passes_fixing.append(int(fixing(*args)))
    # All three cases came up: no pass fixed a tendon, pass 1 only, passes 1 and 2.
    assert {0, 1, 2} <= set(passes_fixing)
