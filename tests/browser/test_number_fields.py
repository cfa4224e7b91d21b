"""Number fields refuse what is not a number in range, in a real browser (headless Chromium).

One in-process studio on the simulator. The user types into the number fields as a new user did
(``1e9``, ``abc``, ``-1e12``, an empty field) and presses Plan (LED paths, Grow to shape) or
Compute workspace: the note under the field names the field and its range, the action refuses,
and the field shows the value in use again.
"""

from __future__ import annotations

import threading
from collections.abc import Iterator
from typing import Any

import pytest
from origami_testing import RunningStudio, wait_for

from app.studio.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

TIP_SPEED_RULE = "Tip speed: enter a number from 1 to 100 mm/s"
HEIGHT_RULE = "Text height: enter a number from 0 to 300 mm"
GOAL_RULE = "Goal: enter three numbers x, y, z from -2000 to 2000 mm"
AXIS_RULE = "Tip axis (base): enter three numbers x, y, z from -100 to 100"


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
    """Replace what the field shows with ``text`` in one edit, as a paste does.

    Typed key by key, ``1e9`` passes through "1", a valid entry the field takes into use
    whenever the next key reaches the server later than the settle time (a busy machine)."""
    box = field(page, label)
    box.click()
    box.fill(text)


@pytest.fixture(scope="module")
def led_page(studio: Studio, page: Any) -> Any:
    """The page with the LED paths folder open and "WPI" typed into Text."""
    page.get_by_text("LED paths", exact=True).click()
    retype(page, "Text to draw", "WPI")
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
    wait_for(lambda: note.visible and "still 20 mm/s" in note.content, what="the note shown")
    assert TIP_SPEED_RULE in note.content.replace("**", "")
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
    assert panel.height.value == 0.0 and panel.strokes is strokes  # not redrawn
    led_page.get_by_role("button", name="Plan LED path").click()
    wait_for(lambda: "Cannot plan" in panel.plan_readout.content, what="Plan refused")
    assert HEIGHT_RULE in panel.plan_readout.content and panel.plan_result is None
    wait_for(lambda: field(led_page, "Text height (mm)").input_value() == "0", what="put back")


def open_folder(page: Any, folder: str, label: str) -> None:
    """Open ``folder`` unless its field ``label`` shows already (a second click closes it)."""
    if not field(page, label).is_visible():
        page.get_by_text(folder, exact=True).click()
    field(page, label).wait_for(timeout=10_000)


@pytest.mark.parametrize("typed", ["1e9, 0, 0", "abc", "-1e12"])
def test_a_grow_goal_that_is_not_three_numbers_in_range_is_refused(
    studio: Studio, page: Any, typed: str
) -> None:
    panel = studio.grow_panel
    panel.select_scene("default")  # its goal in the field
    goal = panel.goal.value
    shown = panel.goal.input.value
    open_folder(page, "Grow to shape", "Goal (mm, world)")
    retype(page, "Goal (mm, world)", typed)
    note = panel.goal.note
    wait_for(lambda: f"still {shown} mm" in note.content, what="the note: the goal in use")
    assert GOAL_RULE in note.content.replace("**", "")
    page.get_by_role("button", name="Plan", exact=True).click()
    wait_for(lambda: "Cannot plan" in panel.status.content, what="Plan refused")
    assert GOAL_RULE in panel.status.content and panel.plan is None
    wait_for(lambda: field(page, "Goal (mm, world)").input_value() == shown, what="put back")
    assert panel.goal.value == goal and f"back at {shown} mm" in note.content


def test_a_typed_tip_axis_out_of_range_is_refused_by_compute(studio: Studio, page: Any) -> None:
    from app.studio.panels.workspace import CUSTOM_AXIS_LABEL

    panel = studio.workspace_panel
    panel.target.value = CUSTOM_AXIS_LABEL
    panel.axis.value = (0.0, 0.0, 1.0)
    before = panel.voxels
    open_folder(page, "Workspace", "Tip axis (base)")
    retype(page, "Tip axis (base)", "0, 1e9, 1")
    wait_for(lambda: "still 0, 0, 1" in panel.axis.note.content, what="the note")
    page.get_by_role("button", name="Compute workspace").click()
    wait_for(lambda: "Cannot compute" in panel.readout.content, what="Compute refused")
    assert AXIS_RULE in panel.readout.content and panel.voxels is before
    wait_for(lambda: field(page, "Tip axis (base)").input_value() == "0, 0, 1", what="put back")
