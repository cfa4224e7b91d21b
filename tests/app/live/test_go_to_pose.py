"""Going to a pose: the controller drives the arm along a way the collision guard lets through
at every step, or refuses before anything moves (simulator in wall_one_hole, the control loop
stepped on the test's clock)."""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import pytest

from app.devices.motion_refused import EStopActive, NoClearWay
from app.devices.simulator import SimulatorDevice
from app.grow.service import scene_collider
from app.live.collision_guard import CollisionGuard
from app.live.controller import StudioController
from app.live.way_to_pose import WAY_DT, first_refusal, way_to_pose
from core import Robot

WALL = "wall_one_hole"
THROUGH_THE_HOLE = np.array([[0.058, 0.054, 0.057], [0.082, 0.099, 0.089], [0.072, 0.027, 0.048]])
"""Bent through the hole, 22 mm clear of the wall (m)."""
SWINGS_INTO_THE_WALL = np.array(
    [[0.091, 0.037, 0.024], [0.057, 0.003, 0.080], [0.049, 0.066, 0.078]]
)
"""Clear of the wall (48 mm), but the straight line in tendon space to the compressed arm
sweeps it into the wall; retracting tip first does not."""
HEMMED_IN = np.array([[0.06, 0.04, 0.065], [0.076, 0.008, 0.098], [0.043, 0.046, 0.049]])
"""Clear of the wall (54 mm), but both ways to the compressed arm would touch it."""
INSIDE = np.array([[0.032, 0.049, 0.005], [0.004, 0.053, 0.048], [0.083, 0.002, 0.056]])
"""15 mm into the wall (a real arm powered on bent where the scene has a wall)."""


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def guard_of(robot: Robot) -> CollisionGuard:
    collider = scene_collider(WALL)
    return CollisionGuard(
        robot, collider=lambda: collider, T_world_base=lambda: collider.scene.T_world_base
    )


def clearance(guard: CollisionGuard, tendons: np.ndarray) -> float:
    check = guard.check(tendons)
    assert check is not None
    return check.min_clearance


def in_the_wall_scene(initial: np.ndarray) -> tuple[StudioController, CollisionGuard, Clock]:
    robot = Robot()
    clock = Clock()
    controller = StudioController(
        robot, SimulatorDevice(robot, initial=initial, clock=clock), clock=clock
    )
    guard = guard_of(robot)
    controller.set_collision_guard(guard)
    controller.set_contact_check(guard.contact)
    controller.loop.hold_at(initial, target=controller.tip_target(initial))  # no start-up move
    drive(controller, guard, clock, 0.5)  # the loop holds the arm while the user looks
    return controller, guard, clock


def drive(
    controller: StudioController, guard: CollisionGuard, clock: Clock, seconds: float
) -> tuple[list[float], int]:
    """Run the loop and the simulated arm; the measured clearance after every frame (m) and
    how many frames the guard refused a command."""
    device = controller.device
    assert isinstance(device, SimulatorDevice)
    dt = 1.0 / 30.0
    seen: list[float] = []
    refused = 0
    for _ in range(round(seconds / dt)):
        clock.now += dt
        refused += controller.loop.step().blocked
        for _ in range(4):
            device.step(dt / 4)
        seen.append(clearance(guard, device.read_state().measured_tendons))
    return seen, refused


def test_an_arm_through_the_hole_reaches_the_compressed_arm_clear_of_the_wall() -> None:
    controller, guard, clock = in_the_wall_scene(THROUGH_THE_HOLE)
    robot = controller.robot
    handle = controller.go_to_pose(robot.straight_tendons(), name="to the start pose", owner="t")
    assert handle.name.startswith("to the start pose (") and handle.owner == "t"
    seen, refused = drive(controller, guard, clock, handle.status().steps * WAY_DT + 3.0)
    assert handle.phase == "done" and refused == 0
    assert min(seen) > 0.005  # positive clearance all the way
    np.testing.assert_allclose(controller.measured_tendons(), robot.straight_tendons(), atol=2e-3)
    assert controller.state()["contact"]["clearance"] > 0.05


def test_the_way_retracts_tip_first_where_the_straight_line_would_hit_the_wall() -> None:
    robot = Robot()
    guard = guard_of(robot)
    assert clearance(guard, SWINGS_INTO_THE_WALL) > 0.04
    straight = np.linspace(SWINGS_INTO_THE_WALL, robot.straight_tendons(), 200)
    refusal = first_refusal(guard, straight)
    assert refusal is not None and refusal.obstacles == ("wall",)
    way = way_to_pose(
        robot,
        SWINGS_INTO_THE_WALL,
        robot.straight_tendons(),
        guard=guard,
        max_tendon_speed=robot.actuation.max_tendon_speed,
    )
    assert way.how == "retracting tip first"
    assert first_refusal(guard, way.tendons) is None
    assert min(clearance(guard, q) for q in way.tendons) > 0.01
    np.testing.assert_array_equal(way.tendons[0], SWINGS_INTO_THE_WALL)
    np.testing.assert_allclose(way.tendons[-1], robot.straight_tendons(), atol=1e-12)
    # Within the tendon speed limit at every sample.
    speed = np.abs(np.diff(way.tendons, axis=0)).max() / way.dt
    assert speed <= robot.actuation.max_tendon_speed


def test_without_a_way_the_guard_lets_through_nothing_moves_and_the_wall_is_named() -> None:
    controller, guard, clock = in_the_wall_scene(HEMMED_IN)
    with pytest.raises(NoClearWay, match=r"would hit wall \(clearance -\d") as refused:
        controller.go_to_pose(controller.robot.straight_tendons(), name="start", owner="t")
    assert "retracting tip first" in refused.value.reason
    assert "straight in tendon space" in refused.value.reason
    assert controller.loop.playback is None and controller.current_playback is None
    drive(controller, guard, clock, 1.0)
    np.testing.assert_allclose(controller.measured_tendons(), HEMMED_IN, atol=1e-3)


def test_from_inside_the_wall_the_way_only_ever_leads_out() -> None:
    controller, guard, clock = in_the_wall_scene(INSIDE)
    start = clearance(guard, INSIDE)
    assert start < -0.01
    handle = controller.go_to_pose(controller.robot.straight_tendons(), name="out", owner="t")
    seen, refused = drive(controller, guard, clock, handle.status().steps * WAY_DT + 3.0)
    assert handle.phase == "done" and refused == 0
    inside = [c for c in seen if c < 0.0]
    assert inside and all(b >= a - 1e-4 for a, b in pairwise(inside))
    first_out = next(i for i, c in enumerate(seen) if c >= 0.0)
    assert min(seen[first_out:]) > 0.0  # once out, it stays out
    assert controller.state()["contact"]["clearance"] > 0.05


def test_the_estop_refuses_the_way() -> None:
    controller, _, _ = in_the_wall_scene(THROUGH_THE_HOLE)
    controller.stop()
    with pytest.raises(EStopActive):
        controller.go_to_pose(controller.robot.straight_tendons(), name="start", owner="t")
    assert controller.loop.playback is None


def test_the_state_reports_the_measured_arms_clearance() -> None:
    controller, guard, _ = in_the_wall_scene(INSIDE)
    contact = controller.state()["contact"]
    assert contact["collides"] and contact["obstacles"] == ["wall"]
    assert contact["clearance"] == pytest.approx(clearance(guard, INSIDE), abs=1e-3)
