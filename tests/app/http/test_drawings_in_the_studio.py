"""/draw's routes with a live studio in this process (no browser): the LED canvas is the
studio's (``led_canvas``: its 0.30 x 0.30 m canvas), a drawing lands on its edges and shows in
the LED paths, and ``POST /studio/led-plan`` makes the studio's own plan, ready to play."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import numpy as np
import pytest
from origami_testing import RunningStudio, studio_api

from app.studio.studio import Studio
from core.paths import default_drawing_plane

pytestmark = pytest.mark.processes

CORNERS = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
"""A rectangle along the page's edges (fractions; y down)."""
REACHABLE = [[0.2, 0.62], [0.8, 0.62], [0.8, 0.92], [0.2, 0.92], [0.2, 0.62]]
"""A rectangle in the lower part of the canvas, which the LED reaches (the top does not)."""


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(scene_name="led_canvas") as studio:
        yield studio


@pytest.fixture(scope="module")
def api(studio: Studio, tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    with studio_api(studio, db_path=tmp_path_factory.mktemp("drawings") / "jobs.db") as client:
        yield client


def test_the_canvas_is_the_studios_scene_canvas(studio: Studio, api: httpx.Client) -> None:
    canvas = api.get("/api/v1/drawings/canvas").json()
    assert canvas["studio"] is True and canvas["scene"] == "led_canvas"
    assert canvas["label"] == "LED canvas 0.30 × 0.30 m"
    assert canvas["aspect"] == pytest.approx(1.0)
    assert canvas["area"] == pytest.approx([-0.15, 0.15, -0.15, 0.15])
    np.testing.assert_allclose(canvas["plane"]["origin"], studio.paths_panel.plane.origin)
    state = api.get("/api/v1/studio/state").json()["led_drawing"]
    assert state["canvas"]["label"] == canvas["label"]
    reach = canvas["reach"]
    assert (reach["columns"], reach["rows"]) == (30, 30)  # 1 cm squares
    rows = np.array(reach["reachable"])
    assert not rows[0].any()  # the top edge is beyond the arm with the LED facing the canvas
    assert rows[-3, 12:18].all()  # low in the middle it reaches


def test_a_drawing_at_the_page_edges_lands_at_the_canvas_edges(
    studio: Studio, api: httpx.Client
) -> None:
    r = api.post("/api/v1/drawings", json={"strokes": [CORNERS], "aspect": 1.0})
    assert r.status_code == 200, r.text
    panel = studio.paths_panel
    assert len(panel.strokes) == 1
    uv = panel.plane.to_plane(panel.strokes[0])
    expected = [[-0.15, 0.15], [0.15, 0.15], [0.15, -0.15], [-0.15, -0.15], [-0.15, 0.15]]
    np.testing.assert_allclose(uv, expected, atol=1e-12)
    np.testing.assert_allclose(panel.plane.distance(panel.strokes[0]), 0.0, atol=1e-12)
    assert "**1 stroke** (5 points) from the drawing page" in panel.plan_readout.content


def test_a_drawing_on_another_plane_than_the_studios_is_refused(
    studio: Studio, api: httpx.Client
) -> None:
    plane = default_drawing_plane(studio.robot)  # the plane without a scene canvas
    other = {k: getattr(plane, k).tolist() for k in ("origin", "normal", "up")}
    r = api.post("/api/v1/drawings", json={"strokes": [CORNERS], "plane": other})
    assert r.status_code == 422
    message = r.json()["message"]
    assert message.startswith("plane: the studio draws on another plane now")
    assert "LED canvas 0.30 × 0.30 m" in message


def test_led_plan_plans_in_the_studio_ready_to_play(studio: Studio, api: httpx.Client) -> None:
    panel = studio.paths_panel
    panel.set_strokes((), source="")
    refused = api.post("/api/v1/studio/led-plan")
    assert refused.status_code == 409
    assert refused.json()["message"] == "no strokes to plan: add strokes first"

    panel.tip_speed.value = 40.0  # mm/s
    assert api.post("/api/v1/drawings", json={"strokes": [REACHABLE]}).status_code == 200
    assert panel.play_button.disabled  # strokes, no plan yet
    r = api.post("/api/v1/studio/led-plan")
    assert r.status_code == 200, r.text
    plan = panel.plan_result
    assert plan is not None and plan.reachable
    assert r.json()["duration"] == pytest.approx(plan.duration)
    assert len(r.json()["times"]) == len(plan.times)
    assert not panel.play_button.disabled
    assert "Duration" in panel.plan_readout.content
