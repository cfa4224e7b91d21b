"""One owner of motion, in a real browser (headless Chromium) on the simulator.

While a playback drives the arm, the target and the gizmo follow its tip; a drag of the gizmo
takes over (the playback pauses and says why) from where the arm is, without a jump. Each
panel's Play plays its own playback: pressed again while it plays it does nothing and says so,
and it stops another panel's playback, whose readout says who took over. One studio is shared
by the tests of this file; each starts from no playback (:func:`idle`).
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, drag_gizmo, idle, wait_for

from app.live import PlaybackHandle
from app.studio.studio import Studio
from core import forward_kinematics

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 800}
JUMP = 5e-3
"""Largest tendon change (m) a few pixels' drag may cause at once: before, the arm set off
36 mm towards the target it had left before the playback."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        # Sample the drawing plane's reachable region while the browser starts (memoized).
        threading.Thread(target=studio.paths_panel.region, daemon=True).start()
        yield studio


def measured(studio: Studio) -> np.ndarray:
    return np.asarray(studio.controller.state()["measured_tendons"])


def tip(studio: Studio) -> np.ndarray:
    """The measured arm's tip (base frame, m)."""
    return forward_kinematics(studio.robot, measured(studio))[:3, 3]


def target_to_tip(studio: Studio) -> float:
    """How far the REST state's target is from the measured tip (m)."""
    target = np.asarray(studio.controller.state()["target"]["position"])
    return float(np.linalg.norm(target - tip(studio)))


def gizmo_to_tip(studio: Studio) -> float:
    """How far the gizmo drawn in the scene is from the measured tip (m)."""
    world = (studio.T_world_base @ np.append(tip(studio), 1.0))[:3]
    return float(np.linalg.norm(np.asarray(studio.gizmo.position) - world))


def playing(handle: PlaybackHandle | None) -> PlaybackHandle | None:
    return handle if handle is not None and handle.phase == "playing" else None


def open_folder(page: Any, folder: str, button: str) -> Any:
    """Open the GUI folder ``folder`` unless its ``button`` shows already; returns the button."""
    locator = page.get_by_role("button", name=button, exact=True)
    if not locator.is_visible():
        page.get_by_text(folder, exact=True).click()
    locator.wait_for(timeout=10_000)
    return locator


def plan_small_drawing(studio: Studio, *, speed: float) -> None:
    """A small "WPI" planned in the LED paths panel (as typing it and pressing Plan would),
    played at drawing speed ``speed``."""
    panel = studio.paths_panel
    panel.height.value = 20.0  # mm
    panel.tip_speed.value = 20.0  # mm/s
    panel.speed.value = speed
    assert panel.set_text("WPI")
    plan = panel.plan()
    assert plan is not None and plan.reachable


def test_a_drag_during_pick_and_place_pauses_it_and_teleops_from_the_tip(
    studio: Studio, page: Any
) -> None:
    idle(studio)
    controller, panel = studio.controller, studio.trajectory_panel
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: panel.loaded, timeout=60.0, what="the preset loaded")
    panel.speed.value = 0.5  # slow enough for the click to land on the moving gizmo
    page.get_by_role("button", name="Play", exact=True).click()
    handle = wait_for(lambda: playing(panel.handle), timeout=30.0, what="the playback")
    wait_for(lambda: handle.status().step > 10, timeout=30.0, what="the arm on its way")
    wait_for(lambda: target_to_tip(studio) < 3e-3, what="the REST target on the moving tip")
    wait_for(lambda: gizmo_to_tip(studio) < 3e-3, what="the gizmo on the moving tip")

    before = measured(studio)
    for _ in range(4):  # a press can miss the moving gizmo on a busy machine: press again
        before = measured(studio)
        drag_gizmo(page, studio, arrow=0, moves=2, pixels=2.0)  # a nudge of 4 px
        try:
            wait_for(lambda: handle.phase != "playing", timeout=5.0, what="the drag taking over")
            break
        except AssertionError:
            continue
    assert handle.phase == "paused", f"the drag did not take over: {handle.phase}"
    assert handle.note == "you took over with the gizmo"
    after = controller.state()
    assert np.abs(np.asarray(after["planned_tendons"]) - before).max() < JUMP
    assert np.abs(np.asarray(after["commanded_tendons"]) - before).max() < JUMP
    assert target_to_tip(studio) < 8e-3  # the dragged target sits where the arm is
    page.get_by_text("paused: you took over with the gizmo").first.wait_for(timeout=10_000)
    assert "(paused: you took over with the gizmo)" in panel.readout.content
    wait_for(lambda: "**Playback paused**" in studio.readout.content, what="Teleop saying so")
    wait_for(
        lambda: (
            np.abs(measured(studio) - np.asarray(controller.state()["planned_tendons"])).max()
            < 1e-3
        ),
        timeout=20.0,
        what="the arm at the dragged target",
    )
    assert np.abs(measured(studio) - before).max() < JUMP  # no jump on the way either

    step = handle.status().step
    page.get_by_role("button", name="Play", exact=True).click()  # Play resumes it
    wait_for(lambda: playing(handle) and handle.status().step > step + 1, what="resumed")
    idle(studio)


