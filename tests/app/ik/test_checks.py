"""Checks only the robot can judge name the field and refuse the request whole."""

from __future__ import annotations

import pytest

from app.ik.checks import check_initial_tendons, check_one_target_kind, check_trajectory
from core import Robot
from core.errors import InvalidInput

ROBOT = Robot()
POSITION = {"position": [0.0, 0.0, 0.3]}
AXIS = {"position": [0.0, 0.0, 0.3], "axis": [0.0, 0.0, 1.0]}


def test_a_mix_of_target_kinds_names_the_targets_and_the_kinds() -> None:
    with pytest.raises(InvalidInput) as info:
        check_one_target_kind([POSITION, AXIS])
    assert info.value.field == "targets" and "position" in str(info.value)
    check_one_target_kind([AXIS, AXIS])  # one kind passes


def test_initial_tendons_out_of_bounds_name_initial_tendons() -> None:
    too_long = (ROBOT.tendon_upper + 0.01).tolist()
    with pytest.raises(InvalidInput) as info:
        check_initial_tendons(ROBOT, {"initial_tendons": too_long})
    assert info.value.field.startswith("initial_tendons")
    check_initial_tendons(ROBOT, {"initial_tendons": None})  # none given passes


def test_a_trajectory_is_checked_for_both() -> None:
    with pytest.raises(InvalidInput) as info:
        check_trajectory(ROBOT, {"targets": [POSITION, AXIS], "initial_tendons": None})
    assert info.value.field == "targets"
