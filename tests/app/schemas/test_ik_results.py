"""IK results as /ik response bodies: a batch row is what /ik returns for the same solve."""

import json

import numpy as np

from app.schemas.ik_results import batch_to_dicts, solution_to_dict
from core import Robot, Target, forward_kinematics, solve_ik, solve_ik_batch


def test_batch_rows_are_the_single_responses_and_nonfinite_errors_are_null(robot: Robot) -> None:
    rng = np.random.default_rng(11)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    targets = []
    for _ in range(6):
        T = forward_kinematics(robot, rng.uniform(lower, upper))
        targets.append(Target(T[:3, 3], axis=T[:3, 2]))
    batch = solve_ik_batch(robot, targets, method="cost3")
    rows = batch_to_dicts(robot, batch)
    for row, target in zip(rows, targets, strict=True):
        single = solution_to_dict(solve_ik(robot, target, method="cost3"))
        for body in (row, single):
            body.pop("solve_time")
        assert json.dumps(row) == json.dumps(single)
    # A numerically failed solve reports its errors as null (JSON has no inf).
    errors = batch.position_errors.copy()
    errors[2] = np.inf
    broken = type(batch)(**{**batch.__dict__, "position_errors": errors})
    rows = batch_to_dicts(robot, broken)
    assert rows[2]["position_error"] is None
    assert [r["position_error"] for i, r in enumerate(rows) if i != 2] == [
        float(e) for i, e in enumerate(errors) if i != 2
    ]
