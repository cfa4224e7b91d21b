"""The "Grow to shape" panel (in-process viser server, no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio

from app.devices.simulator import SimulatorDevice
from app.grow.plan import GrowPlan
from app.scenes.collision import SceneCollider
from app.scenes.scene import load_scene
from app.studio.panels.grow import GrowPanel
from app.studio.studio import Studio
from core import Robot, forward_kinematics
from core.kinematics import backbone_points

pytestmark = pytest.mark.processes

WALL_B_BACK = 0.43
"""World x of the back face of wall_two_holes' second wall (m)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


@pytest.fixture(scope="module")
def panel(studio: Studio) -> GrowPanel:
    return studio.grow_panel


def test_switching_the_scene_redraws_obstacles_and_resets_the_goal(panel: GrowPanel) -> None:
    panel.scene_dropdown.value = "maze"  # as a user choosing it
    assert panel.obstacles.n_obstacles == 4
    np.testing.assert_allclose(panel.goal.value, [540.0, 300.0, 100.0])
    panel.scene_dropdown.value = "wall_two_holes"
    assert panel.obstacles.n_obstacles == 16
    np.testing.assert_allclose(panel.goal.value, [500.0, 0.0, 470.0])
    assert panel.plan is None and panel.play_button.disabled


def _plan_through_two_walls(panel: GrowPanel) -> GrowPlan:
    """The heuristic plan of ``wall_two_holes``, planned as a user clicking Plan."""
    panel.select_scene("wall_two_holes")
    panel.method_dropdown.value = "heuristic"
    worker = panel.start_plan()
    assert worker is not None
    worker.join(timeout=120)
    plan = panel.plan
    assert plan is not None, panel.status.content
    return plan


def test_heuristic_plan_through_two_walls_reaches_beyond_them(panel: GrowPanel) -> None:
    plan = _plan_through_two_walls(panel)
    assert plan.status == "ok" and "collision-free" in panel.status.content
    assert plan.steps > 10 and not plan.collides.any()
    assert plan.min_clearance > 0.0
    T = panel.obstacles.T_world_stage_base
    tip_world = T[:3, :3] @ plan.backbones[-1, -1] + T[:3, 3]
    assert tip_world[0] > WALL_B_BACK
    goal = load_scene("wall_two_holes").goal
    assert goal is not None
    np.testing.assert_allclose(tip_world, goal, atol=0.005)
    # Drawn: the desired path and one trace per module tip P1..P3.
    assert panel.server.scene.get_handle_by_name("/grow/path") is not None
    for i in (1, 2, 3):
        assert panel.server.scene.get_handle_by_name(f"/grow/traces/P{i}") is not None
    assert plan.module_tips(3).shape == (3, plan.steps, 3)
    assert not panel.play_button.disabled and panel.step_slider.max == plan.steps - 1


def test_scrubbing_drives_the_controller_and_the_readout(studio: Studio, panel: GrowPanel) -> None:
    plan = panel.plan
    assert plan is not None
    panel.seek(plan.steps - 1)  # loads the growth, paused at its end
    playback = studio.controller.current_playback
    assert playback is not None and playback is panel.playback
    assert playback.owner == "Grow to shape" and playback.phase == "done"
    assert not playback.status().playing
    panel._last_check = -np.inf  # report on this frame
    frame = studio.controller.loop.step()
    np.testing.assert_allclose(frame.planned, plan.tendons[-1], atol=1e-12)
    tip_base = forward_kinematics(studio.robot, frame.planned)[:3, 3]
    tip_world = studio.T_world_base @ np.append(tip_base, 1.0)
    assert tip_world[0] > WALL_B_BACK  # the ghost (plan) is beyond the wall
    assert f"{plan.steps - 1} / {plan.steps - 1}" in panel.readout.content
    assert "Actual arm" in panel.readout.content
    panel.play()  # at the end: back to the first step, waiting for the arm to get there
    assert panel.awaiting_start and not playback.status().playing
    assert playback.status().step == 0.0
    panel.play()  # again: start at once
    assert playback.status().playing and not panel.awaiting_start
    panel.pause()
    assert not playback.status().playing