def test_a_second_play_does_nothing_and_another_panels_play_stops_the_first(
    studio: Studio, page: Any
) -> None:
    idle(studio)
    controller, paths, trajectory = studio.controller, studio.paths_panel, studio.trajectory_panel
    plan_small_drawing(studio, speed=0.5)  # it plays through the test
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: trajectory.loaded, timeout=60.0, what="the preset loaded")
    play_drawing = open_folder(page, "LED paths", "Play LED path")
    wait_for(play_drawing.is_enabled, what="Play LED path enabled")
    play_drawing.click()
    drawing = wait_for(lambda: playing(paths.handle), what="the drawing playing")
    step = drawing.status().step
    play_drawing.click()  # a double click's second press
    page.get_by_text("This drawing is already playing.").first.wait_for(timeout=10_000)
    assert paths.handle is drawing and drawing.phase == "playing"
    assert drawing.status().step >= step  # not restarted

    page.get_by_role("button", name="Play", exact=True).click()  # Trajectory playback's
    pick = wait_for(lambda: playing(trajectory.handle), what="the pick-and-place playing")
    assert pick.name.startswith("pick-and-place") and controller.current_playback is pick
    assert drawing.phase == "stopped" and drawing.note == "Trajectory playback took over"
    wait_for(lambda: "Trajectory playback took over" in paths.run_readout.content, what="why")
    page.get_by_text("Trajectory playback took over").first.wait_for(timeout=10_000)
    wait_for(lambda: not controller.state()["device"]["led"], what="the drawing's LED off")

    page.get_by_role("button", name="Play", exact=True).click()  # again while it plays
    page.get_by_text(f"{pick.name} is already playing.").first.wait_for(timeout=10_000)
    assert trajectory.handle is pick and pick.phase == "playing"

    play_drawing.click()  # and back: the drawing stops the pick-and-place
    wait_for(lambda: playing(paths.handle) not in (None, drawing), what="the drawing again")
    assert pick.phase == "stopped" and pick.note == "LED paths took over"
    wait_for(lambda: "LED paths took over" in trajectory.readout.content, what="why")
    page.get_by_text("LED paths took over").first.wait_for(timeout=10_000)
    idle(studio)


def test_play_after_a_finished_drawing_plays_the_trajectory_not_the_drawing(
    studio: Studio, page: Any
) -> None:
    idle(studio)
    controller, paths, trajectory = studio.controller, studio.paths_panel, studio.trajectory_panel
    plan_small_drawing(studio, speed=4.0)
    play_drawing = open_folder(page, "LED paths", "Play LED path")
    wait_for(play_drawing.is_enabled, what="Play LED path enabled")
    play_drawing.click()
    drawing = wait_for(lambda: playing(paths.handle), what="the drawing playing")
    wait_for(lambda: drawing.phase == "done", timeout=60.0, what="the drawing done")
    wait_for(lambda: paths.run_readout.content.startswith("Done."), what="the LED panel: Done")
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: trajectory.loaded, timeout=60.0, what="the preset loaded")
    page.get_by_role("button", name="Play", exact=True).click()
    pick = wait_for(lambda: playing(trajectory.handle), what="the pick-and-place playing")
    assert controller.current_playback is pick and pick.name.startswith("pick-and-place")
    assert drawing.phase == "done" and paths.run_readout.content.startswith("Done.")
    wait_for(lambda: pick.status().step > 5, what="the pick-and-place advancing")
    assert not controller.state()["device"]["led"]  # the drawing's LED stays off
    idle(studio)
