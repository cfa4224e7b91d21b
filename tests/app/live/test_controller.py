"""The studio controller: the StudioPort the REST API and the GUI share, and the one owner of
motion: which playback is current and who started it, whether it or the teleop target drives
the arm, where the plans go and what the measured arm touches (on the simulator, the control
loop stepped on the test's clock)."""

from __future__ import annotations

import numpy as np
import pytest
from origami_testing import SteppedClock, wait_for

from app.devices.motion_refused import EStopActive
from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.live.port import StudioPort
from core import Robot, Target, forward_kinematics
from core.errors import InvalidInput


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


def on_clock(*, initial: np.ndarray | None = None) -> tuple[StudioController, SteppedClock]:
    robot = Robot()
    clock = SteppedClock()
    device = SimulatorDevice(robot, initial=initial, clock=clock)
    return StudioController(robot, device, clock=clock), clock


def run(controller: StudioController, clock: SteppedClock, seconds: float) -> None:
    """Run the control loop and the simulated arm for ``seconds`` of the test's clock."""
    device = controller.device
    assert isinstance(device, SimulatorDevice)
    dt = 1.0 / 30.0
    for _ in range(round(seconds / dt)):
        clock.now += dt
        controller.loop.step()
        for _ in range(4):
            device.step(dt / 4)


def sweep(robot: Robot, steps: int = 60) -> np.ndarray:
    """A trajectory (K, N, 3) from the compressed arm to a bent one."""
    end = robot.straight_tendons(extension=0.04) + np.array([0.03, 0.0, 0.0])
    return np.linspace(robot.straight_tendons(extension=0.0), end, steps)


def measured_tip(controller: StudioController) -> np.ndarray:
    return forward_kinematics(controller.robot, controller.measured_tendons())[:3, 3]


def test_the_target_follows_the_arm_while_a_playback_drives_it() -> None:
    controller, clock = on_clock()
    handle = controller.play(sweep(controller.robot), dt=0.1, name="sweep", owner="test")
    assert handle.current and handle.owner == "test" and handle.name == "sweep"
    assert controller.current_playback is handle
    for _ in range(10):
        run(controller, clock, 0.3)
        frame = controller.loop.latest
        assert frame is not None and frame.source == "playback"
        assert handle.phase == "playing"
        robot = controller.robot
        arm = np.clip(frame.measured, robot.tendon_lower, robot.tendon_upper)
        tip = forward_kinematics(robot, arm)[:3, 3]
        np.testing.assert_allclose(frame.target.position, tip, atol=1e-9)
        np.testing.assert_allclose(controller.state()["target"]["position"], tip, atol=1e-9)
    run(controller, clock, 4.0)
    assert handle.phase == "done" and handle.current
    last = forward_kinematics(controller.robot, sweep(controller.robot)[-1])[:3, 3]
    np.testing.assert_allclose(controller.target.position, last, atol=1e-9)


def test_a_target_during_a_playback_pauses_it_and_starts_from_the_measured_arm() -> None:
    controller, clock = on_clock()
    robot = controller.robot
    handle = controller.play(sweep(robot), dt=0.1, owner="test")
    run(controller, clock, 2.0)
    before = controller.measured_tendons()
    step = handle.status().step
    T_base_gizmo = forward_kinematics(robot, before)  # the gizmo sits on the measured tip
    T_base_gizmo[:3, 3] += [0.002, 0.0, 0.0]  # a few pixels' drag
    nudged = Target.from_transform(T_base_gizmo)
    controller.set_target(nudged, source="gizmo")
    assert handle.phase == "paused" and handle.current and not handle.drives
    assert handle.note == "you took over with the gizmo"
    controller.loop.step()  # the first frame after the drag
    state = controller.state()
    assert np.abs(np.asarray(state["planned_tendons"]) - before).max() < 3e-3
    assert np.abs(np.asarray(state["commanded_tendons"]) - before).max() < 3e-3
    assert state["playback"]["drives"] is False and not state["playback"]["playing"]
    run(controller, clock, 2.0)
    assert handle.status().step == step  # the playback's clock stopped
    assert np.linalg.norm(measured_tip(controller) - nudged.position) < 2e-3  # teleop drives
    np.testing.assert_allclose(controller.state()["target"]["position"], nudged.position)
    controller.resume_playback(handle)
    assert handle.phase == "playing" and handle.note == ""
    run(controller, clock, 0.5)
    assert handle.status().step > step


