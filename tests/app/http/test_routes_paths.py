"""REST: text, SVG and freehand drawings -> strokes; strokes -> a timed LED plan."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from core import Robot
from core.paths import default_drawing_plane

pytestmark = pytest.mark.processes

SVG = """<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 40 20">
  <polyline points="0,20 10,0 20,20" fill="none"/><line x1="30" y1="0" x2="30" y2="20"/>
</svg>"""
SVG_TYPE = {"content-type": "image/svg+xml"}


@pytest.fixture(scope="module")
def client(api_app: FastAPI) -> TestClient:
    return TestClient(api_app)


def _message(response) -> str:
    return " ".join(
        f"{'.'.join(map(str, d['loc']))}: {d['msg']}" for d in response.json()["detail"]
    )


def test_text_gives_strokes_on_the_plane(client: TestClient) -> None:
    r = client.post("/api/v1/paths/text", json={"text": "WPI", "height": 0.05})
    assert r.status_code == 200, r.text
    body = r.json()
    assert len(body["strokes"]) == 3 and body["fits"]
    pts = np.vstack([np.array(s) for s in body["strokes"]])
    plane = default_drawing_plane(Robot())
    np.testing.assert_allclose(plane.distance(pts), 0.0, atol=1e-9)
    assert np.ptp(pts[:, 2]) == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"text": "WP€"}, "text: unsupported characters '€'"),
        ({"text": ""}, "text: String should have at least 1 character"),
        ({"text": "WPI", "height": 5}, "height: Input should be less than or equal to 1"),
        ({"text": "WPI", "font": "comic"}, "font: unknown font 'comic'"),
        ({"text": "WPI", "colour": "red"}, "colour: Extra inputs are not permitted"),
    ],
)
def test_bad_text_is_a_422_naming_the_field(client: TestClient, body: dict, fragment: str) -> None:
    r = client.post("/api/v1/paths/text", json=body)
    assert r.status_code == 422
    assert fragment in _message(r)


def test_svg_upload_gives_strokes(client: TestClient) -> None:
    r = client.post(
        "/api/v1/paths/svg?height=0.06",
        content=SVG.encode(),
        headers={"content-type": "image/svg+xml"},
    )
    assert r.status_code == 200, r.text
    strokes = r.json()["strokes"]
    assert [len(s) for s in strokes] == [3, 2]
    assert np.ptp(np.vstack(strokes)[:, 2]) == pytest.approx(0.06)


def test_malformed_svg_is_a_422(client: TestClient) -> None:
    r = client.post("/api/v1/paths/svg", content=b"<svg><path d='M0 0 L1", headers=SVG_TYPE)
    assert r.status_code == 422
    assert "svg: malformed SVG" in _message(r)


def test_drawing_maps_the_canvas_onto_the_plane(client: TestClient) -> None:
    canvas = client.get("/api/v1/drawings/canvas").json()
    assert canvas["aspect"] > 0 and canvas["width"] > 0.1
    r = client.post(
        "/api/v1/drawings",
        json={"strokes": [[[0, 0], [1, 0]], [[0.5, 0.5]]], "aspect": canvas["aspect"]},
    )
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["fits"]
    top, centre = np.array(body["strokes"][0]), np.array(body["strokes"][1][0])
    assert np.linalg.norm(top[1] - top[0]) == pytest.approx(canvas["width"], rel=1e-9)
    assert top[0, 1] < top[1, 1]  # canvas left -> right is plane "right" (+y)
    assert top[0, 2] > centre[2]  # canvas top is up
    assert client.app.state.context.latest_drawing == body  # type: ignore[attr-defined]


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"strokes": []}, "strokes: List should have at least 1 item"),
        ({"strokes": [[[0.1, 1.5]]]}, "strokes.0.0.1: Input should be less than or equal to 1"),
        ({"strokes": [[[0.5, 0.5], [True, 0.5]]]}, "strokes.0.1.0: Input should be a valid number"),
        ({"strokes": [[["0.5", 0.5]]]}, "strokes.0.0.0: Input should be a valid number"),
        (
            {"strokes": [[[0, 0], [1, 1], [1, 0], [0, 1]]]},
            "strokes.0: stroke crosses itself (segments 0 and 2)",
        ),
        ({"strokes": [[[0.5, 0.5]] * 5001]}, "strokes.0: List should have at most 5000 items"),
    ],
)
def test_bad_drawings_are_a_422(client: TestClient, body: dict, fragment: str) -> None:
    r = client.post("/api/v1/drawings", json=body)
    assert r.status_code == 422
    assert fragment in _message(r)


def test_self_crossing_can_be_allowed(client: TestClient) -> None:
    r = client.post(
        "/api/v1/drawings",
        json={"strokes": [[[0, 0], [1, 1], [1, 0], [0, 1]]], "allow_self_crossing": True},
    )
    assert r.status_code == 200, r.text
    (stroke,) = r.json()["strokes"]
    assert len(stroke) == 4  # the crossing stroke as drawn, mapped onto the LED plane


def test_plan_returns_a_timed_trajectory_with_the_led(client: TestClient) -> None:
    strokes = client.post("/api/v1/paths/text", json={"text": "I", "height": 0.04}).json()[
        "strokes"
    ]
    r = client.post("/api/v1/paths/plan", json={"strokes": strokes, "mode": "stepwise"})
    assert r.status_code == 200, r.text
    plan = r.json()
    K = len(plan["times"])
    assert np.array(plan["tendons"]).shape == (K, 3, 3)
    assert len(plan["led"]) == K and any(plan["led"]) and not plan["led"][0]
    assert np.array(plan["tip_positions"]).shape == (K, 3)
    assert plan["reachable"] and plan["out_of_reach"] == []
    assert plan["max_deviation"] < 1e-3
    assert plan["duration"] == pytest.approx(plan["times"][-1])
    assert plan["smoothness"] > 0
    csv = client.post(
        "/api/v1/paths/plan?format=csv", json={"strokes": strokes, "mode": "stepwise"}
    )
    assert csv.headers["content-type"].startswith("text/csv")
    lines = csv.text.strip().splitlines()
    assert lines[0].startswith("t_s,led,q1_1_m") and len(lines) == K + 1


def test_plan_flags_unreachable_strokes_before_anything_moves(client: TestClient) -> None:
    plane = default_drawing_plane(Robot())
    far = plane.from_plane(np.array([[0.0, 0.0], [0.0, 0.35]])).tolist()
    r = client.post(
        "/api/v1/paths/plan", json={"strokes": [far], "mode": "stepwise", "spacing": 0.01}
    )
    assert r.status_code == 200
    assert not r.json()["reachable"] and r.json()["out_of_reach"]


@pytest.mark.parametrize(
    ("body", "fragment"),
    [
        ({"strokes": []}, "strokes: List should have at least 1 item"),
        (
            {"strokes": [[[0.2, 0, 0.1]]], "tip_speed": 0},
            "tip_speed: Input should be greater than 0",
        ),
        ({"strokes": [[[90.0, 0, 0]]]}, "far outside the arm's reach"),
        ({"strokes": [[[0.2, 0]]]}, "strokes.0.0: List should have at least 3 items"),
        ({"strokes": [[[0.2, False, 0.1]]]}, "strokes.0.0.1: Input should be a valid number"),
        (
            {"strokes": [[[0.2, 0, 0.1]]], "initial_tendons": [[0, 0, 0.5]] * 3},
            "body.initial_tendons.0.2: 0.5 m is outside",
        ),
    ],
)
def test_bad_plan_requests_are_a_422(client: TestClient, body: dict, fragment: str) -> None:
    r = client.post("/api/v1/paths/plan", json=body)
    assert r.status_code == 422
    assert fragment in _message(r)


def test_draw_page_is_served(client: TestClient) -> None:
    r = client.get("/draw")
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/html")
    assert "/drawings" in r.text and "<canvas" in r.text


def test_an_svg_with_too_many_paths_is_a_quick_422(client: TestClient) -> None:
    paths = "".join(f'<path d="M{i % 90} {i // 90} C1 2 3 4 5 6"/>' for i in range(2000))
    svg = f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">{paths}</svg>'
    r = client.post("/api/v1/paths/svg", content=svg.encode(), headers=SVG_TYPE)
    assert r.status_code == 422
    assert "svg: at most 500 paths" in _message(r)


def test_the_canvas_without_a_studio_is_the_default_planes_reachable_rectangle(
    client: TestClient,
) -> None:
    canvas = client.get("/api/v1/drawings/canvas").json()
    u0, u1, v0, v1 = canvas["area"]
    assert canvas["studio"] is False and canvas["scene"] is None
    assert canvas["width"] == pytest.approx(u1 - u0) and canvas["height"] == pytest.approx(v1 - v0)
    assert canvas["label"] == (
        f"reachable rectangle {u1 - u0:.2f} × {v1 - v0:.2f} m of the drawing plane"
    )
    plane = default_drawing_plane(Robot())
    np.testing.assert_allclose(canvas["plane"]["origin"], plane.origin)


def test_a_drawing_sent_with_the_canvas_area_lands_on_its_edges(client: TestClient) -> None:
    canvas = client.get("/api/v1/drawings/canvas").json()
    corners = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    r = client.post(
        "/api/v1/drawings",
        json={
            "strokes": [corners],
            "aspect": canvas["aspect"],
            "plane": canvas["plane"],
            "area": canvas["area"],
        },
    )
    assert r.status_code == 200, r.text
    plane = default_drawing_plane(Robot())
    uv = plane.to_plane(np.array(r.json()["strokes"][0]))
    u0, u1, v0, v1 = canvas["area"]
    np.testing.assert_allclose(uv, [[u0, v1], [u1, v1], [u1, v0], [u0, v0]], atol=1e-12)
    assert r.json()["area"] == pytest.approx(canvas["area"])


@pytest.mark.parametrize(
    ("area", "fragment"),
    [
        ([0.1, -0.1, 0.0, 0.1], "area: Value error, expected [u0, u1, v0, v1] with u0 < u1"),
        ([0.0, 0.1, 0.0], "area: List should have at least 4 items"),
        ([0.0, 0.1, 0.0, 5.0], "area: Value error, every bound must be within ±2.0 m"),
    ],
)
def test_a_bad_area_is_a_422_naming_it(client: TestClient, area: list, fragment: str) -> None:
    r = client.post("/api/v1/drawings", json={"strokes": [[[0.5, 0.5]]], "area": area})
    assert r.status_code == 422
    assert fragment in _message(r), _message(r)
