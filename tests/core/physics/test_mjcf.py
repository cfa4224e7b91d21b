"""The generated MuJoCo model: what it contains for the robot file and scene it was made from."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest

from app.devices.physics.engine import mujoco
from core import Robot
from core.physics import ObstacleShape, TwinOptions, arm_mjcf, tendon_rest_lengths

pytestmark = pytest.mark.processes


def compile_model(robot: Robot, options: TwinOptions | None = None) -> Any:
    return mujoco.MjModel.from_xml_string(arm_mjcf(robot, options=options))


def test_the_model_has_k_links_three_tendons_per_module_and_the_module_mass() -> None:
    robot = Robot()
    physics = dataclasses.replace(robot.physics, links_per_module=9)
    model = compile_model(dataclasses.replace(robot, physics=physics))
    names = [model.body(b).name for b in range(model.nbody)]
    assert sum(n.startswith("m0_l") for n in names) == 9
    assert model.ntendon == model.nu == 9
    arm_mass = sum(model.body_mass[model.body(n).id] for n in names if n.startswith("m"))
    assert arm_mass == pytest.approx(3 * 0.135)
    plate = model.body_mass[model.body("m2_plate").id]
    assert plate == pytest.approx((38.1 + 36.5) / 1000)  # motors and PCB on the end plate


def test_gravity_payload_and_obstacles_reach_the_model() -> None:
    wall = ObstacleShape(
        name="wall", kind="box", center=np.array([0.0, 0.0, 0.3]), size=np.array([0.4, 0.4, 0.02])
    )
    options = TwinOptions(gravity=np.array([9.81, 0.0, 0.0]), payload=0.05, obstacles=(wall,))
    model = compile_model(Robot(), options)
    assert np.allclose(model.opt.gravity, [9.81, 0.0, 0.0])
    assert model.body_mass[model.body("payload").id] == pytest.approx(0.05)
    geom = model.geom("obstacle:wall")
    assert np.allclose(geom.size, [0.2, 0.2, 0.01])


def test_straight_tendon_rest_lengths_are_the_module_lengths() -> None:
    robot = Robot()
    rest = tendon_rest_lengths(robot, robot.straight_tendons(extension=0.03))
    assert np.allclose(rest, 0.11)
    with pytest.raises(ValueError) as info:
        TwinOptions(payload=-0.1)
    assert getattr(info.value, "field", None) == "payload"
