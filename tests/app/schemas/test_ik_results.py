"""IK results as /ik response bodies: a batch row is what /ik returns for the same solve, whether
it comes from a batch solve or from single solutions packed as arrays."""

import json

import numpy as np
import pytest

from app.schemas.ik import IKResponse
from app.schemas.ik_results import (
    batch_arrays,
    dicts_of_ik_arrays,
    solutions_arrays,
    target_arrays,
)
from core import Robot, Target, forward_kinematics, solve_ik, solve_ik_batch
from core.errors import InvalidInput


def test_batch_rows_are_the_single_responses_and_nonfinite_errors_are_null(robot: Robot) -> None:
    rng = np.random.default_rng(11)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    targets = []
    for _ in range(6):
        T = forward_kinematics(robot, rng.uniform(lower, upper))
        targets.append(Target(T[:3, 3], axis=T[:3, 2]))
    batch = solve_ik_batch(robot, targets, method="cost3")
    rows = dicts_of_ik_arrays(batch_arrays(robot, batch))
    singles = [solve_ik(robot, target, method="cost3") for target in targets]
    packed = dicts_of_ik_arrays(solutions_arrays(singles))
    for row, single, one in zip(rows, singles, packed, strict=True):
        body = IKResponse.from_solution(single).model_dump()
        assert one["solve_time"] == single.solve_time
        for b in (row, body, one):
            b.pop("solve_time")
        assert json.dumps(row) == json.dumps(body) == json.dumps(one)
    # A numerically failed solve reports its errors as null (JSON has no inf).
    errors = batch.position_errors.copy()
    errors[2] = np.inf
    broken = type(batch)(**{**batch.__dict__, "position_errors": errors})
    rows = dicts_of_ik_arrays(batch_arrays(robot, broken))
    assert rows[2]["position_error"] is None
    assert [r["position_error"] for i, r in enumerate(rows) if i != 2] == [
        float(e) for i, e in enumerate(errors) if i != 2
    ]


def test_target_dicts_pack_as_arrays_of_their_kind() -> None:
    frame = np.eye(3).tolist()
    pose = target_arrays([{"position": [0, 0, 0.3], "rotation": frame, "axis": None}] * 2)
    assert pose is not None and pose["rotations"].shape == (2, 3, 3) and "axes" not in pose
    axis = target_arrays([{"position": [0, 0, 0.3], "axis": [0, 0, 1]}])
    assert axis is not None and axis["axes"].tolist() == [[0, 0, 1]]
    position = target_arrays([{"position": [0.1, 0, 0.3]}])
    assert position is not None and position.keys() == {"positions"}
    assert (
        target_arrays([{"position": [0, 0, 0.3]}, {"position": [0, 0, 0.3], "axis": [0, 0, 1]}])
        is None
    )


@pytest.mark.parametrize("bad", [[0.0, 0.3], [[0.0], [0.1, 0.2]]])
def test_target_arrays_name_the_field_of_a_misshapen_position(bad: list) -> None:
    with pytest.raises(InvalidInput, match=r"targets\.position"):
        target_arrays([{"position": [0.0, 0.0, 0.3]}, {"position": bad}])
