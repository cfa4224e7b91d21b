"""POST /paths/fit-arcs: a centreline from the arm's base -> arcs that POST /grow takes as is."""

import numpy as np
import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from core.grow import ArcPath

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def client(api_app: FastAPI) -> TestClient:
    return TestClient(api_app)


def centreline() -> list[list[float]]:
    """A gentle 3D curve from the base that the modules can make (base frame, m)."""
    path = ArcPath.from_rows([[0.12, 3.0, 0.0], [0.13, 3.0, 1.0], [0.13, 2.0, 2.0]])
    return path.points_at(np.linspace(0.0, path.total_length, 50)).tolist()


def test_fitted_arcs_feed_grow_unchanged_and_the_tip_ends_at_the_last_point(
    client: TestClient,
) -> None:
    r = client.post("/api/v1/paths/fit-arcs", json={"points": centreline()})
    assert r.status_code == 200, r.text
    fit = r.json()
    assert fit["within_limits"] and fit["reasons"] == []
    assert fit["max_error"] < 1e-3 and fit["rms_error"] <= fit["max_error"]
    assert set(fit["arcs"][0]) == {"length", "curvature", "direction"}
    assert len(fit["arc_checks"]) == len(fit["arcs"])
    r = client.post(
        "/api/v1/grow",
        json={"path": fit["arcs"], "method": "heuristic", "steps": 10},
    )
    assert r.status_code == 200, r.text
    steps = r.json()["steps"]
    assert steps[-1]["tip_error"] < 1e-6 and all(s["feasible"] for s in steps)
    # The same growth straight from the points: the fit comes back with it.
    r = client.post(
        "/api/v1/grow",
        json={"points": centreline(), "method": "heuristic", "steps": 10},
    )
    assert r.status_code == 200, r.text
    assert r.json()["fit"]["max_error"] == pytest.approx(fit["max_error"])


def test_a_too_tight_bend_is_reported_then_refused_for_growing(client: TestClient) -> None:
    t = np.linspace(0.0, 1.0, 20)[:, None]
    # Straight up 0.15 m, a quarter circle of radius 40 mm (25 1/m), 0.15 m straight on.
    up = t * np.array([0.0, 0.0, 0.15])
    a = np.linspace(0.0, np.pi / 2, 20)[:, None]
    bend = np.hstack([0.04 * (1 - np.cos(a)), 0 * a, 0.15 + 0.04 * np.sin(a)])
    out = bend[-1] + t * np.array([0.15, 0.0, 0.0])
    points = np.vstack([up, bend, out]).tolist()
    r = client.post(
        "/api/v1/paths/fit-arcs", json={"points": points, "limits": {"max_curvature": 40.0}}
    )
    assert r.status_code == 200, r.text
    fit = r.json()
    assert not fit["within_limits"]
    assert any("bends too tightly" in reason for reason in fit["reasons"])
    assert any(not c["within_limits"] for c in fit["arc_checks"])
    r = client.post(
        "/api/v1/grow", json={"points": points, "limits": {"max_curvature": 40.0}, "steps": 5}
    )
    assert r.status_code == 422
    assert r.json()["detail"][0]["loc"] == ["body", "points"]
    assert "bends too tightly" in r.json()["message"]


def test_bad_centrelines_and_limits_name_the_field(client: TestClient) -> None:
    r = client.post("/api/v1/paths/fit-arcs", json={"points": [[0, 0, 0.3], [0, 0, 0.9]]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "points"]
    assert "too long for the 3 modules" in r.json()["message"]
    r = client.post("/api/v1/paths/fit-arcs", json={"points": [[0, 0]]})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"][:2] == ["body", "points"]
    r = client.post(
        "/api/v1/paths/fit-arcs",
        json={"points": centreline(), "limits": {"min_length": 0.2, "max_length": 0.1}},
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "limits"]
    r = client.post("/api/v1/grow", json={"path": [], "points": centreline()})
    assert r.status_code == 422
    r = client.post(
        "/api/v1/grow",
        json={"path": [{"length": 0.3, "curvature": 0}], "points": centreline()},
    )
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["body", "points"]
    assert "not both" in r.json()["message"]
    r = client.post("/api/v1/grow", json={"steps": 5})
    assert r.status_code == 422 and "one of them" in r.json()["message"]
    # The server keeps serving.
    assert client.post("/api/v1/paths/fit-arcs", json={"points": centreline()}).status_code == 200


def test_free_bounds_are_accepted_by_grow(client: TestClient) -> None:
    r = client.post(
        "/api/v1/grow",
        json={"points": centreline(), "method": "heuristic", "bounds": "free", "steps": 5},
    )
    assert r.status_code == 200, r.text
    assert r.json()["bounds"] == "free"
