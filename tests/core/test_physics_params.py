"""The robot file's physics block: defaults from the paper, overrides, refusals naming the field."""

from __future__ import annotations

import math
from typing import Any

import pytest

from core import Robot, robot_from_dict, robot_to_dict
from core.physics_params import PhysicsParams


def robot_file(**physics: Any) -> dict[str, Any]:
    data = robot_to_dict(Robot())
    data["physics"] = physics
    return data


def test_the_bending_stiffness_is_derived_from_the_axial_stiffness() -> None:
    module = Robot().modules[0]
    k_b = PhysicsParams().module_bending_stiffness(
        axial_stiffness=module.axial_stiffness, radius=module.radius
    )
    assert k_b == pytest.approx(261.25 * 0.04**2 / 2)  # 0.209 N·m/rad
    fractions = PhysicsParams().mass_fractions()
    assert fractions["body"] * 135 == pytest.approx(48.0)
    assert math.fsum(fractions.values()) == pytest.approx(1.0)


def test_overrides_round_trip_through_the_robot_file() -> None:
    robot = robot_from_dict(
        robot_file(links_per_module=12, bending_stiffness=0.3, tendon_stiffness=5e4)
    )
    assert robot.physics.links_per_module == 12
    assert robot.physics.module_bending_stiffness(axial_stiffness=1.0, radius=1.0) == 0.3
    assert robot_from_dict(robot_to_dict(robot)) == robot
    assert "physics" not in robot_to_dict(Robot())  # default files stay as they were


@pytest.mark.parametrize(
    ("physics", "field"),
    [
        ({"links_per_module": 1}, "robot.physics.links_per_module"),
        ({"links_per_module": 8.5}, "robot.physics.links_per_module"),
        ({"tendon_stiffness": 0}, "robot.physics.tendon_stiffness"),
        ({"bending_stiffness": -1}, "robot.physics.bending_stiffness"),
        ({"damping_time": "fast"}, "robot.physics.damping_time"),
        ({"mass_split": {"body": 1}}, "robot.physics.mass_split"),
        (
            {"mass_split": {"body": -1, "motors": 1, "pcb": 1, "wires": 1}},
            "robot.physics.mass_split.body",
        ),
        ({"twist_joints": "yes"}, "robot.physics.twist_joints"),
        ({"stiffnes": 1}, "robot.physics"),
    ],
)
def test_bad_physics_parameters_are_refused_with_the_field(
    physics: dict[str, Any], field: str
) -> None:
    with pytest.raises(ValueError) as info:
        robot_from_dict(robot_file(**physics))
    assert getattr(info.value, "field", None) == field
