"""The studio controller: the StudioPort the REST API and the GUI share."""

from __future__ import annotations

import numpy as np
import pytest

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
