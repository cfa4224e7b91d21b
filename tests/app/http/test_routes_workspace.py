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
from core.workspace import MAX_PATH_POINTS, VoxelGrid

pytestmark = pytest.mark.processes

SQUARE = [[0.0, 0.0, 0.0], [0.04, 0.0, 0.0], [0.04, 0.04, 0.0], [0.0, 0.04, 0.0]]
"""A 4 cm square drawn level (base frame, m)."""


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
    # Without a path the answer is what it always was.
    assert set(body) == {"target", "axis", "points", "dexterity", "samples", "candidates"}


def _voxels(body: dict[str, object]) -> tuple[VoxelGrid, set[int]]:
    grid = VoxelGrid.for_robot(Robot(), voxel_size=float(body["path_voxel_size"]))  # type: ignore[arg-type]
    points = np.asarray(body["points"], dtype=float)
    return grid, set(grid.flat(grid.ijk(points)).tolist())


def test_a_path_gets_the_placements_that_keep_all_of_it_reachable(client: TestClient) -> None:
    r = client.post(
        "/api/v1/workspace", json={"target": "position", "samples": 20_000, "path": SQUARE}
    )
    assert r.status_code == 200, r.text
    body = r.json()
    grid, reachable = _voxels(body)
    assert body["path_voxel_size"] == 0.02 and body["reachable_voxels"] == len(reachable)
    placements = np.asarray(body["path_placements"])
    assert 0 < len(placements) < len(reachable)
    square = np.asarray(SQUARE)
    for t in placements:
        assert set(grid.flat(grid.ijk(square + t)).tolist()) <= reachable
    # One point: every reachable voxel is a placement.
    r = client.post(
        "/api/v1/workspace",
        json={"samples": 20_000, "path": [[0.0, 0.0, 0.0]], "path_voxel_size": 0.03},
    )
    assert r.status_code == 200, r.text
    one = r.json()
    assert len(one["path_placements"]) == one["reachable_voxels"] == len(_voxels(one)[1])
    # Longer than the arm can span: nowhere.
    far = [[-0.6, 0.0, 0.2], [0.6, 0.0, 0.2]]
    r = client.post("/api/v1/workspace", json={"samples": 2000, "path": far})
    assert r.status_code == 200 and r.json()["path_placements"] == []


def test_an_axis_target_places_the_path_where_the_end_plate_stays_level(
    client: TestClient,
) -> None:
    body = {"target": "axis", "samples": 20_000, "path": [[0, 0, 0], [0.03, 0, 0]], "seed": 2}
    r = client.post("/api/v1/workspace", json=body)
    assert r.status_code == 200, r.text
    level = r.json()
    grid, reachable = _voxels(level)
    placements = np.asarray(level["path_placements"])
    assert len(placements) > 0
    for t in placements:
        assert set(grid.flat(grid.ijk(np.array([[0, 0, 0], [0.03, 0, 0]]) + t)).tolist()) <= (
            reachable
        )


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
        ({"samples": 10, "path": [[0, 0, "NaN"]]}, ["body", "path", 0, 2]),
        ({"samples": 10, "path": [[0, 0]]}, ["body", "path", 0]),
        ({"samples": 10, "path": []}, ["body", "path"]),
        ({"samples": 10, "path": [[0, 0, 0]] * (MAX_PATH_POINTS + 1)}, ["body", "path"]),
        ({"samples": 10, "path_voxel_size": 0.05}, ["body", "path_voxel_size"]),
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
