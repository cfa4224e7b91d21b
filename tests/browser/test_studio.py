"""The studio in a real browser: headless Chromium (SwiftShader WebGL) driven by Playwright.

One in-process studio on a free port is shared by the tests of this file, in order: the page
shows the arm; dragging the gizmo moves the simulated robot; a GUI control works; a reload
keeps the robot's state. The drag test saves the screenshot ``docs/studio.png``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import viser.transforms as vtf
from numpy.typing import NDArray
from origami_testing import RunningStudio, wait_for

from app.devices.simulator import SimulatorDevice
from app.studio.studio import Studio
from core import forward_kinematics

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [
    pytest.mark.browser,
]

VIEWPORT = {"width": 1200, "height": 760}


def arm_pixels(png: bytes) -> int:
    """Pixels of the arm's blue-grey PET colour in the central crop of the 3D view."""
    import io

    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w, _ = image.shape
    crop = image[h // 5 : 4 * h // 5, w // 4 : w // 2 + w // 8]  # left of the GUI panel
    r, b = crop[..., 0], crop[..., 2]
    return int(np.count_nonzero((b - r > 25) & (b > 120)))


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    # The first IK solve compiles the solver while the browser starts.
    with running_studio(start=True) as studio:
        yield studio


def project(studio: Studio, point: NDArray[np.float64]) -> NDArray[np.float64]:
    """Screen pixel (x, y) of a world point, from the browser's own camera (OpenCV frame)."""
    camera = next(iter(studio.server.get_clients().values())).camera
    R_world_camera = vtf.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = R_world_camera.T @ (np.asarray(point) - camera.position)
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return np.array(
        [f * p[0] / p[2] + 0.5 * camera.image_width, f * p[1] / p[2] + 0.5 * camera.image_height]
    )


def tip(studio: Studio, tendons: Any) -> NDArray[np.float64]:
    return forward_kinematics(studio.robot, np.asarray(tendons))[:3, 3]


def test_page_shows_the_arm(studio: Studio, page: Any) -> None:
    page.get_by_text("Tendon extension (mm) vs time", exact=False).wait_for(timeout=30_000)
    wait_for(lambda: arm_pixels(page.screenshot()) > 2000, timeout=30.0, what="the arm drawn")


def test_dragging_the_gizmo_moves_the_simulated_arm(
    studio: Studio, page: Any, screenshots: Path
) -> None:
    controller = studio.controller
    device = controller.device
    assert isinstance(device, SimulatorDevice)
    before = controller.state()
    commands_before = device.commands_received
    tip_before = tip(studio, before["measured_tendons"])
    centre = np.asarray(studio.gizmo.position)
    R = vtf.SO3(np.asarray(studio.gizmo.wxyz)).as_matrix()
    origin_px = project(studio, centre)
    handle_px = project(studio, centre + 0.8 * 0.12 * R[:, 0])  # on the gizmo's x arrow
    direction = (handle_px - origin_px) / np.linalg.norm(handle_px - origin_px)
    page.mouse.move(*handle_px)
    page.mouse.down()
    for k in range(1, 13):
        page.mouse.move(*(handle_px + direction * 6 * k))
        time.sleep(0.04)
    page.mouse.up()
    wait_for(
        lambda: np.linalg.norm(np.asarray(studio.gizmo.position) - centre) > 0.01,
        what="the gizmo to report a drag",
    )
    moved_target = np.asarray(controller.state()["target"]["position"])
    assert moved_target[0] - tip_before[0] > 0.01  # dragged along +x
    wait_for(
        lambda: (
            np.abs(
                np.asarray(controller.state()["commanded_tendons"])
                - np.asarray(before["commanded_tendons"])
            ).max()
            > 1e-3
        ),
        what="new tendon commands at the simulator",
    )
    assert device.commands_received > commands_before
    wait_for(
        lambda: (
            np.linalg.norm(tip(studio, controller.state()["measured_tendons"]) - moved_target)
            < 3e-3
        ),
        timeout=20.0,
        what="the measured (actual) arm to reach the target",
    )
    page.screenshot(path=str(screenshots / "studio.png"))
    assert (screenshots / "studio.png").stat().st_size > 10_000


def test_playback_and_estop_buttons_drive_the_device(studio: Studio, page: Any) -> None:
    controller = studio.controller
    page.get_by_role("button", name="Load pick-and-place").click()
    wait_for(lambda: studio.trajectory_panel.loaded, timeout=30.0, what="the preset loaded")
    page.get_by_role("button", name="Play", exact=True).click()  # loading alone moves nothing
    playback = wait_for(lambda: controller.loop.playback, timeout=30.0, what="the preset loaded")
    wait_for(lambda: playback.status().step > 2, what="the playback to advance")
    page.get_by_role("button", name="E-STOP", exact=True).click()
    wait_for(lambda: controller.state()["device"]["estopped"], what="the e-stop")
    assert not playback.status().playing
    page.get_by_text("ACTIVE", exact=True).wait_for(timeout=10_000)
    page.get_by_role("button", name="Reset e-stop").click()
    wait_for(lambda: not controller.state()["device"]["estopped"], what="the e-stop reset")


def test_reload_keeps_the_robot_state(studio: Studio, page: Any) -> None:
    controller = studio.controller
    controller.stop()  # hold the arm still (and the e-stop is state a reload must keep)
    target = np.asarray(controller.state()["target"]["position"])
    measured = np.asarray(controller.state()["measured_tendons"])
    clients_before = set(studio.server.get_clients())
    page.reload()
    page.get_by_role("button", name="Reset my view").wait_for(timeout=30_000)  # per client
    wait_for(lambda: set(studio.server.get_clients()) - clients_before, what="a new client")
    page.get_by_text("ACTIVE", exact=True).wait_for(timeout=10_000)  # the device readout came back
    state = controller.state()
    assert state["device"]["estopped"]
    np.testing.assert_allclose(state["target"]["position"], target)
    np.testing.assert_allclose(state["measured_tendons"], measured)
    gizmo_world = studio.T_world_base @ np.append(target, 1.0)
    np.testing.assert_allclose(studio.gizmo.position, gizmo_world[:3], atol=1e-9)
    controller.reset_estop()


_RECORD_SHADERS = """
(() => {
  window.__shaderSources = [];
  const shaderSource = WebGL2RenderingContext.prototype.shaderSource;
  WebGL2RenderingContext.prototype.shaderSource = function (shader, source) {
    window.__shaderSources.push(source);
    return shaderSource.call(this, shader, source);
  };
})();
"""
"""Before any page script: keep every shader the page compiles."""


def _arm_shown(page: Any) -> bool:
    try:
        return arm_pixels(page.screenshot()) > 2000
    except playwright_sync.Error:  # a fresh page on a busy machine: no frame to capture yet
        return False


def test_a_fresh_page_shows_the_arm_lit_without_an_environment_map(
    studio: Studio, chromium: Any
) -> None:
    # An environment map would arrive after the first frames and make every material compile
    # again (seconds under software WebGL) while viser keeps the view faded out.
    context = chromium.new_context(viewport=VIEWPORT)
    context.add_init_script(_RECORD_SHADERS)
    page = context.new_page()
    try:
        page.goto(studio.url)
        wait_for(lambda: _arm_shown(page), timeout=90.0, what="the arm")
        sources = page.evaluate("window.__shaderSources")
        assert [s for s in sources if "hemisphereLights[ 1 ]" in s]  # the studio's fill
        assert not [s for s in sources if "#define USE_ENVMAP" in s]
        opacities = page.evaluate(
            "[...document.querySelectorAll('canvas')].map(c => c.style.opacity)"
        )
        assert set(opacities) <= {"", "1"}  # not faded out waiting for a map
    finally:
        context.close()
