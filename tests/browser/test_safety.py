"""The studio never moves the arm by surprise, in a real browser (headless Chromium).

One in-process studio on the simulator, with its REST API on another free port, shared by the
tests of this file; each test sets up what it needs (e-stop, scene), so any one runs alone: a
REST target keeps its own kind; while the e-stop is active Play, REST targets and trajectories
are refused with one message and a dragged gizmo springs back to the held tip ("held"); the
reset moves nothing; a playback's end brings the gizmo to the tip; in ``wall_one_hole`` a
teleop drag into the wall stops at the last safe configuration and says why; a growth plan
through the wall is "collides" and cannot be played. Saves the screenshots
``docs/estop_held.png`` and ``docs/teleop_wall.png``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from origami_testing import (
    RunningStudio,
    control_frames,
    dismiss_webgl_notice,
    drag_gizmo,
    idle,
    snap_target_to_tip,
    studio_api,
    wait_for,
)

from app.devices.motion_refused import ESTOP_MESSAGE
from app.studio.studio import BLOCKED_COLOUR, Studio
from core import forward_kinematics

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 800}


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def api(studio: Studio, tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    with studio_api(studio, db_path=tmp_path_factory.mktemp("safety") / "jobs.db") as client:
        yield client


@pytest.fixture(autouse=True)
def moving_freely(studio: Studio) -> None:
    """Each test starts with the e-stop clear and no playback."""
    idle(studio)


def stopped(studio: Studio) -> None:
    """The e-stop active and a held frame shown, the arm still."""
    controller = studio.controller
    controller.stop()
    wait_for(
        lambda: (frame := controller.loop.latest) is not None and frame.held,
        what="a held frame",
    )


def straight_in(studio: Studio, page: Any, scene: str) -> None:
    """The arm straight, ``scene`` shown and the page reloaded on its initial camera."""
    panel = studio.grow_panel
    # Not the button: its callback may run after the test has set a new target, and undo it.
    studio.controller.reset_to_straight()
    straight = studio.robot.straight_tendons(extension=0.05)
    wait_for(
        lambda: np.abs(measured(studio) - straight).max() < 1e-3,
        timeout=60.0,
        what="a straight arm",
    )
    shown = panel.obstacles.scene
    if shown is None or shown.name != scene:
        assert panel.select_scene(scene) is not None  # the straight arm passes the hole
    # A fresh page has the scene's initial camera, reported back in full before any drag (a
    # camera moved by the server is not always reported back, which breaks projecting).
    page.reload()
    page.get_by_role("button", name="Snap target to tip").wait_for(timeout=30_000)
    dismiss_webgl_notice(page)


def tip_world(studio: Studio, tendons: Any) -> np.ndarray:
    tip = forward_kinematics(studio.robot, np.asarray(tendons))[:3, 3]
    return (studio.T_world_base @ np.append(tip, 1.0))[:3]


def measured(studio: Studio) -> np.ndarray:
    return np.asarray(studio.controller.state()["measured_tendons"])


def test_a_rest_target_keeps_its_full_rotation(
    studio: Studio, api: httpx.Client, page: Any
) -> None:
    assert studio.kind.value == "Position + axis"  # the GUI's target type
    bent = np.array([[0.02, 0.0, 0.0], [0.0, 0.03, 0.0], [0.01, 0.01, 0.04]])
    pose = forward_kinematics(studio.robot, bent)  # a pose the arm reaches, twist and all
    response = api.post(
        "/api/v1/studio/target",
        json={"position": pose[:3, 3].tolist(), "rotation": pose[:3, :3].tolist()},
    )
    assert response.status_code == 200
    assert response.json()["target_kind"] == "pose"
    wait_for(lambda: studio.controller.state()["target_kind"] == "pose", what="a pose solve")
    kind = page.get_by_label("Target type")
    wait_for(lambda: kind.input_value() == "Pose", what="the GUI showing the kind used")
    snap_target_to_tip(studio, page)


def test_the_estop_refuses_play_rest_and_teleop_with_one_message(
    studio: Studio, api: httpx.Client, page: Any
) -> None:
    controller = studio.controller
    page.get_by_role("button", name="E-STOP", exact=True).click()
    wait_for(lambda: controller.state()["device"]["estopped"], what="the e-stop")
    page.get_by_role("button", name="Load pick-and-place").click()
    page.get_by_text(ESTOP_MESSAGE).first.wait_for(timeout=30_000)
    assert controller.loop.playback is None  # nothing loaded, no clock running
    for response in (
        api.post("/api/v1/studio/target", json={"position": [0.03, 0.0, 0.3]}),
        api.post("/api/v1/studio/play", json={"tendons": [[[0.03] * 3] * 3]}),
    ):
        assert response.status_code == 409
        assert response.json()["detail"] == ESTOP_MESSAGE
    frame = controller.loop.latest
    assert frame is not None and frame.held and frame.rejected == ESTOP_MESSAGE


def test_a_gizmo_dragged_during_the_stop_springs_back_and_reset_moves_nothing(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    controller = studio.controller
    stopped(studio)
    held = measured(studio)
    drag_gizmo(page, studio, arrow=0, moves=15, pixels=8.0)
    time.sleep(0.5)
    wait_for(
        lambda: np.linalg.norm(np.asarray(studio.gizmo.position) - tip_world(studio, held)) < 1e-3,
        what="the gizmo back on the held tip",
    )
    assert studio.held_label.visible
    page.get_by_text(ESTOP_MESSAGE).first.wait_for(timeout=10_000)
    page.screenshot(path=str(screenshots / "estop_held.png"))
    page.get_by_role("button", name="Reset e-stop").click()
    wait_for(lambda: not controller.state()["device"]["estopped"], what="the reset")
    np.testing.assert_allclose(
        controller.state()["target"]["position"],
        forward_kinematics(studio.robot, held)[:3, 3],
        atol=1e-3,
    )
    for frame in control_frames(studio, 60):  # nothing moves after the reset
        assert np.abs(frame.measured - held).max() < 5e-4
    wait_for(lambda: not studio.held_label.visible, what="the 'held' label gone")


def test_the_gizmo_snaps_to_the_tip_when_a_playback_ends(studio: Studio, page: Any) -> None:
    controller = studio.controller
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: studio.trajectory_panel.loaded, timeout=60.0, what="the preset loaded")
    page.get_by_role("button", name="Play", exact=True).click()  # loading alone moves nothing
    playback = wait_for(lambda: controller.loop.playback, timeout=60.0, what="the preset")
    playback.set_speed(4.0)
    wait_for(lambda: playback.status().finished, timeout=30.0, what="the end of the playback")
    last = tip_world(studio, playback.tendons[-1])
    wait_for(
        lambda: np.linalg.norm(np.asarray(studio.gizmo.position) - last) < 1e-4,
        what="the gizmo at the trajectory's last tip",
    )


def body_clearance(studio: Studio) -> float:
    check = studio.collision_guard.check(measured(studio))
    return np.inf if check is None else check.min_clearance


def test_teleop_stops_short_of_the_wall_and_says_why(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    straight_in(studio, page, "wall_one_hole")
    snap_target_to_tip(studio, page)
    assert body_clearance(studio) > 0.0  # the straight arm passes the hole
    start = np.asarray(studio.gizmo.position)
    lowest = np.inf
    for _ in range(10):  # drag the tip down, the body would sweep into the hole's edge
        drag_gizmo(page, studio, arrow=0, moves=8, pixels=8.0)
        for _ in range(10):
            lowest = min(lowest, body_clearance(studio))
            time.sleep(0.1)
        frame = studio.controller.loop.latest
        if (frame is not None and frame.blocked) or np.linalg.norm(
            np.asarray(studio.gizmo.position) - start
        ) > 0.2:
            break
    frame = studio.controller.loop.latest
    assert frame is not None and frame.blocked, (
        f"not blocked: gizmo moved {np.asarray(studio.gizmo.position) - start}, "
        f"readout {studio.readout.content!r}"
    )
    page.get_by_text("Collision ahead", exact=False).first.wait_for(timeout=15_000)
    assert "wall" in studio.readout.content and "wall/" not in studio.readout.content
    for _ in range(20):
        lowest = min(lowest, body_clearance(studio))
        time.sleep(0.1)
    assert lowest > -2e-3  # never pushed into the wall
    assert tuple(studio.marker.color) == BLOCKED_COLOUR
    page.screenshot(path=str(screenshots / "teleop_wall.png"))
    snap_target_to_tip(studio, page)


def test_a_growth_through_the_wall_collides_and_cannot_be_played(studio: Studio, page: Any) -> None:
    panel = studio.grow_panel
    straight_in(studio, page, "wall_one_hole")
    panel.goal.value = (400.0, 0.0, 620.0)  # above the hole: the body must cross the wall
    page.get_by_text("Grow to shape", exact=True).click()  # open the folder (the page reloaded)
    page.get_by_role("button", name="Plan").click()
    page.get_by_text("collides", exact=False).first.wait_for(timeout=60_000)
    plan = panel.plan
    assert plan is not None and plan.status == "collision" and plan.min_clearance < 0
    assert page.get_by_role("button", name="Play growth").is_disabled()
    assert not panel.play()
    assert panel.playback is None
