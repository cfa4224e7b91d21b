"""Grow along a curve in a real browser: click 6 waypoints in the scene, fit, grow, play; the
measured tip ends at the last waypoint within the fit error plus the growth's own tip error.

Headless Chromium (SwiftShader WebGL) drives the real studio in-process on a free port; the
waypoint height is set per click (the height slider), so the curve climbs. Saves the screenshot
``docs/centreline.png``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.studio.studio import Studio

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [
    pytest.mark.browser,
]

VIEWPORT = {"width": 1400, "height": 800}
WAYPOINTS = np.array(
    [
        [0.0, 0.0, 0.1],
        [0.005, 0.0, 0.18],
        [0.015, 0.0, 0.26],
        [0.03, 0.005, 0.34],
        [0.05, 0.012, 0.41],
        [0.07, 0.02, 0.47],
    ]
)
"""A climbing, gently curving centreline (base frame, m)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


def project(studio: Studio, point: np.ndarray) -> np.ndarray:
    """Screen pixel (x, y) of a world point, from the browser's own camera (OpenCV frame)."""
    import viser.transforms as vtf

    camera = next(iter(studio.server.get_clients().values())).camera
    R_world_camera = vtf.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = R_world_camera.T @ (np.asarray(point) - camera.position)
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return np.array(
        [f * p[0] / p[2] + 0.5 * camera.image_width, f * p[1] / p[2] + 0.5 * camera.image_height]
    )


def click(page: Any, pixel: np.ndarray) -> None:
    page.mouse.move(*pixel)
    page.mouse.down()  # viser reports a short press, not a zero-time one
    time.sleep(0.1)
    page.mouse.up()


def test_click_six_waypoints_fit_grow_play_and_the_tip_ends_at_the_last(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    panel = studio.centreline_panel
    page.get_by_text("Grow along a curve", exact=True).click()  # open the folder
    page.get_by_text("Add waypoints (click)").click()  # the checkbox's label
    wait_for(lambda: panel.draw_mode.value, what="waypoint mode on")
    time.sleep(1.5)  # the camera settles; the page enters pointer mode on the server's word
    for i, point in enumerate(WAYPOINTS):
        panel.height.value = float(point[2] * 1e3)  # the height slider, mm above the base
        world = studio.context.world_point(point)
        pixel = project(studio, world)
        assert 0 < pixel[0] < VIEWPORT["width"] and 0 < pixel[1] < VIEWPORT["height"]
        for attempt in range(6):
            before = len(panel.waypoints)
            click(page, pixel)
            try:
                wait_for(lambda b=before: len(panel.waypoints) > b, timeout=4.0, what="a waypoint")
            except AssertionError:
                continue  # a press can be lost while the page is busy: press again
            landed = panel.waypoints[-1]
            assert landed[2] == pytest.approx(point[2])  # on the plane at the slider's height
            if np.linalg.norm(landed - point) < 3e-3 or attempt == 5:
                break
            # Projecting with the reported camera is good to a few pixels: aim again, corrected
            # by where this click landed, as a user would.
            page.get_by_role("button", name="Remove last waypoint").click()
            wait_for(lambda b=before: len(panel.waypoints) == b, what="the waypoint removed")
            pixel = (
                pixel + project(studio, world) - project(studio, studio.context.world_point(landed))
            )
        assert len(panel.waypoints) == i + 1, f"no waypoint {i + 1} from clicking the scene"
        np.testing.assert_allclose(panel.waypoints[i], point, atol=3e-3)
    panel.set_draw_mode(False)
    page.get_by_role("button", name="Fit arcs").click()
    fit = wait_for(lambda: panel.fit_result, timeout=20.0, what="the fit")
    page.get_by_text("within limits", exact=False).first.wait_for(timeout=10_000)
    assert fit.within_limits and fit.fit.max_error < 0.01
    grow = page.get_by_role("button", name="Grow along it")
    wait_for(lambda: grow.is_enabled(), what="Grow enabled")
    grow.click()
    plan = wait_for(lambda: panel.plan, timeout=60.0, what="the growth")
    play = page.get_by_role("button", name="Play curve growth")
    wait_for(lambda: play.is_enabled(), what="Play enabled")
    play.click()
    playback = wait_for(lambda: panel.playback, what="the growth to start")
    wait_for(lambda: playback.status().finished, timeout=60.0, what="the growth to finish")
    allowed = fit.fit.max_error + plan.tip_errors[-1] + 1e-3  # + the device settling
    last = panel.waypoints[-1]
    wait_for(
        lambda: np.linalg.norm(panel.measured_tip() - last) < allowed,
        timeout=20.0,
        what="the measured tip at the last waypoint",
    )
    page.get_by_text("measured tip to the last waypoint", exact=False).wait_for(timeout=10_000)
    time.sleep(1.0)  # let the last frames render
    page.screenshot(path=str(screenshots / "centreline.png"))
    assert (screenshots / "centreline.png").stat().st_size > 10_000
