"""The drawing page (/draw) and the studio in a real browser (headless Chromium).

One studio on the simulator, scene ``led_canvas`` (a 0.30 x 0.30 m canvas in front of the
upright arm), served as ``python -m app serve`` serves it (the API and the studio behind one
port, no token). The page draws on the studio's own LED canvas: a rectangle along the page's
edges lands on the canvas's edges; the page's **Plan** plans in the studio, whose **Play LED
path** then plays it with the LED on; the canvas shows in the 3D view, labelled, only while
LED work is open; the page follows the studio's scene.
"""

from __future__ import annotations

import io
import re
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, front_door, wait_for

from app.studio.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

VIEWPORT = {"width": 1300, "height": 800}
HALF = 0.15
"""Half the side of led_canvas's canvas (m)."""
LABEL = "LED canvas 0.30 × 0.30 m"
EDGES = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.0, 0.0)]
"""A rectangle along the pad's edges (fractions of the pad, y down)."""
REACHABLE = [(0.2, 0.62), (0.8, 0.62), (0.8, 0.92), (0.2, 0.92), (0.2, 0.62)]
"""A rectangle on the canvas's lower part, which the LED reaches (its top half it does not)."""
SHADE = (0x3A, 0x1A, 0x1A)
"""The pad's colour where the LED does not reach."""
PLANNED = re.compile(r"Planned in the studio: ([\d.]+) s, (\d+) samples")


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(scene_name="led_canvas", start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def door(studio: Studio, tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    db = tmp_path_factory.mktemp("draw") / "jobs.db"
    with front_door(studio, db_path=db, token=None) as url:
        yield url


@pytest.fixture(scope="module")
def studio_page(door: str, chromium: Any) -> Iterator[Any]:
    """The studio through the front door, its "LED paths" folder open."""
    page = chromium.new_page(viewport=VIEWPORT)
    page.goto(door + "/studio/")
    page.get_by_role("button", name="Snap target to tip").wait_for(timeout=60_000)
    dismiss_webgl_notice(page, timeout=10_000)
    page.get_by_text("LED paths", exact=True).click()
    yield page
    page.close()


@pytest.fixture
def draw_page(studio: Studio, door: str, chromium: Any) -> Iterator[Any]:
    """A fresh /draw page on the studio's scene canvas, the studio's LED paths cleared."""
    if studio.scene_obstacles.scene is None or studio.scene_obstacles.scene.name != "led_canvas":
        studio.grow_panel.select_scene("led_canvas")
    panel = studio.paths_panel
    panel.stop()
    panel.set_draw_mode(False)
    panel.set_strokes((), source="")
    page = chromium.new_page(viewport=VIEWPORT)
    page.goto(door + "/draw")
    page.get_by_role("heading", name="Draw an LED path").wait_for(timeout=30_000)
    info = page.get_by_test_id("canvas-info")
    wait_for(lambda: LABEL in info.inner_text(), timeout=30.0, what="the studio's canvas")
    yield page
    page.close()


def drag(page: Any, points: Sequence[tuple[float, float]]) -> None:
    """Press at the first point (fractions of the pad) and move the mouse through the others,
    on the pad's outermost pixels for fractions 0 and 1."""
    box = page.get_by_test_id("pad").bounding_box()
    assert box is not None

    def pixel(p: tuple[float, float]) -> tuple[float, float]:
        return box["x"] + 0.5 + p[0] * (box["width"] - 1), box["y"] + 0.5 + p[1] * (
            box["height"] - 1
        )

    page.mouse.move(*pixel(points[0]))
    page.mouse.down()
    for p in points[1:]:
        page.mouse.move(*pixel(p), steps=12)
    page.mouse.up()


def shaded_rows(pad: Any) -> list[float] | None:
    """Share of each tenth of the pad (top to bottom) shaded as out of the LED's reach."""
    from PIL import Image

    rgb = np.asarray(Image.open(io.BytesIO(pad.screenshot())).convert("RGB")).astype(int)
    shaded = (np.abs(rgb - SHADE).max(axis=-1) <= 6).mean(axis=1)
    tenths = [float(part.mean()) for part in np.array_split(shaded, 10)]
    return tenths if max(tenths) > 0 else None


def drawing_strokes(studio: Studio) -> tuple[np.ndarray, ...]:
    panel = studio.paths_panel
    return panel.strokes if panel._source == "the drawing page" else ()


def test_a_rectangle_at_the_page_edges_lands_at_the_canvas_edges(
    studio: Studio, draw_page: Any, studio_page: Any
) -> None:
    pad = draw_page.get_by_test_id("pad")
    box = pad.bounding_box()
    assert box["width"] / box["height"] == pytest.approx(1.0, abs=0.01)  # the canvas's shape
    shaded = wait_for(lambda: shaded_rows(pad), what="the pad shaded where out of reach")
    assert shaded[0] > 0.9 and shaded[-1] < 0.5  # the canvas's top is out of reach, not all
    drag(draw_page, EDGES)
    draw_page.get_by_role("button", name="Send to studio").click()
    status = draw_page.get_by_role("status")
    wait_for(lambda: status.inner_text().startswith(("Sent", "Not")), what="the page sent it")
    assert status.inner_text().startswith("Sent 1 stroke;"), status.inner_text()  # top: unreachable

    strokes = wait_for(lambda: drawing_strokes(studio), what="the strokes in the studio")
    assert len(strokes) == 1
    panel = studio.paths_panel
    uv = panel.plane.to_plane(strokes[0])
    np.testing.assert_allclose(panel.plane.distance(strokes[0]), 0.0, atol=1e-9)
    pixel = 2 * HALF / box["width"]  # one pad pixel on the canvas (m)
    np.testing.assert_allclose(uv.min(axis=0), [-HALF, -HALF], atol=pixel)
    np.testing.assert_allclose(uv.max(axis=0), [HALF, HALF], atol=pixel)
    for corner in ([-HALF, HALF], [HALF, HALF], [HALF, -HALF], [-HALF, -HALF]):
        assert np.linalg.norm(uv - corner, axis=1).min() < 2 * pixel  # every corner drawn

    readout = studio_page.get_by_text(re.compile(r"points\) from the drawing page"))
    readout.wait_for(timeout=30_000)
    assert re.search(r"\b1 stroke \(\d+ points\) from the drawing page", readout.inner_text())
    studio_page.get_by_text("1 stroke from the drawing page.", exact=True).wait_for(timeout=30_000)


def test_plan_on_the_page_is_played_by_the_studios_play(
    studio: Studio, draw_page: Any, studio_page: Any
) -> None:
    panel = studio.paths_panel
    device = studio.controller.device
    panel.tip_speed.value = 40.0  # mm/s
    panel.speed.value = 4.0
    drag(draw_page, REACHABLE)
    draw_page.get_by_role("button", name="Plan").click()
    status = draw_page.get_by_role("status")
    wait_for(
        lambda: status.inner_text().startswith(("Planned", "Not")),
        timeout=120.0,
        what="the page's plan",
    )
    shown = PLANNED.search(status.inner_text())
    assert shown is not None, status.inner_text()
    plan = panel.plan_result
    assert plan is not None and plan.reachable
    assert shown.group(1) == f"{plan.duration:.1f}" and int(shown.group(2)) == len(plan.times)

    play = studio_page.get_by_role("button", name="Play LED path")
    wait_for(lambda: play.is_enabled(), timeout=30.0, what="Play enabled in the studio")
    before = np.array(studio.controller.state()["measured_tendons"])
    try:
        play.click()
        handle = wait_for(lambda: panel.handle, what="the studio's drawing")
        assert handle.playback is not None
        wait_for(lambda: device.read_state().led, timeout=60.0, what="the LED on at the device")
        wait_for(
            lambda: (
                np.abs(np.array(studio.controller.state()["measured_tendons"]) - before).max()
                > 1e-3
            ),
            timeout=60.0,
            what="the arm moving",
        )
        assert panel._handle_plan is plan  # the page's plan, not a new one
    finally:
        panel.stop()


def test_the_canvas_shows_labelled_only_while_led_work_is_open(
    studio: Studio, draw_page: Any, studio_page: Any
) -> None:
    panel = studio.paths_panel
    assert panel.plane_label.text == LABEL
    assert not panel.plane_node.visible and not panel.plane_label.visible

    drag(draw_page, REACHABLE)
    draw_page.get_by_role("button", name="Send to studio").click()
    wait_for(
        lambda: panel.plane_node.visible and panel.plane_label.visible,
        what="the canvas and its label shown with the drawing",
    )
    assert drawing_strokes(studio)

    studio_page.get_by_role("button", name="Clear strokes").click()
    wait_for(lambda: not panel.plane_label.visible, what="the label hidden")
    assert not panel.plane_node.visible


def test_the_page_follows_the_studios_scene(studio: Studio, draw_page: Any) -> None:
    info = draw_page.get_by_test_id("canvas-info")
    pad = draw_page.get_by_test_id("pad")
    try:
        studio.grow_panel.select_scene("default")  # no canvas: the plane in front of the arm
        wait_for(
            lambda: "reachable rectangle" in info.inner_text(),
            timeout=30.0,
            what="the page on the new canvas",
        )
        box = pad.bounding_box()
        canvas = studio.controller.state()["led_drawing"]
        assert canvas["canvas"] is None
        match = re.search(r"rectangle ([\d.]+) × ([\d.]+) m", info.inner_text())
        assert match is not None
        aspect = float(match.group(1)) / float(match.group(2))
        assert box["width"] / box["height"] == pytest.approx(aspect, rel=0.05)
    finally:
        studio.grow_panel.select_scene("led_canvas")
    wait_for(lambda: LABEL in info.inner_text(), timeout=30.0, what="the page back on it")
