"""Switching scenes with the arm in the way, in a real browser (headless Chromium).

One in-process studio on the simulator, its control loop running. The user bends the arm, picks
a scene whose wall the arm would be inside: the scene is not shown (the notice names the wall
and the clearance), and "Go to the scene's start pose" takes the arm to the start pose along a
way clear of what is shown, then shows the scene. Every control frame's clearance is recorded:
the arm is never inside an obstacle of the scene drawn. "Reset goal to the scene's" puts a
typed goal back. (Play growth with the arm inside a wall: ``test_grow_inside_wall.py``.)
"""

from __future__ import annotations

import re
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.live.control_loop import ControlFrame
from app.scenes.scene import load_scene
from app.studio.studio import Studio
from core import Target, forward_kinematics

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 900}
AT_POSE = 2e-3
"""Largest tendon distance (m) of the measured arm to a pose it has reached."""
THROUGH_THE_HOLE = np.array([[0.058, 0.054, 0.057], [0.082, 0.099, 0.089], [0.072, 0.027, 0.048]])
"""Bent through wall_one_hole's hole, 22 mm clear of its wall; in wall_two_holes it would be
inside wall_b (m)."""


class Clearances:
    """Every control frame's (scene drawn, measured clearance to it in m or None without
    obstacles) while recording."""

    def __init__(self, studio: Studio) -> None:
        self.studio = studio
        self.rows: list[tuple[str, float | None]] = []
        self.recording = False
        self._lock = threading.Lock()
        studio.controller.add_frame_listener(self._on_frame)

    def _on_frame(self, frame: ControlFrame) -> None:
        if not self.recording:
            return
        scene = self.studio.scene_obstacles.scene
        clearance = None if frame.contact is None else frame.contact.check.min_clearance
        with self._lock:
            self.rows.append((scene.name if scene is not None else "", clearance))

    def start(self) -> None:
        with self._lock:
            self.rows = []
        self.recording = True

    def stop(self) -> list[tuple[str, float | None]]:
        self.recording = False
        with self._lock:
            return list(self.rows)


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def clearances(studio: Studio) -> Clearances:
    return Clearances(studio)


def measured(studio: Studio) -> np.ndarray:
    return np.asarray(studio.controller.state()["measured_tendons"])


def scene_shown(studio: Studio) -> str:
    scene = studio.scene_obstacles.scene
    return "" if scene is None else scene.name


def open_grow_panel(page: Any) -> None:
    """Open the "Grow to shape" folder unless it is open (a second click would close it)."""
    button = page.get_by_role("button", name="Go to the scene's start pose")
    if not button.is_visible():
        page.get_by_text("Grow to shape", exact=True).click()
    button.wait_for(timeout=30_000)


def choose_scene(page: Any, name: str) -> None:
    open_grow_panel(page)
    page.get_by_role("combobox", name="Scene", exact=True).click()
    page.get_by_role("option", name=name, exact=True).click()


def dropdown_shows(page: Any, name: str) -> bool:
    return page.get_by_role("combobox", name="Scene", exact=True).input_value() == name


def straight_in(studio: Studio, page: Any, scene: str) -> None:
    """No playback, the arm straight (Reset to straight), ``scene`` shown."""
    controller = studio.controller
    current = controller.current_playback
    if current is not None:
        controller.stop_playback(current)
    assert studio.grow_panel.select_scene("default") is not None  # nothing to be inside
    # Not the button: its callback may run after the test has set a new target, and undo it.
    controller.reset_to_straight()
    straight = studio.robot.straight_tendons(extension=0.05)
    wait_for(
        lambda: np.abs(measured(studio) - straight).max() < AT_POSE,
        timeout=60.0,
        what="a straight arm",
    )
    if scene != "default":
        choose_scene(page, scene)  # the straight arm passes every wall's hole
        wait_for(lambda: scene_shown(studio) == scene, timeout=60.0, what=f"{scene} shown")


