"""The drawing page (/draw) in a real browser (headless Chromium).

One studio on the simulator served as ``python -m app serve`` serves it (the API and the
studio behind one port, no token). A stroke drawn with the mouse on the page's canvas reaches
the studio's LED paths at once, and the page's **Plan** shows the plan ``POST
/api/v1/paths/plan`` gives for the same strokes, plane, tip speed and arm.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, front_door, wait_for

from app.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 800}
PLANNED = re.compile(r"Planned as the studio plans: ([\d.]+) s, (\d+) samples")


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def door(
    studio: Studio, free_port: Callable[[], int], tmp_path_factory: pytest.TempPathFactory
) -> Iterator[str]:
    db = tmp_path_factory.mktemp("draw") / "jobs.db"
    with front_door(studio, db_path=db, token=None, port=free_port()) as url:
        yield url


def draw_stroke(page: Any) -> None:
    """Drag the mouse across the canvas: a wave over its middle half."""
    box = page.get_by_test_id("pad").bounding_box()
    assert box is not None
    x0, y0, w, h = box["x"], box["y"], box["width"], box["height"]
    page.mouse.move(x0 + 0.25 * w, y0 + 0.5 * h)
    page.mouse.down()
    for k in range(1, 21):
        fraction = k / 20
        page.mouse.move(
            x0 + (0.25 + 0.5 * fraction) * w, y0 + (0.5 + 0.15 * (-1) ** k * fraction) * h
        )
    page.mouse.up()


def test_a_drawn_stroke_reaches_the_studio_and_plans_as_rest_does(
    studio: Studio, door: str, chromium: Any
) -> None:
    page = chromium.new_page(viewport=VIEWPORT)
    studio_page = chromium.new_page(viewport=VIEWPORT)
    try:
        studio_page.goto(door + "/studio/")
        studio_page.get_by_role("button", name="Snap target to tip").wait_for(timeout=60_000)
        dismiss_webgl_notice(studio_page, timeout=10_000)
        studio_page.get_by_text("LED paths", exact=True).click()  # open the folder

        page.goto(door + "/draw")
        page.get_by_role("heading", name="Draw an LED path").wait_for(timeout=30_000)
        draw_stroke(page)
        with page.expect_response("**/api/v1/drawings", timeout=60_000) as sent:
            page.get_by_role("button", name="Plan").click()
        placed = sent.value.json()
        assert len(placed["strokes"]) == 1
        status = page.get_by_role("status")
        wait_for(
            lambda: status.inner_text().startswith(("Planned", "Not")),
            timeout=120.0,
            what="the page's plan",
        )
        shown = PLANNED.search(status.inner_text())
        assert shown is not None, status.inner_text()

        # The studio shows the drawing.
        studio_page.get_by_text("points) from the drawing page", exact=False).wait_for(
            timeout=30_000
        )
        assert len(studio.paths_panel.strokes) == 1

        # The same plan over REST: the strokes as placed, the studio's plane, speed and arm.
        drawing = httpx.get(f"{door}/api/v1/studio/state", timeout=30.0).json()["led_drawing"]
        response = httpx.post(
            f"{door}/api/v1/paths/plan",
            json={
                "strokes": placed["strokes"],
                "plane": placed["plane"],
                "tip_speed": drawing["tip_speed"],
                "initial_tendons": drawing["initial_tendons"],
            },
            timeout=120.0,
        )
        assert response.status_code == 200, response.text
        plan = response.json()
        assert int(shown.group(2)) == len(plan["times"])
        assert shown.group(1) == f"{plan['duration']:.1f}"
        out_of_reach = "out of reach" in status.inner_text()
        assert out_of_reach == (not plan["reachable"])
        wait_for(lambda: studio.paths_panel.strokes != (), what="the strokes in the studio")
    finally:
        page.close()
        studio_page.close()
