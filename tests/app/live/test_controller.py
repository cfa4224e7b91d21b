"""The studio controller: the StudioPort the REST API and the GUI share."""

from __future__ import annotations

import numpy as np
import pytest

from app.devices.motion_refused import EStopActive
from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.live.port import StudioPort
from core import Robot, Target


def make() -> StudioController:
    robot = Robot()
    return StudioController(robot, SimulatorDevice(robot))


def test_is_a_studio_port_with_json_state() -> None:
    controller = make()
    port: StudioPort = controller
    state = port.state()
    assert state["device"]["kind"] == "sim"
    assert np.asarray(state["measured_tendons"]).shape == (3, 3)
    assert state["target"]["kind"] == "pose"
    np.testing.assert_allclose(state["target"]["position"], [0.0, 0.0, 3 * 0.13])


def test_set_target_reaches_the_loop_and_listeners() -> None:
    controller = make()
    seen: list[str] = []
    controller.add_target_listener(lambda target, source: seen.append(source))
    controller.set_target(Target(position=[0.02, 0.0, 0.36], axis=[0, 0, 1]))
    frame = controller.loop.step()
    assert frame.solution is not None and frame.solution.status == "converged"
    assert seen == ["api"]
    assert controller.state()["target"]["kind"] == "position_axis"


def test_play_validates_and_stop_estops() -> None:
    controller = make()
    with pytest.raises(ValueError, match="outside"):
        controller.play(np.full((4, 3, 3), 0.5), dt=0.1)
    assert controller.loop.playback is None
    controller.play(np.full((4, 3, 3), 0.02), dt=0.1)
    assert controller.state()["playback"]["steps"] == 4
    controller.stop()
    state = controller.state()
    assert state["device"]["estopped"] and not state["playback"]["playing"]
    controller.reset_estop()
    assert not controller.state()["device"]["estopped"]


def test_reset_to_straight_and_snap() -> None:
    controller = make()
    target = controller.reset_to_straight()
    np.testing.assert_allclose(target.position, [0.0, 0.0, 0.39])
    snapped = controller.snap_target_to_tip()  # the simulator starts compressed: 0.24 m
    np.testing.assert_allclose(snapped.position, [0.0, 0.0, 0.24], atol=1e-4)


def test_reset_estop_rearms_without_moving_the_arm() -> None:
    controller = make()
    robot = controller.robot
    dt = 1.0 / 30.0
    controller.play(np.linspace(robot.tendon_lower, robot.tendon_upper * 0.9, 40), dt=0.05)
    for _ in range(15):
        controller.loop.step()
        controller.device.step(dt)  # type: ignore[attr-defined]
    controller.stop()
    with pytest.raises(EStopActive):
        controller.set_target(Target(position=[0.05, 0.0, 0.3]), source="gizmo")
    with pytest.raises(EStopActive):
        controller.play(np.full((4, 3, 3), 0.02), dt=0.1)
    held = controller.state()["measured_tendons"]
    target = controller.reset_estop()
    np.testing.assert_allclose(
        target.position, controller.tip_target(np.asarray(held)).position, atol=1e-9
    )
    assert controller.loop.playback is None
    for _ in range(60):
        controller.loop.step()
        controller.device.step(dt)  # type: ignore[attr-defined]
    np.testing.assert_allclose(controller.state()["measured_tendons"], held, atol=5e-4)