def test_a_new_playback_stops_the_one_before_and_says_who_took_over() -> None:
    controller, clock = on_clock()
    first = controller.play(sweep(controller.robot), dt=0.1, owner="LED paths")
    run(controller, clock, 1.0)
    second = controller.play(sweep(controller.robot)[::-1], dt=0.1, owner="Trajectory playback")
    assert first.phase == "stopped" and first.note == "Trajectory playback took over"
    assert second.phase == "playing" and controller.current_playback is second
    with pytest.raises(InvalidInput) as refused:
        controller.resume_playback(first)
    assert refused.value.field == "playback"
    with pytest.raises(InvalidInput):
        controller.seek_playback(first, 0.0)
    assert not controller.stop_playback(first)
    assert second.phase == "playing"
    run(controller, clock, 0.5)
    assert controller.stop_playback(second)
    assert second.phase == "stopped" and controller.current_playback is None
    held = controller.measured_tendons()
    np.testing.assert_allclose(controller.target.position, measured_tip(controller), atol=1e-9)
    run(controller, clock, 1.0)
    assert np.abs(controller.measured_tendons() - held).max() < 1e-3  # it holds there


def test_seeking_a_taken_over_playback_gives_it_the_arm_again() -> None:
    controller, clock = on_clock()
    samples = sweep(controller.robot)
    handle = controller.play(samples, dt=0.1, owner="test")
    run(controller, clock, 1.0)
    controller.set_target(Target(position=measured_tip(controller)), source="api")
    assert handle.note == "a REST target took over" and not handle.drives
    controller.seek_playback(handle, 30.0)
    assert handle.drives and handle.phase == "paused" and handle.note == ""
    run(controller, clock, 3.0)
    assert np.abs(controller.measured_tendons() - samples[30]).max() < 1e-3


def test_the_estop_and_its_reset_end_the_playback_and_say_so() -> None:
    controller, clock = on_clock()
    handle = controller.play(sweep(controller.robot), dt=0.1, owner="test")
    run(controller, clock, 1.0)
    controller.stop()
    assert handle.phase == "paused" and handle.note == "E-STOP"
    with pytest.raises(EStopActive):
        controller.resume_playback(handle)
    controller.reset_estop()
    assert handle.phase == "stopped" and controller.current_playback is None
    assert handle.note == "the e-stop reset dropped it"


def test_routed_commands_go_through_the_feedback_loop() -> None:
    from app.devices.mocap import SimulatedMocap
    from core.control import ModelMismatch

    controller, clock = on_clock()
    device = controller.device
    assert isinstance(device, SimulatorDevice)
    mocap = SimulatedMocap().start(controller.mocap_truth(ModelMismatch.random(Robot(), seed=1)))
    feedback = controller.feedback_loop(mocap)
    try:
        controller.route_commands(feedback)
        sent = device.commands_received
        run(controller, clock, 0.3)
        assert device.commands_received == sent  # the loop's plans went to the feedback loop
        wait_for(feedback.step, what="a mocap sample the feedback loop sends on")
        assert device.commands_received == sent + 1
        controller.route_commands(None)
        run(controller, clock, 0.1)
        assert device.commands_received > sent + 1  # straight to the safety layer again
    finally:
        mocap.close()


def test_every_frame_carries_the_measured_arms_contact_with_the_scene() -> None:
    from app.grow.service import scene_collider
    from app.live.collision_guard import CollisionGuard
    from app.scenes.scene import load_scene

    robot = Robot()
    controller, clock = on_clock(initial=robot.straight_tendons(extension=0.1))
    scene = load_scene("wall_two_holes")
    guard = CollisionGuard(
        robot,
        collider=lambda: scene_collider("wall_two_holes"),
        T_world_base=lambda: scene.T_world_base,
    )
    frame = controller.loop.step()
    assert frame.contact is None  # no check installed
    controller.set_contact_check(guard.contact)
    clock.now += 1.0
    frame = controller.loop.step()
    assert frame.contact is not None and frame.contact.check.collides
    assert frame.contact.obstacles == ("wall_b",)
    assert all(name.startswith("wall_b/") for name in frame.contact.touching)
    check = guard.check(frame.measured)
    assert check is not None and frame.contact.check.min_clearance == check.min_clearance
