"""A trajectory solved in chunks, each starting where the last ended, joins into the response
of the whole trajectory solved at once."""

from __future__ import annotations

import numpy as np
import pytest

from app.ik.trajectories import solve_trajectory_request, trajectory_chunk, trajectory_result
from app.schemas.ik import TrajectoryRequest
from app.schemas.ik_results import target_from_dict
from core import IKOptions, Robot, forward_kinematics
from core.errors import InvalidInput

ROBOT = Robot()


def targets(count: int) -> list[dict]:
    out = []
    for k in range(count):
        q = ROBOT.straight_tendons(extension=0.03)
        q[:, 0] += 0.01 * k / count
        T = forward_kinematics(ROBOT, q)
        out.append({"position": T[:3, 3].tolist(), "axis": T[:3, 2].tolist()})
    return out


def test_chunks_joined_are_the_whole_trajectory() -> None:
    dicts = targets(8)
    request = {"targets": dicts, "method": "cost3", "mode": "stepwise"}
    whole = solve_trajectory_request(ROBOT, TrajectoryRequest.model_validate(request)).model_dump()
    first = trajectory_chunk(
        ROBOT,
        [target_from_dict(t) for t in dicts[:5]],
        method="cost3",
        mode="stepwise",
        initial=None,
        options=IKOptions(),
    )
    second = trajectory_chunk(
        ROBOT,
        [target_from_dict(t) for t in dicts[5:]],
        method="cost3",
        mode="stepwise",
        initial=first["tendons"][-1],
        options=IKOptions(),
    )
    joined = trajectory_result(
        ROBOT, [first, second], initial=None, method="cost3", mode="stepwise"
    )
    assert whole["status"] == joined["status"] == "converged"
    assert len(joined["tendons"]) == 8
    np.testing.assert_allclose(joined["tendons"], whole["tendons"], atol=1e-9)
    assert joined["smoothness"] == pytest.approx(whole["smoothness"], abs=1e-9)


def test_one_unreachable_step_makes_the_trajectory_unreachable() -> None:
    far = {"position": [0.0, 0.0, 5.0], "axis": [0.0, 0.0, 1.0]}
    request = TrajectoryRequest.model_validate({"targets": [*targets(2)[:1], far]})
    result = solve_trajectory_request(ROBOT, request).model_dump()
    assert result["statuses"] == ["converged", "unreachable"]
    assert result["status"] == "unreachable"
    assert result["method"] == "cost3" and result["mode"] == "stepwise"  # the defaults


def test_a_request_of_mixed_kinds_or_foreign_tendons_names_the_field() -> None:
    mixed = TrajectoryRequest.model_validate({"targets": [{"position": [0, 0, 0.3]}, *targets(1)]})
    with pytest.raises(InvalidInput) as caught:
        solve_trajectory_request(ROBOT, mixed)
    assert caught.value.root == "targets"
    foreign = TrajectoryRequest.model_validate(
        {"targets": targets(2), "initial_tendons": [[0.5, 0.0, 0.0]] * 3}
    )
    with pytest.raises(InvalidInput) as caught:
        solve_trajectory_request(ROBOT, foreign)
    assert caught.value.root == "initial_tendons"
