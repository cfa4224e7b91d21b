"""The MuJoCo twin against the constant-curvature model, under gravity, payload and contact."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from origami_testing import wait_for

from app.devices.physics import ArmTwin, PhysicsDevice, twin_options
from app.scenes.scene import load_scene
from core import Robot
from core.control import encoder_reading
from core.kinematics import forward_kinematics
from core.physics import TwinOptions

pytestmark = pytest.mark.processes

EQUILIBRIUM_CONFIGURATIONS = 10
"""Random configurations checked here; benchmarks/physics_twin.py checks 200."""


def stiff_robot(*, links: int = 16) -> Robot:
    """The paper's arm with stiff tendons and fine links: the model's assumptions."""
    robot = Robot()
    physics = dataclasses.replace(robot.physics, links_per_module=links, tendon_stiffness=1e5)
    return dataclasses.replace(robot, physics=physics)


def bent() -> np.ndarray:
    """Every module bent the same way (0.67 rad), away from tendon 1 (+x)."""
    return np.array([[0.0, 0.04, 0.04]] * 3)


def test_without_gravity_the_twin_settles_on_the_constant_curvature_arm() -> None:
    robot = stiff_robot()
    twin = ArmTwin(robot, options=TwinOptions(gravity=np.zeros(3)))
    rng = np.random.default_rng(7)
    errors = []
    for _ in range(EQUILIBRIUM_CONFIGURATIONS):
        measured = encoder_reading(
            rng.uniform(robot.tendon_lower, robot.tendon_upper),
            metres_per_count=robot.actuation.metres_per_count,
        )
        tendons = np.clip(measured, robot.tendon_lower, robot.tendon_upper)
        twin.reset(tendons)
        twin.settle(max_time=3.0, speed_tol=5e-5)
        tip = twin.tip_pose()[:3, 3]
        errors.append(np.linalg.norm(tip - forward_kinematics(robot, tendons)[:3, 3]))
    assert max(errors) <= 1e-3, f"tip errors (mm): {np.round(np.array(errors) * 1e3, 3)}"


def test_gravity_sags_the_bent_arm_and_a_payload_sags_it_more(robot: Robot) -> None:
    tips = {}
    for name, gravity, payload in (
        ("none", np.zeros(3), 0.0),
        ("gravity", np.array([0.0, 0.0, -9.81]), 0.0),
        ("payload", np.array([0.0, 0.0, -9.81]), 0.05),
    ):
        twin = ArmTwin(robot, options=TwinOptions(gravity=gravity, payload=payload), tendons=bent())
        twin.settle(max_time=4.0)
        tips[name] = twin.tip_pose()[:3, 3]
    model_tip = forward_kinematics(robot, bent())[:3, 3]
    assert np.linalg.norm(tips["none"] - model_tip) < 3e-3
    sag = tips["none"][2] - tips["gravity"][2]
    more = tips["none"][2] - tips["payload"][2]
    assert sag > 2e-3, f"gravity sag {sag * 1e3:.2f} mm"
    assert more > sag + 2e-3, f"payload sag {more * 1e3:.2f} mm vs {sag * 1e3:.2f} mm"


def test_a_payload_set_at_run_time_sags_the_tip(robot: Robot) -> None:
    twin = ArmTwin(robot, tendons=bent())
    twin.settle(max_time=3.0)
    before = twin.tip_pose()[2, 3]
    twin.set_payload(0.1)
    twin.settle(max_time=3.0)
    assert twin.tip_pose()[2, 3] < before - 2e-3
    with pytest.raises(ValueError) as info:
        twin.set_payload(-1.0)
    assert getattr(info.value, "field", None) == "payload"


def test_pushing_into_a_wall_is_reported_as_contact(robot: Robot) -> None:
    options = twin_options(robot, load_scene("wall_two_holes"))
    assert np.allclose(options.gravity, [9.81, 0.0, 0.0])  # base z along world x, x down
    device = PhysicsDevice(robot, options=options)
    assert device.extra_state()["contacts"] == []  # compressed: short of the first wall
    device.send_tendon_targets(np.array([[0.0, 0.1, 0.1], [0.08] * 3, [0.08] * 3]))
    device.advance(4000)
    contacts = device.extra_state()["contacts"]
    assert contacts, "the bent, extended arm should press on a wall"
    walls = {"wall_a": 0.27, "wall_b": 0.42}  # wall centres along the base axis (m)
    for contact in contacts:
        wall = contact["obstacle"].split("/")[0]
        assert wall in walls
        assert abs(contact["position"][2] - walls[wall]) < 0.02  # on the wall, base frame
    assert max(c["force"] for c in contacts) > 0.05


def test_the_device_follows_its_motors_in_real_time(robot: Robot) -> None:
    device = PhysicsDevice(robot, initial=robot.straight_tendons(extension=0.05))
    device.connect()
    try:
        device.send_tendon_targets(robot.straight_tendons(extension=0.06))
        wait_for(
            lambda: abs(device.read_state().measured_tendons[0, 0] - 0.06) < 1e-4,
            timeout=10.0,
            what="the motors to reach 60 mm",
        )
        model_tip = forward_kinematics(robot, robot.straight_tendons(extension=0.06))
        assert abs(device.measured_tip()[2, 3] - model_tip[2, 3]) < 0.01
        assert device.snapshot().time > 0.2
    finally:
        device.close()
    assert not device.read_state().connected


def test_switching_scenes_gives_the_twin_the_new_obstacles(robot: Robot) -> None:
    device = PhysicsDevice(robot, options=twin_options(robot, None))
    assert device.obstacle_names() == ["floor"]  # the ground, in every scene

    def walls_touched() -> set[str]:
        return {c["obstacle"].split("/")[0] for c in device.extra_state()["contacts"]} - {"floor"}

    reach_into_the_wall = np.array([[0.0, 0.1, 0.1], [0.08] * 3, [0.08] * 3])
    device.send_tendon_targets(reach_into_the_wall)
    device.advance(4000)
    assert walls_touched() == set()  # nothing there to touch
    device.send_tendon_targets(robot.straight_tendons())  # back to the compressed arm
    device.advance(4000)
    device.set_scene(load_scene("wall_two_holes"))
    assert {name.split("/")[0] for name in device.obstacle_names()} == {"floor", "wall_a", "wall_b"}
    assert device.extra_state()["contacts"] == []  # short of the first wall, above the floor
    device.send_tendon_targets(reach_into_the_wall)
    device.advance(4000)
    assert walls_touched(), "the arm should now press on a wall"
    device.set_scene(None)
    assert device.obstacle_names() == ["floor"]
    device.advance(500)
    assert walls_touched() == set()


def test_the_base_stage_moves_the_twin_along_its_axis(robot: Robot) -> None:
    device = PhysicsDevice(robot, options=dataclasses.replace(TwinOptions(), gravity=(0, 0, 0)))
    device.advance(200)
    before = device.measured_tip()[:3, 3]
    device.set_stage(0.05)
    device.advance(1000)
    after = device.measured_tip()[:3, 3]
    assert np.allclose(after - before, [0.0, 0.0, 0.05], atol=2e-3)
