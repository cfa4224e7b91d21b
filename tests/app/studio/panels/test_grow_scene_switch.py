"""Grow to shape: a scene is not shown with the arm inside its obstacles, Play growth does not
start from inside one, and the goal goes back to the scene's (in-process viser server, the
simulated arm where the test puts it, no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio

from app.devices.simulator import SimulatorDevice
from app.studio.studio import Studio
from core import Robot

pytestmark = pytest.mark.processes

BENT = np.array([[0.019, 0.039, 0.048], [0.036, 0.036, 0.036], [0.051, 0.032, 0.023]])
"""The arm bent by teleop in the default scene (tip near (0.09, 0.03, 0.33) m); mounted as in
wall_one_hole it runs through the wall (about -20 mm)."""
INSIDE = np.array([[0.032, 0.049, 0.005], [0.004, 0.053, 0.048], [0.083, 0.002, 0.056]])
"""15 mm into wall_one_hole's wall."""


@pytest.fixture(scope="module")
def bent(running_studio: RunningStudio) -> Iterator[Studio]:
    """The default scene, the arm bent (the control loop not running: it stays so)."""
    robot = Robot()
    with running_studio(robot=robot, device=SimulatorDevice(robot, initial=BENT)) as studio:
        yield studio


def test_a_scene_whose_wall_the_arm_is_in_is_refused_and_the_start_pose_offered(
    bent: Studio,
) -> None:
    panel = bent.grow_panel
    panel.select_scene("default")
    panel.scene_dropdown.value = "wall_one_hole"  # as a user choosing it
    assert panel.obstacles.scene is not None and panel.obstacles.scene.name == "default"
    assert panel.scene_dropdown.value == "default" and panel.obstacles.n_obstacles == 0
    assert panel.pending_scene is not None and panel.pending_scene.name == "wall_one_hole"
    text = panel.scene_readout.content
    assert "**wall_one_hole not shown**" in text
    assert "the arm as it stands would be inside wall (clearance -" in text
    clearance = float(text.split("(clearance ")[1].split(" mm")[0])
    assert clearance < -10.0
    assert "**Go to the scene's start pose**" in text
    assert bent.collision_guard.contact(bent.controller.measured_tendons()) is None

    panel.scene_dropdown.value = "inverted_s"  # nothing there to be inside: shown as before
    assert panel.obstacles.scene is not None and panel.obstacles.scene.name == "inverted_s"
    assert panel.pending_scene is None and panel.scene_readout.content == ""


def test_reset_goal_puts_the_scenes_goal_back(bent: Studio) -> None:
    panel = bent.grow_panel
    scene = panel.select_scene("default")
    assert scene is not None
    offered = panel.goal.value
    panel.goal.value = (120.0, -40.0, 300.0)  # as typed
    np.testing.assert_allclose(panel.goal_marker.position, [0.12, -0.04, 0.3])
    panel.reset_goal()
    assert panel.goal.value == offered
    np.testing.assert_allclose(panel.goal_marker.position, np.asarray(offered) * 1e-3, atol=1e-4)
    panel.select_scene("inverted_s")  # grows along its path: no goal to reset
    assert panel.reset_goal_button.disabled and panel.goal.disabled


def test_play_growth_is_refused_while_the_arm_is_inside_a_wall(
    running_studio: RunningStudio,
) -> None:
    robot = Robot()
    device = SimulatorDevice(robot, initial=INSIDE)  # a real arm powered on bent: no choice
    with running_studio(robot=robot, device=device, scene_name="wall_one_hole") as studio:
        panel = studio.grow_panel
        panel.method_dropdown.value = "heuristic"
        worker = panel.start_plan()
        assert worker is not None
        worker.join(timeout=120)
        plan = panel.plan
        assert plan is not None and plan.status == "ok", panel.status.content
        assert not panel.play()
        assert "**Play growth refused**: the arm is inside wall (clearance -15" in (
            panel.readout.content
        )
        assert panel.playback is None and studio.controller.current_playback is None
        panel._last_check = -np.inf  # the next frame reports
        studio.controller.loop.step()
        assert "Play growth refused" in panel.readout.content  # kept while the arm is inside
        assert "Actual arm in COLLISION" in panel.readout.content
