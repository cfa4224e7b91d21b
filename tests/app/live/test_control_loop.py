"""The control loop: latest target -> IK -> safety layer -> device, and playback."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from origami_testing import SteppedClock

from app.devices.motion_refused import ESTOP_MESSAGE, EStopActive
from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from app.live.control_loop import ControlLoop
from app.live.playback import TrajectoryPlayback
from core import Robot, Target, forward_kinematics


def make(start: float = 0.05) -> tuple[Robot, SimulatorDevice, ControlLoop, SteppedClock]:
    robot = Robot()
    clock = SteppedClock()
    sim = SimulatorDevice(robot, initial=robot.straight_tendons(extension=start))
    loop = ControlLoop(robot, SafetyLayer(sim, robot, clock=clock), clock=clock)
    return robot, sim, loop, clock


def run(loop: ControlLoop, sim: SimulatorDevice, clock: SteppedClock, seconds: float) -> None:
    dt = 1.0 / 30.0
    for _ in range(round(seconds / dt)):
        clock.now += dt
        loop.step()
        for _ in range(4):
            sim.step(dt / 4)


def test_the_arm_follows_a_moved_target() -> None:
    robot, sim, loop, clock = make()
    start_tip = forward_kinematics(robot, sim.read_state().measured_tendons)[:3, 3]
    goal = start_tip + np.array([0.04, -0.02, -0.03])
    loop.set_target(Target(position=goal, axis=[0.0, 0.0, 1.0]))
    frame = loop.step()
    assert frame.solved and frame.solution is not None
    assert frame.solution.status == "converged"
    run(loop, sim, clock, 4.0)
    frame = loop.step()
    assert not frame.solved  # the target did not change: no new solve
    tip = forward_kinematics(robot, frame.measured)[:3, 3]
    assert np.linalg.norm(tip - goal) < 2e-3
    np.testing.assert_allclose(sim.read_state().commanded_tendons, frame.commanded)


def test_only_the_latest_target_is_solved() -> None:
    robot, _, loop, _ = make()
    tip = forward_kinematics(robot, robot.straight_tendons(extension=0.05))[:3, 3]
    for dx in np.linspace(0.0, 0.03, 10):
        loop.set_target(Target(position=tip + np.array([dx, 0.0, 0.0]), axis=[0.0, 0.0, 1.0]))
    frame = loop.step()
    assert frame.solution is not None
    assert np.linalg.norm(frame.solution.T_base_tip[:3, 3] - (tip + np.array([0.03, 0, 0]))) < 1e-4


def test_unreachable_target_gets_best_effort_within_bounds() -> None:
    robot, sim, loop, clock = make()
    loop.set_target(Target(position=[0.6, 0.0, 0.1], axis=[0.0, 0.0, 1.0]))
    frame = loop.step()
    assert frame.solution is not None and frame.solution.status != "converged"
    run(loop, sim, clock, 1.0)
    commanded = sim.read_state().commanded_tendons
    assert np.all(commanded >= robot.tendon_lower) and np.all(commanded <= robot.tendon_upper)


def test_commands_are_rate_limited_on_the_way_to_the_device() -> None:
    robot, _, loop, clock = make(start=0.0)
    tip = forward_kinematics(robot, robot.straight_tendons(extension=0.1))[:3, 3]
    loop.set_target(Target(position=tip, axis=[0.0, 0.0, 1.0]))
    loop.step()
    clock.now += 0.1
    frame = loop.step()
    assert frame.planned.max() > 0.09
    assert frame.commanded.max() <= robot.actuation.max_tendon_speed * 0.1 + 1e-9


def test_playback_drives_the_device_and_estop_halts_it() -> None:
    _, sim, loop, clock = make(start=0.0)
    path = np.linspace(0.0, 0.02, 11)[:, None, None] * np.ones((1, 3, 3))
    playback = TrajectoryPlayback(path, dt=0.1)
    loop.set_playback(playback)
    run(loop, sim, clock, 2.0)
    status = playback.status()
    assert status.finished and not status.playing
    np.testing.assert_allclose(sim.read_state().commanded_tendons, 0.02)
    loop.safety.estop()
    held = sim.read_state().commanded_tendons
    playback.seek(0)
    playback.play()
    run(loop, sim, clock, 0.5)
    np.testing.assert_allclose(sim.read_state().commanded_tendons, held)


def test_thread_runs_and_stops() -> None:
    _, _, loop, _ = make()
    frames = []
    loop.on_frame = frames.append
    before = set(threading.enumerate())
    loop.start()
    (thread,) = [t for t in threading.enumerate() if t not in before and t.name == "control-loop"]
    try:
        deadline = time.monotonic() + 10.0
        while len(frames) < 5 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        loop.stop()
    assert len(frames) >= 5
    assert not thread.is_alive()  # stop() joined it: no frame can follow


def test_the_estop_holds_every_source_of_motion() -> None:
    robot, sim, loop, clock = make()
    samples = np.linspace(robot.straight_tendons(extension=0.05), robot.tendon_upper * 0.8, 50)
    playback = TrajectoryPlayback(samples, dt=0.05)
    loop.set_playback(playback)
    run(loop, sim, clock, 0.5)
    loop.safety.estop()
    step_at_stop = playback.status().step
    measured_at_stop = sim.read_state().measured_tendons
    for refused in (
        lambda: loop.set_target(Target(position=[0.03, 0.0, 0.35])),
        lambda: loop.set_playback(TrajectoryPlayback(samples, dt=0.05)),
        loop.resume_playback,
        lambda: loop.safety.command(samples[-1]),
    ):
        with pytest.raises(EStopActive, match="Reset the e-stop first"):
            refused()
    playback.play()  # a panel that bypasses the loop is held too
    run(loop, sim, clock, 2.0)
    frame = loop.step()
    assert frame.held and frame.rejected == ESTOP_MESSAGE
    assert playback.status().step == step_at_stop and not playback.status().playing
    np.testing.assert_allclose(frame.planned, frame.measured)  # the ghost shows "held"
    np.testing.assert_allclose(sim.read_state().measured_tendons, measured_at_stop, atol=1e-4)


def test_a_playback_that_ends_moves_the_target_to_its_last_tip() -> None:
    robot, sim, _, clock = make()
    moved: list[Target] = []
    loop = ControlLoop(
        robot, SafetyLayer(sim, robot, clock=clock), clock=clock, on_target=moved.append
    )
    end = robot.straight_tendons(extension=0.05) + np.array([0.02, 0.0, 0.0])
    loop.set_playback(
        TrajectoryPlayback(np.linspace(sim.read_state().measured_tendons, end, 10), dt=0.05)
    )
    run(loop, sim, clock, 1.5)
    assert moved, "no target announced at the end"
    tip = forward_kinematics(robot, end)[:3, 3]
    np.testing.assert_allclose(moved[-1].position, tip, atol=1e-9)
    np.testing.assert_allclose(loop.target.position, tip, atol=1e-9)
    loop.set_playback(None)  # back to teleop: IK from the end state meets its own tip
    run(loop, sim, clock, 1.0)
    np.testing.assert_allclose(sim.read_state().commanded_tendons, end, atol=1e-3)


def test_the_first_solve_says_it_loaded_kernels_and_later_ones_do_not() -> None:
    _, _, loop, clock = make()
    loop.set_target(Target(position=[0.02, 0.0, 0.3], axis=[0.0, 0.0, 1.0]))
    first = loop.step()
    assert first.solved and first.first_use in ("compiling", "loading")
    loop.set_target(Target(position=[0.03, 0.0, 0.3], axis=[0.0, 0.0, 1.0]))
    clock.now += 0.1
    second = loop.step()
    assert second.solved and second.first_use == ""
