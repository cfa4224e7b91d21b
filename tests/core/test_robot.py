"""Robot model and robot-file validation."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from app.scenes.robots import DEFAULT_ROBOT_FILE, load_robot
from core.robot import ModuleSpec, Robot, robot_from_dict, robot_to_dict


def test_default_robot_matches_seed_table_1(robot: Robot) -> None:
    assert robot.n_modules == 3
    assert robot.n_tendons == 9
    for m in robot.modules:
        assert (m.min_length, m.max_length, m.radius) == (0.08, 0.18, 0.04)
    np.testing.assert_allclose(robot.tendon_upper, 0.10)
    np.testing.assert_allclose(robot.tendon_lower, 0.0)


def test_largest_bend_is_seed_maximum_bending_angle(robot: Robot) -> None:
    assert math.degrees(robot.modules[0].max_bend) == pytest.approx(95.5, abs=0.05)


def test_robot_file_loads_the_default_robot() -> None:
    robot = load_robot(DEFAULT_ROBOT_FILE)
    assert robot.name == "origami3"
    assert robot.n_modules == 3
    assert robot.modules[0].max_extension == pytest.approx(0.10)


def test_json_round_trip(robot: Robot) -> None:
    assert robot_from_dict(json.loads(json.dumps(robot_to_dict(robot)))) == robot


def test_any_number_of_modules() -> None:
    robot = robot_from_dict({"name": "five", "modules": {"count": 5, "module": {}}})
    assert robot.n_tendons == 15
    one = robot_from_dict({"modules": [{"min_length": 0.05, "max_length": 0.1, "radius": 0.02}]})
    assert one.n_modules == 1


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"modules": []}, "robot.modules"),
        ({"modules": [{"min_length": 0.2, "max_length": 0.1}]}, "robot.modules[0].max_length"),
        ({"modules": [{"radius": -1}]}, "robot.modules[0].radius"),
        ({"modules": [{"radius": "big"}]}, "robot.modules[0].radius"),
        ({"modules": [{"radius": float("nan")}]}, "robot.modules[0].radius"),
        ({"modules": [{"lenght": 0.1}]}, "unknown keys"),
        ({"modules": [{}], "mounting": "sideways"}, "robot.mounting"),
        ({"modules": [{}], "actuation": {"counts_per_revolution": 0}}, "counts_per_revolution"),
        ({"modules": {"count": 0}}, "robot.modules.count"),
        ({"modules": [{}], "colour": "red"}, "unknown keys"),
    ],
)
def test_invalid_robot_data_names_the_field(data: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        robot_from_dict(data)


def test_unreadable_or_malformed_robot_file(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="cannot be read"):
        load_robot(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_robot(bad)


def test_check_tendons_rejects_bad_input(robot: Robot) -> None:
    with pytest.raises(ValueError, match="shape"):
        robot.check_tendons(np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        robot.check_tendons(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match=r"tendons\[1\]\[2\]"):
        robot.check_tendons([[0, 0, 0], [0, 0, 0.2], [0, 0, 0]])
    np.testing.assert_array_equal(robot.check_tendons(np.zeros(9)), np.zeros((3, 3)))


def test_module_spec_is_validated() -> None:
    with pytest.raises(ValueError, match="max_length"):
        Robot(modules=(ModuleSpec(min_length=0.1, max_length=0.1),))
