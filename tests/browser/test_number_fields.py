"""Number fields refuse what is not a number in range, in a real browser (headless Chromium).

One in-process studio on the simulator. The user types into the LED paths' number fields as a
new user did (``1e9``, ``abc``, ``-1e12``, an empty field) and presses Plan: the note under the
field names the field and its range, Plan refuses, and the field shows the value in use again.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest
from origami_testing import RunningStudio, wait_for

from app.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

TIP_SPEED_RULE = "Tip speed: enter a number from 1 to 100 mm/s"
HEIGHT_RULE = "Text height: enter a number from 0 to 300 mm"


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        threading.Thread(target=studio.paths_panel.region, daemon=True).start()
        yield studio


def field(page: Any, label: str) -> Any:
    """The input of the viser field labelled ``label`` (its <p> label sits beside it)."""
    return page.locator(
        f"xpath=//p[normalize-space()='{label}']/ancestor::div"
        "[contains(@class,'mantine-Flex-root')][1]//input"
    )


def retype(page: Any, label: str, text: str) -> None:
    """Select what the field shows and type ``text`` over it, key by key."""
    box = field(page, label)
    box.click()
    box.press("Control+a")
    if text:
        box.press_sequentially(text, delay=40)
    else:
        box.press("Backspace")


@pytest.fixture(scope="module")
def led_page(studio: Studio, page: Any) -> Any:
    """The page with the LED paths folder open and "WPI" typed into Text."""
    page.get_by_text("LED paths", exact=True).click()
    retype(page, "Text", "WPI")
    panel = studio.paths_panel
    wait_for(lambda: 'text "WPI"' in panel.plan_readout.content, timeout=60.0, what="strokes")
    return page


@pytest.mark.parametrize("typed", ["1e9", "abc", "-1e12", ""])
def test_a_tip_speed_that_is_not_a_number_in_range_is_refused_at_the_field(
    studio: Studio, led_page: Any, typed: str
) -> None:
    panel = studio.paths_panel
    panel.tip_speed.value = 20.0  # the value in use before the user types
    panel.set_text("WPI")  # strokes, no plan
    assert panel.plan_result is None
    page = led_page
    retype(page, "Tip speed (mm/s)", typed)
    wait_for(lambda: panel.tip_speed.input.value == typed, what="the typed text at the server")
    note = panel.tip_speed.note
    wait_for(lambda: "still 20 mm/s" in note.content, what="the note: the value in use")
    assert note.visible and TIP_SPEED_RULE in note.content.replace("**", "")
    drawing = panel.controller.led_drawing
    assert drawing is not None and drawing["tip_speed"] == pytest.approx(0.020)  # /draw's too
    page.get_by_role("button", name="Plan LED path").click()
    wait_for(lambda: "Cannot plan" in panel.plan_readout.content, what="Plan refused")
    assert TIP_SPEED_RULE in panel.plan_readout.content
    assert panel.plan_result is None  # nothing ran with another value
    wait_for(lambda: field(page, "Tip speed (mm/s)").input_value() == "20", what="put back")
    assert panel.tip_speed.input.value == "20" and panel.tip_speed.value == 20.0
    assert "back at 20 mm/s" in note.content and note.visible
    page.get_by_text("back at 20 mm/s").wait_for(timeout=10_000)  # seen under the field


def test_a_valid_entry_is_used_and_clears_the_note(studio: Studio, led_page: Any) -> None:
    panel = studio.paths_panel
    panel.set_text("WPI")
    retype(led_page, "Tip speed (mm/s)", "abc")
    wait_for(lambda: panel.tip_speed.note.visible, what="the note")
    retype(led_page, "Tip speed (mm/s)", "35")
    wait_for(lambda: panel.tip_speed.value == 35.0, what="35 in use")
    wait_for(lambda: not panel.tip_speed.note.visible, what="the note gone")
    drawing = panel.controller.led_drawing
    assert drawing is not None and drawing["tip_speed"] == pytest.approx(0.035)
    led_page.get_by_role("button", name="Plan LED path").click()
    plan = wait_for(lambda: panel.plan_result, timeout=60.0, what="the plan")
    assert plan is not None and "Cannot plan" not in panel.plan_readout.content


def test_a_refused_text_height_keeps_the_drawing_and_plan_refuses(
    studio: Studio, led_page: Any
) -> None:
    panel = studio.paths_panel
    panel.height.value = 0.0
    panel.set_text("WPI")
    strokes = panel.strokes
    retype(led_page, "Text height (mm)", "1e9")
    note = panel.height.note
    wait_for(lambda: HEIGHT_RULE in note.content.replace("**", ""), what="the note")
    assert panel.height.value == 0.0 and panel.strokes is strokes  # not redrawn at "19" mm
    led_page.get_by_role("button", name="Plan LED path").click()
    wait_for(lambda: "Cannot plan" in panel.plan_readout.content, what="Plan refused")
    assert HEIGHT_RULE in panel.plan_readout.content and panel.plan_result is None
    wait_for(lambda: field(led_page, "Text height (mm)").input_value() == "0", what="put back")
