"""The twin as ``serve`` builds it (default scene, upright on its motor block above the floor):
the floor holds the body, the payload slider's heaviest payload is carried at the start pose,
and Reset twin puts the twin back in its start state."""

from __future__ import annotations

import threading
from collections.abc import Iterator

import numpy as np
import pytest
from numpy.typing import NDArray
from origami_testing import wait_for

from app.devices.measurements import NoTwin
from app.devices.motion_refused import EStopActive
from app.devices.physics import PhysicsDevice, twin_options
from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.scenes.mounting import UPRIGHT_BASE_HEIGHT
from app.scenes.scene import load_scene
from app.studio.physics_arm import PAYLOAD_SLIDER_MAX
from core import Robot

FLOOR_Z = -UPRIGHT_BASE_HEIGHT
"""The ground the studio draws, in the upright arm's base frame (m)."""
LOOK = 50
"""Physics steps between two looks at the twin (50 ms)."""


def shipped(
    robot: Robot, *, payload_grams: float = 0.0, start: NDArray | None = None
) -> PhysicsDevice:
    """The twin as ``python -m app serve --device physics`` builds it."""
    options = twin_options(robot, load_scene("default"), payload_grams=payload_grams)
    initial = robot.straight_tendons(extension=0.05) if start is None else start
    return PhysicsDevice(robot, options=options, initial=initial)


def bent(robot: Robot) -> NDArray[np.float64]:
    """The start pose with tendon 1 of every module 20 mm shorter: bent over by about 1 rad."""
    q = robot.straight_tendons(extension=0.05)
    q[:, 0] -= 0.02
    return q


def lowest_points(device: PhysicsDevice) -> NDArray[np.float64]:
    """Height of the lowest point of every arm geom (capsules, cylinders), base frame (m)."""
    model, data = device.twin.model, device.twin.data
    heights = []
    for g in range(model.ngeom):
        if model.geom(g).name.startswith("obstacle:"):
            continue
        radius, half = model.geom_size[g][:2]
        axis_z = abs(data.geom_xmat[g][8])  # the geom axis' z component
        across = radius if model.geom_type[g] == 3 else radius * np.sqrt(1.0 - axis_z**2)
        heights.append(data.geom_xpos[g][2] - half * axis_z - across)  # type 3: capsule
    return np.array(heights)


def floor_contacts(device: PhysicsDevice) -> list[dict]:
    return [c for c in device.extra_state()["contacts"] if c["obstacle"] == "floor"]


def test_the_heaviest_payload_folds_a_bent_arm_onto_the_floor_not_through_it(
    robot: Robot,
) -> None:
    device = shipped(robot)
    device.send_tendon_targets(bent(robot))
    device.set_payload(PAYLOAD_SLIDER_MAX)
    lowest = np.inf
    for _ in range(160):  # 8 s
        device.advance(LOOK)
        heights = lowest_points(device)
        lowest = min(lowest, heights.min())
        assert heights.min() >= FLOOR_Z - 2e-3, f"{(FLOOR_Z - heights.min()) * 1e3:.1f} mm deep"
        if heights.min() < FLOOR_Z - 5e-4:  # pressing into the floor: reported as contact
            assert floor_contacts(device)
    assert lowest < FLOOR_Z + 1e-3, "the bent arm with the heaviest payload should reach the floor"
    state = device.extra_state()
    assert floor_contacts(device) and state["folded"] and not state["holds"]
    assert max(c["force"] for c in floor_contacts(device)) > 0.1  # the floor carries the arm


def test_the_start_pose_carries_the_heaviest_payload_and_comes_back(robot: Robot) -> None:
    start = robot.straight_tendons(extension=0.05)
    start[:, 0] -= 1e-3  # a real column is never perfectly straight
    device = shipped(robot, start=start)
    rest = device.measured_tip()[:3, 3]
    device.set_payload(PAYLOAD_SLIDER_MAX)
    for _ in range(160):  # 8 s
        device.advance(LOOK)
        assert not floor_contacts(device), "the start pose should carry the slider's maximum"
        assert device.extra_state()["holds"]
    assert rest[2] - device.measured_tip()[2, 3] < 5e-3  # sagged, not folded
    device.set_payload(0.0)
    device.advance(8000)
    assert np.linalg.norm(device.measured_tip()[:3, 3] - rest) < 1e-3