def test_the_maze_growth_rides_the_base_stage(studio: Studio, panel: GrowPanel) -> None:
    panel.select_scene("maze")
    worker = panel.start_plan()
    assert worker is not None
    worker.join(timeout=120)
    plan = panel.plan
    assert plan is not None and plan.status == "ok", panel.status.content
    assert plan.stages[0] == 0.0 and plan.stages[-1] > 0.2  # the stage inserts the arm
    panel.seek(plan.steps - 1)
    studio.controller.loop.step()
    scene = load_scene("maze")
    expected = scene.base_position + plan.stages[-1] * scene.base_axis
    robot_node = studio.server.scene.get_handle_by_name("/robot")
    assert robot_node is not None
    np.testing.assert_allclose(robot_node.position, expected, atol=1e-9)
    np.testing.assert_allclose(studio.T_world_base[:3, 3], expected, atol=1e-9)
    panel.select_scene("wall_two_holes")  # leaving the scene puts the stage back
    np.testing.assert_allclose(robot_node.position, [0.0, 0.0, 0.4], atol=1e-9)


def test_an_actual_arm_through_a_wall_is_reported_and_highlighted_red(
    running_studio: RunningStudio,
) -> None:
    robot = Robot()
    # Straight and fully extended at the height of wall_a's hole: it runs into wall_b, whose
    # hole is 5 cm higher.
    device = SimulatorDevice(robot, initial=robot.straight_tendons(extension=0.1))
    with running_studio(robot=robot, device=device, scene_name="wall_two_holes") as studio:
        panel = studio.grow_panel
        studio.controller.loop.step()
        content = panel.readout.content
        assert "COLLISION" in content and "wall_b" in content
        assert panel.obstacles.highlighted and all(
            n.startswith("wall_b/") for n in panel.obstacles.highlighted
        )
        assert panel.contact.visible  # the touching body segments are marked


def test_unknown_scene_is_reported_not_raised(panel: GrowPanel) -> None:
    assert panel.select_scene("no_such_scene") is None
    assert "not shown" in panel.status.content


def test_the_reach_past_each_wall_is_drawn_per_wall_and_clears_them(
    studio: Studio, panel: GrowPanel
) -> None:
    plan = _plan_through_two_walls(panel)
    assert plan.status == "ok"
    assert not panel.wall_nodes  # off by default
    panel.show_wall_reach.value = True  # as a user ticking it: computes in a worker
    reach = panel._wall_worker
    assert reach is not None
    reach.join(timeout=120)
    assert not reach.is_alive()
    regions = {r.wall: r for r in panel.wall_regions}
    assert set(regions) == {"wall_a", "wall_b"}
    scene = load_scene("wall_two_holes")
    collider = SceneCollider(scene)
    T = scene.T_world_base
    robot = studio.robot
    far_faces = {"wall_a": 0.28, "wall_b": 0.43}  # world x of each wall's far face (m)
    for name, region in regions.items():
        assert len(region.positions) > 100 and region.step is not None
        assert f"**{name}**" in panel.wall_readout.content
        node = panel.server.scene.get_handle_by_name(f"/grow/wall_reach/{name}")
        assert node is not None and node.visible
        world = region.positions @ T[:3, :3].T + T[:3, 3]
        assert np.all(world[:, 0] > far_faces[name])
        k = region.fixed_modules
        assert k >= 1
        np.testing.assert_array_equal(
            region.tendons[:, :k],
            np.broadcast_to(plan.tendons[region.step][:k], region.tendons[:, :k].shape),
        )
        assert np.all(region.tendons >= robot.tendon_lower) and np.all(
            region.tendons <= robot.tendon_upper
        )
        for q, p in zip(region.tendons[::50], region.positions[::50], strict=True):
            np.testing.assert_allclose(forward_kinematics(robot, q)[:3, 3], p, atol=1e-9)
            body = backbone_points(robot, q, points_per_module=10)
            assert not collider.check_body_base(body, float(robot.radii.max())).collides
    panel.show_wall_reach.value = False
    assert not any(node.visible for node in panel.wall_nodes.values())
    panel.select_scene("wall_one_hole")  # a new scene drops the old regions
    assert not panel.wall_nodes and not panel.wall_regions
    assert panel.server.scene.get_handle_by_name("/grow/wall_reach/wall_a") is None
