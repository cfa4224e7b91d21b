"""POST /api/v1/workspace: reachable points with dexterity; bad input is a 422 naming the field
and the server keeps answering."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from app.schemas.workspace import MAX_REQUEST_SAMPLES
from core import Robot, Target, solve_ik


@pytest.fixture(scope="module")
def client(api_app: FastAPI) -> TestClient:
    return TestClient(api_app)


def test_position_workspace_has_one_point_and_dexterity_per_sample(client: TestClient) -> None:
    r = client.post("/api/v1/workspace", json={"target": "position", "samples": 3000})
    assert r.status_code == 200, r.text
    body = r.json()
    points = np.asarray(body["points"])
    assert points.shape == (3000, 3) and len(body["dexterity"]) == 3000
    assert body["axis"] is None and body["samples"] == body["candidates"] == 3000
    assert np.all(np.linalg.norm(points, axis=1) <= Robot().max_reach + 1e-6)
    assert min(body["dexterity"]) > 0


def test_axis_workspace_points_are_reachable_with_the_end_plate_level(
    client: TestClient,
) -> None:
    r = client.post("/api/v1/workspace", json={"target": "axis", "samples": 10_000, "seed": 7})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["axis"] == [0.0, 0.0, 1.0]
    points = np.asarray(body["points"])
    assert 0 < len(points) == len(body["dexterity"]) <= body["candidates"] < 10_000
    robot = Robot()
    for p in points[:: max(1, len(points) // 5)]:
        sol = solve_ik(robot, Target(position=p, axis=[0, 0, 1]), method="cost3")
        assert sol.status == "converged"


@pytest.mark.parametrize(
    ("body", "loc"),
    [
        ({"target": "axis", "axis": [0, 0, 0], "samples": 10}, ["body", "axis"]),
        ({"target": "axis", "axis": ["NaN", 0, 1], "samples": 10}, ["body", "axis", 0]),
        ({"target": "position", "samples": MAX_REQUEST_SAMPLES + 1}, ["body", "samples"]),
        ({"target": "position", "axis": [0, 0, 1], "samples": 10}, ["body", "axis"]),
        ({"target": "orientation", "samples": 10}, ["body", "target"]),
    ],
)
def test_bad_input_is_a_422_naming_the_field(
    client: TestClient, body: dict[str, object], loc: list[object]
) -> None:
    # NaN goes as the bare JSON token NaN (what json.dumps writes for float('nan')).
    text = json.dumps(body).replace('"NaN"', "NaN")
    r = client.post("/api/v1/workspace", content=text, headers={"content-type": "application/json"})
    assert r.status_code == 422, r.text
    assert r.json()["detail"][0]["loc"] == loc
    assert str(loc[1]) in r.json()["message"]
    assert client.get("/api/v1/robot").status_code == 200