@pytest.fixture
def controller(robot: Robot) -> Iterator[StudioController]:
    controller = StudioController(robot, shipped(robot, payload_grams=50.0))
    controller.start()
    try:
        yield controller
    finally:
        controller.close()


def test_reset_twin_restores_the_start_state(robot: Robot, controller: StudioController) -> None:
    device = controller.device
    assert isinstance(device, PhysicsDevice)
    fresh = shipped(robot, payload_grams=50.0).snapshot().T_base_tip
    controller.play(np.array([bent(robot)]), dt=0.1)
    controller.set_payload(PAYLOAD_SLIDER_MAX)
    wait_for(lambda: device.extra_state()["folded"], timeout=120, what="the twin to fold")
    controller.set_payload(0.0)
    controller.reset_twin()
    snap = device.snapshot()
    assert np.linalg.norm(snap.T_base_tip[:3, 3] - fresh[:3, 3]) < 1e-3
    assert np.allclose(snap.T_base_tip[:3, :3], fresh[:3, :3], atol=1e-3)
    assert snap.payload == pytest.approx(0.05)  # the start payload
    assert snap.contacts == () and device.extra_state()["holds"]
    start = robot.straight_tendons(extension=0.05)
    assert np.allclose(controller.state()["measured_tendons"], start, atol=2e-5)  # one count
    assert controller.current_playback is None
    # The control loop goes on from there: what it sends stays at the start, the twin with it.
    later = snap.time + 1.0
    wait_for(lambda: device.snapshot().time > later, timeout=60, what="a second of the twin")
    assert np.allclose(controller.state()["commanded_tendons"], start, atol=2e-5)
    tip = device.snapshot().T_base_tip
    assert np.linalg.norm(tip[:3, 3] - fresh[:3, 3]) < 1e-3


def test_a_frame_in_flight_during_the_reset_does_not_send_its_stale_plan(
    robot: Robot, controller: StudioController
) -> None:
    # Hold a control frame between reading its plan (the bent arm) and commanding it, and
    # reset the twin meanwhile: the reset waits for the frame, so the frame's plan cannot
    # reach the twin after it (which would pull the reset twin back towards the bent arm).
    target = bent(robot)
    controller.play(np.array([target]), dt=0.1)
    wait_for(
        lambda: np.allclose(controller.state()["measured_tendons"], target, atol=2e-5),
        timeout=60,
        what="the arm bent over",
    )
    held, release = threading.Event(), threading.Event()
    events: list[str] = []

    def route(planned: NDArray[np.float64]) -> NDArray[np.float64]:
        first = not held.is_set()
        if first:
            held.set()
            release.wait(timeout=60)
        commanded = controller.safety.command(planned)
        if first:
            events.append("the held frame's command")
        return commanded

    def reset() -> None:
        controller.reset_twin()
        events.append("the reset")

    controller.loop.command_route = route
    wait_for(held.is_set, timeout=30, what="a frame held before its command")
    resetting = threading.Thread(target=reset)
    resetting.start()
    resetting.join(timeout=1.0)  # time for a reset that does not wait to end first
    release.set()
    resetting.join(timeout=60)
    controller.loop.command_route = None
    assert events == ["the held frame's command", "the reset"]
    later = device_time(controller) + 0.5
    wait_for(lambda: device_time(controller) > later, timeout=60, what="half a second of twin")
    start = robot.straight_tendons(extension=0.05)
    assert np.allclose(controller.state()["measured_tendons"], start, atol=2e-5)


def device_time(controller: StudioController) -> float:
    device = controller.device
    assert isinstance(device, PhysicsDevice)
    return device.snapshot().time


def test_reset_twin_is_refused_while_the_e_stop_holds_and_without_a_twin(
    robot: Robot, controller: StudioController
) -> None:
    controller.stop()
    with pytest.raises(EStopActive):
        controller.reset_twin()
    simulator = StudioController(robot, SimulatorDevice(robot))
    with pytest.raises(NoTwin, match="no twin to reset"):
        simulator.reset_twin()
