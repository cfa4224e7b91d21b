import csv
import io
import math

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

pytestmark = pytest.mark.processes

PATH = [
    {"length": 0.16, "curvature": 4.9087, "direction": 0.0},
    {"length": 0.16, "curvature": 4.9087, "direction": math.pi},
    {"length": 0.16, "curvature": 4.9087, "direction": math.pi},
]


@pytest.fixture(scope="module")
def client(api_app: FastAPI) -> TestClient:
    return TestClient(api_app)


def test_grow_returns_one_entry_per_step(client: TestClient) -> None:
    r = client.post(
        "/api/v1/grow",
        json={
            "path": PATH,
            "method": "heuristic",
            "steps": 10,
            "bounds": "seed",
            "min_module_length": None,
        },
    )
    assert r.status_code == 200, r.text
    steps = r.json()["steps"]
    assert len(steps) == 10
    assert set(steps[0]["modules"][0]) == {"length", "theta", "phi"}
    assert steps[-1]["tip_error"] < 1e-6
    assert len(steps[0]["tendons"]) == 3


def test_grow_and_plan_as_csv_give_one_row_per_step(client: TestClient) -> None:
    body = {"path": PATH, "method": "heuristic", "steps": 10, "bounds": "seed"}
    steps = client.post("/api/v1/grow", json=body).json()["steps"]
    r = client.post("/api/v1/grow", params={"format": "csv"}, json=body)
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert len(rows) == len(steps)
    for row, step in zip(rows, steps, strict=True):
        assert float(row["q3_2_m"]) == pytest.approx(step["tendons"][2][1], abs=1e-9)
        assert float(row["tip_error_m"]) == pytest.approx(step["tip_error"], abs=1e-9)
        assert row["clearance_m"] == row["collides"] == ""  # no scene checked
    plan = {"scene": "wall_two_holes", "method": "heuristic"}
    growth = client.post("/api/v1/plan", json=plan).json()["growth"]["steps"]
    rows = list(
        csv.DictReader(
            io.StringIO(client.post("/api/v1/plan", params={"format": "csv"}, json=plan).text)
        )
    )
    assert [float(r["clearance_m"]) for r in rows] == pytest.approx(
        [s["clearance"] for s in growth], abs=1e-9
    )
    assert {r["collides"] for r in rows} == {"0"}  # a collision-free plan


def test_grow_rejects_bad_input_with_field_and_limit(client: TestClient) -> None:
    r = client.post("/api/v1/grow", json={"path": PATH, "steps": 1})
    assert r.status_code == 422 and "steps" in r.json()["message"]
    assert "greater than or equal to 2" in r.json()["message"]
    r = client.post("/api/v1/grow", json={"path": [{"length": -1, "curvature": 1}]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "path", 0, "length"]
    assert "greater than 0" in r.json()["message"]
    r = client.post("/api/v1/grow", json={"path": [{"length": 0.05, "curvature": 1}]})
    assert r.status_code == 422 and "shorter than the compressed arm" in r.json()["message"]
    r = client.post("/api/v1/grow", json={"path": PATH, "method": "magic"})
    assert r.status_code == 422 and "method" in r.json()["message"]


def test_scenes(client: TestClient) -> None:
    names = client.get("/api/v1/scenes").json()["scenes"]
    assert {"wall_two_holes", "maze", "default"} <= set(names)
    scene = client.get("/api/v1/scenes/wall_two_holes").json()
    assert scene["obstacles"] and scene["obstacles"][0]["type"] == "box"
    assert client.get("/api/v1/scenes/nowhere").status_code == 404


def test_plan_wall_two_holes_is_collision_free(client: TestClient) -> None:
    r = client.post("/api/v1/plan", json={"scene": "wall_two_holes", "method": "heuristic"})
    assert r.status_code == 200, r.text
    plan = r.json()
    assert plan["status"] == "ok" and plan["collision_free"]
    assert plan["tip_error"] <= 0.005
    last = plan["growth"]["steps"][-1]
    assert not last["collides"] and last["clearance"] > 0
    # The tip ends beyond the second wall (world x > 0.43).
    assert last["backbone_world"][-1][0] > 0.43


def test_plan_errors(client: TestClient) -> None:
    assert client.post("/api/v1/plan", json={"scene": "nowhere"}).status_code == 404
    r = client.post("/api/v1/plan", json={"scene": "default"})
    assert r.status_code == 422 and "goal" in r.json()["message"]
    r = client.post("/api/v1/plan", json={"scene": "../etc"})
    assert r.status_code == 422


@pytest.mark.parametrize("length", [251, 300, 5000])
def test_very_long_scene_names_are_not_a_server_error(client: TestClient, length: int) -> None:
    r = client.get(f"/api/v1/scenes/{'a' * length}")
    assert r.status_code == 422, r.text
    assert r.json()["message"] == "name: String should have at most 64 characters"
    r = client.post("/api/v1/plan", json={"scene": "a" * length})
    assert r.status_code == 422 and "scene" in r.json()["message"], r.text
