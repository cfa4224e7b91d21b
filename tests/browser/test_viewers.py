"""Two viewers in a real browser: a second tab opened while the first one watches an LED
drawing shows its panel and the live arm.

Headless Chromium (SwiftShader WebGL) and the real studio in-process, its control loop running.
"""

from __future__ import annotations

import io
import threading
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest
from numpy.typing import NDArray
from origami_testing import RunningStudio, dismiss_webgl_notice, wait_for

from app.studio.studio import Studio

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 800}


def arm_mask(png: bytes) -> NDArray[np.bool_]:
    """Where the arm's blue-grey colour is in the central crop of the 3D view."""
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w, _ = image.shape
    crop = image[h // 5 : 4 * h // 5, w // 4 : w // 2 + w // 8]  # left of the GUI panel
    r, b = crop[..., 0], crop[..., 2]
    return (b - r > 25) & (b > 120)


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        # Sample the plane's reachable region while the browser starts (memoized).
        threading.Thread(target=studio.paths_panel.region, daemon=True).start()
        yield studio


def test_a_second_tab_opened_during_an_led_drawing_shows_its_panel_and_the_live_arm(
    studio: Studio, page: Any, chromium: Any
) -> None:
    panel = studio.paths_panel
    panel.height.value = 40.0  # mm
    panel.tip_speed.value = 2.0  # mm/s: a drawing of minutes, longer than the test
    assert panel.set_text("WPI")
    panel.show_reach.value = False  # the heat map's colours are not the arm's
    plan = panel.plan()
    assert plan is not None and plan.reachable
    assert panel.play()
    second = chromium.new_page(viewport=VIEWPORT)
    try:
        second.goto(studio.url)
        second.get_by_role("button", name="Snap target to tip").wait_for(timeout=600_000)
        assert len(studio.server.get_clients()) == 2
        dismiss_webgl_notice(second, timeout=10_000)
        shown: list[NDArray[np.bool_]] = []

        def arm_drawn() -> bool:
            shown.append(arm_mask(second.screenshot()))
            return int(shown[-1].sum()) > 1500

        wait_for(arm_drawn, timeout=120.0, what="the arm drawn in the second tab")
        first_mask = shown[-1]
        handle = panel.handle
        assert handle is not None and handle.phase == "playing"

        def moved() -> bool:  # the drawing goes on: the second tab's arm follows it
            return int(np.count_nonzero(arm_mask(second.screenshot()) ^ first_mask)) > 200

        wait_for(moved, timeout=120.0, what="the arm moving in the second tab")
        # The first tab still works: its LED-paths folder opens on a click.
        page.get_by_text("LED paths", exact=True).click()
        page.get_by_role("button", name="Stop LED path").click()
        wait_for(lambda: handle.phase == "stopped", timeout=60.0, what="the drawing stopped")
    finally:
        second.close()
