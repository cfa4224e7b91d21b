"""One ``/ik`` request solved as a service: the request model in, the response model out,
the same numbers as the core solve."""

from __future__ import annotations

import numpy as np
import pytest

from app.ik.single import solve_request
from app.schemas.ik import IKRequest, IKResponse
from core import IKOptions, Robot, Target, forward_kinematics, solve_ik
from core.errors import InvalidInput

ROBOT = Robot()
TIP = forward_kinematics(ROBOT, ROBOT.straight_tendons(extension=0.03) + np.array([0.01, 0.0, 0.0]))


def request(**fields: object) -> IKRequest:
    target = {"position": TIP[:3, 3].tolist(), "axis": TIP[:3, 2].tolist()}
    return IKRequest.model_validate({"target": target, **fields})


def test_the_answer_is_the_core_solution() -> None:
    answer = solve_request(ROBOT, request(method="dls", options={"restarts": 2}))
    expected = solve_ik(
        ROBOT, Target(TIP[:3, 3], axis=TIP[:3, 2]), method="dls", options=IKOptions(restarts=2)
    )
    assert isinstance(answer, IKResponse)
    assert answer.status == expected.status == "converged"
    assert answer.method == "dls"
    np.testing.assert_array_equal(answer.tendons, expected.tendons)
    np.testing.assert_array_equal(answer.tip.position, expected.T_base_tip[:3, 3])
    assert [a.length for a in answer.arcs] == expected.arcs[:, 0].tolist()


def test_initial_tendons_outside_the_robot_name_the_field() -> None:
    with pytest.raises(InvalidInput) as caught:
        solve_request(ROBOT, request(initial_tendons=[[1.0, 0.0, 0.0]] * 3))
    assert caught.value.root == "initial_tendons"


def test_non_finite_errors_answer_null() -> None:
    solution = solve_ik(ROBOT, Target(TIP[:3, 3]))
    failed = type(solution)(**{**vars(solution), "position_error": float("nan")})
    answer = IKResponse.from_solution(failed)
    assert answer.position_error is None
    assert answer.orientation_error == solution.orientation_error
