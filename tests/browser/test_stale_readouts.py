"""No readout outlives its cause, in a real browser (headless Chromium).

One in-process studio on the simulator, shared by the tests of this file; each puts the state
it needs first. After E-STOP and Reset e-stop, Teleop no longer says e-stop and Trajectory
playback says its playback was dropped; Stop LED path says "Stopped" (the trail kept); a text
the font cannot draw clears the previous text's strokes and plan and says why.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest
from origami_testing import RunningStudio, wait_for

from app.devices.motion_refused import ESTOP_MESSAGE
from app.studio.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        threading.Thread(target=studio.paths_panel.region, daemon=True).start()
        yield studio


def text_box(page: Any) -> Any:
    """The LED paths' "Text to draw" input (its <p> label sits beside it in one flex row)."""
    return page.locator(
        "xpath=//p[normalize-space()='Text to draw']/ancestor::div"
        "[contains(@class,'mantine-Flex-root')][1]//input"
    )


def armed(studio: Studio) -> None:
    """No e-stop and no playback, whatever an earlier test left."""
    controller = studio.controller
    if controller.state()["device"]["estopped"]:
        controller.reset_estop()
    current = controller.current_playback
    if current is not None:
        controller.stop_playback(current)


def led_folder(page: Any) -> None:
    """Open the LED paths folder (once: a second click would close it)."""
    if not text_box(page).is_visible():
        page.get_by_text("LED paths", exact=True).click()
    text_box(page).wait_for(timeout=10_000)


def test_after_an_estop_reset_no_readout_says_e_stop(studio: Studio, page: Any) -> None:
    armed(studio)
    controller, trajectory = studio.controller, studio.trajectory_panel
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: trajectory.loaded, timeout=60.0, what="the preset loaded")
    page.get_by_role("button", name="Play", exact=True).click()
    handle = wait_for(lambda: trajectory.handle, what="the playback")
    wait_for(lambda: handle.status().step >= 3, timeout=30.0, what="a few steps played")
    page.get_by_role("button", name="E-STOP", exact=True).click()
    wait_for(lambda: ESTOP_MESSAGE in studio.readout.content, what="Teleop: e-stop")
    wait_for(lambda: "E-STOP" in trajectory.readout.content, what="Trajectory: e-stop")
    page.get_by_role("button", name="Reset e-stop").click()
    wait_for(lambda: not controller.state()["device"]["estopped"], what="the reset")
    wait_for(lambda: "e-stop **off**" in studio.device_readout.content, what="Device: off")
    wait_for(lambda: "E-stop" not in studio.readout.content, what="Teleop without the e-stop")
    wait_for(
        lambda: "the e-stop reset dropped it" in trajectory.readout.content,
        what="Trajectory: dropped by the reset",
    )
    assert "paused" not in trajectory.readout.content
    assert "No playback" in trajectory.readout.content
    page.get_by_text("the e-stop reset dropped it", exact=False).first.wait_for(timeout=10_000)


def test_stop_led_path_says_stopped_and_keeps_the_trail(studio: Studio, page: Any) -> None:
    armed(studio)
    panel = studio.paths_panel
    panel.height.value = 20.0  # mm: a small drawing
    panel.tip_speed.value = 10.0  # mm/s: slow, so that Stop comes before its end
    panel.speed.value = 1.0
    led_folder(page)
    box = text_box(page)
    box.click()
    box.press("Control+a")
    box.press_sequentially("WPI", delay=40)
    wait_for(lambda: 'text "WPI"' in panel.plan_readout.content, timeout=60.0, what="strokes")
    page.get_by_role("button", name="Plan LED path").click()
    plan = wait_for(lambda: panel.plan_result, timeout=60.0, what="the plan")
    assert plan is not None and plan.reachable
    play = page.get_by_role("button", name="Play LED path")
    wait_for(lambda: play.is_enabled(), what="Play enabled")
    play.click()
    device = studio.controller.device
    wait_for(lambda: device.read_state().led, timeout=30.0, what="the LED on")
    wait_for(lambda: len(panel.trail.points) > 5, timeout=30.0, what="a trail")
    page.get_by_role("button", name="Stop LED path").click()
    wait_for(lambda: panel.run_readout.content.startswith("Stopped."), what="Stopped")
    handle = panel.handle
    assert handle is not None and handle.phase == "stopped"
    assert "**Trail** (kept)" in panel.run_readout.content and len(panel.trail.points) > 5
    # The control loop switches the LED off in its next frame (the readout is set at once).
    wait_for(lambda: not device.read_state().led, timeout=10.0, what="the LED off")
    page.get_by_text("Stopped.", exact=False).first.wait_for(timeout=10_000)


def test_a_rejected_text_clears_the_previous_strokes_and_plan(studio: Studio, page: Any) -> None:
    armed(studio)
    panel = studio.paths_panel
    panel.height.value = 20.0
    led_folder(page)
    box = text_box(page)
    box.click()
    box.press("Control+a")
    box.press_sequentially("WPI", delay=40)
    wait_for(lambda: 'text "WPI"' in panel.plan_readout.content, timeout=60.0, what="strokes")
    page.get_by_role("button", name="Plan LED path").click()
    wait_for(lambda: panel.plan_result, timeout=60.0, what="the plan")
    box.press("End")
    box.press_sequentially("Ä", delay=40)  # not in the font
    wait_for(lambda: "Cannot draw this text" in panel.plan_readout.content, what="the refusal")
    assert "unsupported characters" in panel.plan_readout.content  # the reason
    assert panel.strokes == () and panel.plan_result is None
    assert panel.play_button.disabled
    page.get_by_text("Cannot draw this text", exact=False).first.wait_for(timeout=10_000)


def test_stop_after_a_drawing_ended_says_stopped_not_done(studio: Studio, page: Any) -> None:
    armed(studio)
    panel = studio.paths_panel
    panel.height.value = 20.0
    panel.tip_speed.value = 30.0
    panel.speed.value = 4.0  # a fast playback: it is to end
    led_folder(page)
    panel.set_text("WPI")
    page.get_by_role("button", name="Plan LED path").click()
    wait_for(lambda: panel.plan_result, timeout=60.0, what="the plan")
    play = page.get_by_role("button", name="Play LED path")
    wait_for(lambda: play.is_enabled(), what="Play enabled")
    play.click()
    wait_for(lambda: panel.run_readout.content.startswith("Done."), timeout=60.0, what="Done")
    page.get_by_role("button", name="Stop LED path").click()
    wait_for(lambda: panel.run_readout.content.startswith("Stopped."), what="Stopped")
    assert "**Trail** (kept)" in panel.run_readout.content