def test_a_bent_arm_is_not_drawn_through_the_new_scenes_wall(
    studio: Studio, page: Any, clearances: Clearances
) -> None:
    controller, panel = studio.controller, studio.grow_panel
    straight_in(studio, page, "default")
    target = Target(position=[0.09, 0.03, 0.33], axis=[0.0, 0.0, 1.0])
    controller.set_target(target)  # as a dragged gizmo or POST /studio/target
    wait_for(
        lambda: (
            np.linalg.norm(
                forward_kinematics(studio.robot, measured(studio))[:3, 3] - target.position
            )
            < 2e-3
        ),
        timeout=120.0,  # the first solve loads the IK kernels, slow on a busy machine
        what="the arm bent to the target",
    )
    wait_for(
        lambda: (
            np.abs(measured(studio) - np.asarray(controller.state()["planned_tendons"])).max()
            < 5e-4
        ),
        what="the arm at rest",
    )
    inside = panel.obstacles.arm_contact(measured(studio), scene=load_scene("wall_one_hole"))
    assert inside is not None and inside.check.min_clearance < -0.01  # as the user reported

    clearances.start()
    choose_scene(page, "wall_one_hole")
    page.get_by_text("wall_one_hole not shown", exact=False).first.wait_for(timeout=20_000)
    notice = page.get_by_text(re.compile(r"would be inside wall \(clearance -\d+\.\d mm\)"))
    notice.first.wait_for(timeout=10_000)
    said = re.search(r"inside wall \(clearance (-\d+\.\d) mm\)", panel.scene_readout.content)
    assert said is not None and float(said[1]) == pytest.approx(
        inside.check.min_clearance * 1e3, abs=1.0
    )
    wait_for(lambda: dropdown_shows(page, "default"), what="the dropdown back at default")
    assert scene_shown(studio) == "default" and panel.obstacles.n_obstacles == 0

    page.get_by_role("button", name="Go to the scene's start pose").click()
    page.get_by_text("Going to wall_one_hole's start pose", exact=False).first.wait_for(
        timeout=20_000
    )
    wait_for(lambda: scene_shown(studio) == "wall_one_hole", timeout=90.0, what="the scene")
    start_pose = studio.robot.straight_tendons()
    assert np.abs(measured(studio) - start_pose).max() < AT_POSE
    wait_for(lambda: dropdown_shows(page, "wall_one_hole"), what="the dropdown at wall_one_hole")
    assert panel.obstacles.n_obstacles > 0 and panel.scene_readout.content == ""
    contact = wait_for(lambda: controller.state()["contact"], what="the clearance to the wall")
    assert not contact["collides"] and contact["clearance"] > 0.05
    wait_for(lambda: any(s == "wall_one_hole" and c for s, c in clearances.rows), what="checks")
    rows = clearances.stop()
    inside_rows = [(s, c) for s, c in rows if c is not None and c <= 0.0]
    assert not inside_rows, f"drawn inside an obstacle: {inside_rows[:3]}"
    assert "COLLISION" not in studio.readout.content


def test_the_way_to_the_start_pose_keeps_clear_of_the_scene_shown(
    studio: Studio, page: Any, clearances: Clearances
) -> None:
    controller, panel = studio.controller, studio.grow_panel
    straight_in(studio, page, "wall_one_hole")  # a clear arm switches as before
    assert panel.pending_scene is None and panel.scene_readout.content == ""
    way_in = np.linspace(measured(studio), THROUGH_THE_HOLE, 80)  # as POST /studio/play
    handle = controller.play(way_in, dt=0.05, name="through the hole")
    wait_for(lambda: handle.phase == "done", timeout=60.0, what="the arm through the hole")
    wait_for(
        lambda: np.abs(measured(studio) - THROUGH_THE_HOLE).max() < AT_POSE,
        timeout=60.0,
        what="the measured arm through the hole",
    )

    clearances.start()
    choose_scene(page, "wall_two_holes")
    page.get_by_text("wall_two_holes not shown", exact=False).first.wait_for(timeout=20_000)
    page.get_by_text(re.compile(r"would be inside wall_b \(clearance -")).first.wait_for(
        timeout=10_000
    )
    assert scene_shown(studio) == "wall_one_hole"
    page.get_by_role("button", name="Go to the scene's start pose").click()
    wait_for(lambda: scene_shown(studio) == "wall_two_holes", timeout=90.0, what="the scene")
    assert np.abs(measured(studio) - studio.robot.straight_tendons()).max() < AT_POSE
    wait_for(lambda: any(s == "wall_two_holes" and c for s, c in clearances.rows), what="checks")
    rows = clearances.stop()
    along = [c for s, c in rows if s == "wall_one_hole"]
    assert along and all(c is not None for c in along)
    assert min(c for c in along if c is not None) > 0.0  # clear of wall_one_hole all the way
    assert all(c is not None and c > 0.0 for s, c in rows if s == "wall_two_holes")
    contact = controller.state()["contact"]
    assert contact is not None and contact["clearance"] > 0.0


def test_reset_goal_puts_a_typed_goal_back_to_the_scenes(studio: Studio, page: Any) -> None:
    panel = studio.grow_panel
    straight_in(studio, page, "wall_one_hole")
    open_grow_panel(page)
    box = page.locator(
        "xpath=//p[normalize-space()='Goal (mm, world)']/ancestor::div"
        "[contains(@class,'mantine-Flex-root')][1]//input"
    )
    box.click()
    box.press("Control+a")
    box.press_sequentially("200, -50, 300", delay=40)
    wait_for(lambda: panel.goal.value == (200.0, -50.0, 300.0), what="the typed goal in use")
    page.get_by_role("button", name="Reset goal to the scene's").click()
    wait_for(lambda: panel.goal.value == (480.0, 0.0, 460.0), what="wall_one_hole's goal")
    wait_for(lambda: box.input_value() == "480, 0, 460", what="the field showing it")
    np.testing.assert_allclose(panel.goal_marker.position, [0.48, 0.0, 0.46], atol=1e-6)
