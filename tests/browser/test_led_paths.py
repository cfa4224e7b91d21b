"""LED paths in a real browser: type "WPI", plan, play fast, see the glowing trail.

Headless Chromium (SwiftShader WebGL) drives the real studio in-process. The final screenshot
(from the camera side of the drawing plane) is saved as ``docs/led_trail.png``.
"""

from __future__ import annotations

import io
import threading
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

VIEWPORT = {"width": 1400, "height": 760}  # wide: the drawing shows left of the GUI


def trail_pixels(image: np.ndarray) -> int:
    """Pixels of the trail's magenta glow in the central crop of an RGB(A) image."""
    rgb = image[..., :3].astype(int)
    h, w, _ = rgb.shape
    crop = rgb[h // 5 : 4 * h // 5, w // 5 : 7 * w // 10]  # left of the GUI panel
    r, g, b = crop[..., 0], crop[..., 1], crop[..., 2]
    return int(np.count_nonzero((r > 190) & (g < 110) & (b > 130)))


def screenshot_pixels(page: Any) -> int:
    from PIL import Image

    return trail_pixels(np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")))


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        # Sample the plane's reachable region while the browser starts (memoized).
        threading.Thread(target=studio.paths_panel.region, daemon=True).start()
        yield studio


def test_type_wpi_plan_play_and_see_the_trail(studio: Studio, page: Any, screenshots: Path) -> None:
    panel = studio.paths_panel
    device = studio.controller.device
    panel.height.value = 20.0  # mm: a small drawing, quick to play
    panel.tip_speed.value = 30.0  # mm/s
    panel.speed.value = 3.0  # a high playback speed
    page.get_by_text("LED paths", exact=True).click()
    text_box = page.locator(  # viser labels are <p> beside the input, in one flex row
        "xpath=//p[normalize-space()='Text to draw']/ancestor::div"
        "[contains(@class,'mantine-Flex-root')][1]//input"
    )
    text_box.click()
    text_box.press_sequentially("WPI", delay=50)
    wait_for(lambda: 'text "WPI"' in panel.plan_readout.content, timeout=30.0, what="strokes")
    page.get_by_role("button", name="Plan LED path").click()
    plan = wait_for(lambda: panel.plan_result, timeout=30.0, what="the plan")
    assert plan.reachable
    page.get_by_text("all within reach").wait_for(timeout=10_000)
    play = page.get_by_role("button", name="Play LED path")
    wait_for(lambda: play.is_enabled(), what="Play enabled")
    play.click()
    playback = wait_for(lambda: studio.controller.loop.playback, what="the playback")
    wait_for(lambda: device.read_state().led, what="the LED on at the device")
    wait_for(lambda: playback.status().finished, timeout=30.0, what="the drawing to finish")
    steps = playback.status().steps
    transport = studio.trajectory_panel  # shows whatever plays
    assert transport.scrub.max == steps - 1  # the step slider spans this playback, not 0-99
    assert f"/ {steps - 1}" in transport.readout.content
    # The LED goes off in the loop's frame after the last step (the status may be read between).
    wait_for(lambda: not device.read_state().led, timeout=10.0, what="the LED off")
    assert len(panel.trail.points) > 20
    assert panel.reach_map is not None  # shown with the first text; hidden for the picture
    page.get_by_text("Reach heat map", exact=True).click()
    wait_for(lambda: not panel.reach_map.visible, what="the heat map hidden")  # type: ignore[union-attr]
    page.get_by_role("button", name="Camera-side view").click()
    wait_for(lambda: screenshot_pixels(page) > 300, timeout=20.0, what="the trail drawn")
    page.screenshot(path=str(screenshots / "led_trail.png"))

    from PIL import Image

    client = next(iter(studio.server.get_clients().values()))
    png = panel.render_png(client, size=(360, 480))  # the "Trail PNG" export
    exported = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"))
    assert trail_pixels(exported) > 100
    rgb = exported.astype(int)
    arm = (rgb[..., 2] - rgb[..., 0] > 25) & (rgb[..., 2] > 120)
    assert np.count_nonzero(arm) < 50  # the trail alone: no blue-grey arm in front of it
    assert studio.actual.visible and studio.gizmo.visible  # shown again after the render
    (screenshots / "led_trail_export.png").write_bytes(png)
    assert (screenshots / "led_trail.png").stat().st_size > 10_000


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


def test_draw_mode_clicks_add_waypoints_where_the_plane_was_clicked(
    studio: Studio, page: Any
) -> None:
    panel = studio.paths_panel
    plane = panel.plane
    # A fresh page has the initial camera, reported back to the server before any click (a
    # camera moved by the server is not always reported back in full, which breaks projecting).
    page.reload()
    page.get_by_role("button", name="Snap target to tip").wait_for(timeout=30_000)
    page.get_by_text("LED paths", exact=True).click()
    page.get_by_text("Draw mode (click the plane)").click()  # the checkbox's label
    wait_for(lambda: panel.draw_mode.value, what="draw mode on")
    time.sleep(1.5)  # the camera settles; the page enters pointer mode on the server's word

    def waypoints() -> int:
        return sum(len(s) for s in panel.strokes) if panel._source == "clicks" else 0

    clicked = []
    for du, dv in ((-0.03, 0.0), (0.03, 0.02)):
        point = plane.origin + du * plane.right + dv * plane.up
        clicked.append(point)
        pixel = project(studio, (studio.T_world_base @ np.append(point, 1.0))[:3])
        before = waypoints()
        for _ in range(4):  # a press can be lost while the page is busy: press again
            page.mouse.move(*pixel)
            page.mouse.down()  # viser reports a short press, not a zero-time one
            time.sleep(0.1)
            page.mouse.up()
            try:
                wait_for(lambda b=before: waypoints() > b, timeout=4.0, what="a waypoint")
                break
            except AssertionError:
                continue
        assert waypoints() > before, "no waypoint from clicking the plane"
        got = panel.strokes[-1][-1]
        np.testing.assert_allclose(got, point, atol=4e-3)  # where the ray meets the plane
    panel.set_draw_mode(False)
    assert not panel.draw_mode.value
