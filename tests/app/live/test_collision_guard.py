"""The collision guard in the safety layer: teleop and playback stop short of the scene's walls."""

from __future__ import annotations

import numpy as np
from origami_testing import SteppedClock

from app.devices.safety import SafetyLayer
from app.devices.simulator import SimulatorDevice
from app.grow.service import scene_collider
from app.live.collision_guard import CollisionGuard, obstacle_label
from app.live.control_loop import ControlFrame, ControlLoop
from app.live.playback import TrajectoryPlayback
from core import Robot, Target
from core.ik import solve_ik

WALL = "wall_one_hole"
SIDEWAYS = Target(position=[0.13, 0.0, 0.33], axis=[0.0, 0.0, 1.0])
"""A target (base frame) 13 cm off the hole's axis beyond the wall: the body would cross it."""


def make(*, guarded: bool = True) -> tuple[Robot, SimulatorDevice, ControlLoop, SteppedClock]:
    robot = Robot()
    clock = SteppedClock()
    sim = SimulatorDevice(robot, initial=robot.straight_tendons(extension=0.0))
    safety = SafetyLayer(sim, robot, clock=clock)
    collider = scene_collider(WALL)
    if guarded:
        guard = CollisionGuard(
            robot, collider=lambda: collider, T_world_base=lambda: collider.scene.T_world_base
        )
        safety.set_guard(guard)
    loop = ControlLoop(robot, safety, clock=clock)
    return robot, sim, loop, clock


def clearance(robot: Robot, tendons: np.ndarray) -> float:
    collider = scene_collider(WALL)
    guard = CollisionGuard(
        robot, collider=lambda: collider, T_world_base=lambda: collider.scene.T_world_base
    )
    check = guard.check(tendons)
    assert check is not None
    return check.min_clearance


def next_frame(loop: ControlLoop, clock: SteppedClock) -> ControlFrame:
    clock.now += 1.0 / 30.0
    return loop.step()


def run(
    loop: ControlLoop, sim: SimulatorDevice, clock: SteppedClock, seconds: float
) -> list[float]:
    """Step loop and simulator; returns the measured body clearance after every step (m)."""
    dt = 1.0 / 30.0
    seen: list[float] = []
    for _ in range(round(seconds / dt)):
        clock.now += dt
        loop.step()
        for _ in range(4):
            sim.step(dt / 4)
        seen.append(clearance(loop.robot, sim.read_state().measured_tendons))
    return seen


def test_obstacle_labels_name_the_wall_not_its_boxes() -> None:
    assert obstacle_label("wall/4") == "wall"
    assert obstacle_label("pillar") == "pillar"


def test_without_the_guard_teleop_drives_the_arm_into_the_wall() -> None:
    _, sim, loop, clock = make(guarded=False)
    loop.set_target(SIDEWAYS)
    assert min(run(loop, sim, clock, 6.0)) < -0.01  # what the guard prevents


def test_teleop_stops_at_the_last_safe_configuration_and_says_why() -> None:
    _, sim, loop, clock = make()
    loop.set_target(SIDEWAYS)
    seen = run(loop, sim, clock, 6.0)
    assert min(seen) > -2e-3  # never pushed into the wall (1 mm tolerance + motor settling)
    frame = next_frame(loop, clock)
    assert frame.blocked
    assert "would hit wall" in frame.rejected and "wall/" not in frame.rejected
    held = sim.read_state().measured_tendons
    run(loop, sim, clock, 1.0)
    np.testing.assert_allclose(sim.read_state().measured_tendons, held, atol=5e-4)


def test_a_safe_target_after_a_refusal_is_driven_again() -> None:
    robot, sim, loop, clock = make()
    loop.set_target(SIDEWAYS)
    run(loop, sim, clock, 4.0)
    assert next_frame(loop, clock).blocked
    straight = Target(position=[0.0, 0.0, 0.36], axis=[0.0, 0.0, 1.0])
    loop.set_target(straight)
    run(loop, sim, clock, 6.0)
    frame = next_frame(loop, clock)
    assert not frame.blocked and frame.rejected == ""
    tip = solve_ik(robot, straight).tendons
    np.testing.assert_allclose(sim.read_state().measured_tendons, tip, atol=3e-3)


def test_a_playback_into_the_wall_pauses_at_the_last_safe_sample() -> None:
    robot, sim, loop, clock = make()
    start = robot.straight_tendons(extension=0.0)
    end = solve_ik(robot, SIDEWAYS).tendons
    samples = np.linspace(start, end, 200)
    playback = TrajectoryPlayback(samples, dt=0.05)
    loop.set_playback(playback)
    seen = run(loop, sim, clock, 12.0)
    assert min(seen) > -2e-3
    status = playback.status()
    assert not status.playing and not status.finished
    assert next_frame(loop, clock).blocked
