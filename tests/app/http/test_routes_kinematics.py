"""GET /robot, POST /fk, /ik, /ik/trajectory over HTTP, including bad input, limits and auth."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from origami_testing import http, reachable_random_targets

from app.http import create_api
from app.http.limits import MAX_BODY_BYTES
from app.http.local_server import serve_in_thread
from core import Robot, forward_kinematics, pick_and_place_targets, solve_ik

pytestmark = pytest.mark.processes

TENDONS = [[0.02, 0.05, 0.03], [0.04, 0.01, 0.06], [0.03, 0.03, 0.08]]


@pytest.fixture(scope="module")
def client(tmp_path_factory: pytest.TempPathFactory) -> Iterator[httpx.Client]:
    db = tmp_path_factory.mktemp("kin") / "studio.db"
    app = create_api(robot=Robot(), db_path=db)
    with serve_in_thread(app, lifespan=False) as url, httpx.Client(base_url=url, timeout=120) as c:
        yield c


def _target_of(tendons: list[list[float]]) -> dict[str, list[float]]:
    T = forward_kinematics(Robot(), np.array(tendons))
    return {"position": T[:3, 3].tolist(), "axis": T[:3, 2].tolist()}


def test_robot_describes_the_seed_arm(client: httpx.Client) -> None:
    body = client.get("/api/v1/robot").json()
    assert body["name"] == "origami3"
    assert body["n_modules"] == 3 and len(body["modules"]) == 3
    module = body["modules"][0]
    assert module["min_length"] == pytest.approx(0.08)
    assert module["max_length"] == pytest.approx(0.18)
    assert module["radius"] == pytest.approx(0.04)
    assert np.degrees(module["max_bend"]) == pytest.approx(95.49, abs=0.01)


def test_fk_of_a_straight_arm(client: httpx.Client) -> None:
    response = client.post("/api/v1/fk", json={"tendons": [[0.0] * 3] * 3})
    assert response.status_code == 200
    body = response.json()
    assert body["tip"]["position"] == pytest.approx([0.0, 0.0, 0.24])
    assert np.allclose(body["tip"]["rotation"], np.eye(3))
    assert [a["length"] for a in body["arcs"]] == pytest.approx([0.08] * 3)
    assert len(body["backbone"]) == 3 * 10 + 1
    assert body["backbone"][-1] == pytest.approx([0.0, 0.0, 0.24])


def test_fk_matches_core(client: httpx.Client) -> None:
    body = client.post("/api/v1/fk", json={"tendons": TENDONS, "points_per_module": 4}).json()
    T = forward_kinematics(Robot(), np.array(TENDONS))
    assert body["tip"]["position"] == pytest.approx(T[:3, 3].tolist())
    assert len(body["backbone"]) == 13


@pytest.mark.parametrize(
    ("tendons", "words"),
    [
        ([[0.0] * 3] * 2, ["tendons", "(3, 3)"]),
        ([[0.0, 0.0]] * 3, ["tendons", "at least 3"]),
        ([[0.0, 0.0, 0.2]] * 3, ["tendons", "0.1"]),
        ([[0.0, 0.0, -0.01]] * 3, ["tendons", "bounds"]),
    ],
)
def test_fk_rejects_bad_tendons(client: httpx.Client, tendons: object, words: list[str]) -> None:
    response = client.post("/api/v1/fk", json={"tendons": tendons})
    assert response.status_code == 422
    message = response.json()["message"]
    for word in words:
        assert word in message


def test_nan_is_rejected_naming_the_field(client: httpx.Client) -> None:
    raw = b'{"tendons": [[NaN, 0, 0], [0, 0, 0], [0, 0, 0]]}'
    response = client.post("/api/v1/fk", content=raw, headers={"content-type": "application/json"})
    assert response.status_code == 422
    assert "tendons[0][0]" in response.json()["message"]
    assert "finite" in response.json()["message"]


def test_ik_reaches_a_reachable_target_with_every_method(client: httpx.Client) -> None:
    target = _target_of(TENDONS)
    for method in ("dls", "cost1", "cost2", "cost3"):
        body = client.post("/api/v1/ik", json={"target": target, "method": method}).json()
        assert body["status"] == "converged", method
        assert body["position_error"] < 1e-4
        assert body["method"] == method
        tip = client.post("/api/v1/fk", json={"tendons": body["tendons"]}).json()["tip"]
        assert tip["position"] == pytest.approx(target["position"], abs=1e-4)


def test_ik_equals_core_solve_ik(client: httpx.Client) -> None:
    target = _target_of(TENDONS)
    initial = [[0.03] * 3] * 3
    body = client.post(
        "/api/v1/ik", json={"target": target, "initial_tendons": initial, "method": "cost3"}
    ).json()
    from app.schemas.ik_results import target_from_dict

    expected = solve_ik(Robot(), target_from_dict(target), initial=np.array(initial))
    assert np.allclose(body["tendons"], expected.tendons)
    assert body["iterations"] == expected.iterations


def test_unreachable_target_is_200_with_best_effort(client: httpx.Client) -> None:
    response = client.post("/api/v1/ik", json={"target": {"position": [0.0, 0.0, 1.0]}})
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "unreachable"
    assert body["position_error"] == pytest.approx(1.0 - 0.54, abs=1e-3)  # fully extended


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ({"target": {"position": [0, 0, 0.3]}, "method": "newton"}, ["method", "cost3"]),
        ({"target": {"position": [0, 0.3]}}, ["target.position", "at least 3"]),
        ({"target": {"position": [0, 0, 0.3], "axis": [0, 0, 0]}}, ["target.axis", "non-zero"]),
        (
            {"target": {"position": [0, 0, 0.3], "rotation": [[1, 0, 0], [0, 1, 0], [0, 0, 2]]}},
            ["target.rotation", "rotation"],
        ),
        (
            {"target": {"position": [0, 0, 0.3]}, "initial_tendons": [[0.5, 0, 0]] * 3},
            ["initial_tendons", "bounds"],
        ),
        (
            {"target": {"position": [0, 0, 0.3]}, "options": {"max_iterations": 0}},
            ["options.max_iterations", "greater than or equal to 1"],
        ),
        (
            {"target": {"position": [0, 0, 0.3]}, "options": {"position_weight": 0.9}},
            ["position_weight", "must be 1"],
        ),
        ({"target": {"position": [0, 0, 0.3]}, "speed": 3}, ["speed", "not permitted"]),
        (
            {"target": {"position": [0, 0, 0.3]}, "options": {"first_guess": "nearest"}},
            ["options.first_guess", "initial", "table"],
        ),
        ({"target": {"position": [0, 0, 0.3], "axiz": [0, 0, 1]}}, ["target.axiz"]),
    ],
)
def test_ik_rejects_bad_input(client: httpx.Client, body: object, words: list[str]) -> None:
    response = client.post("/api/v1/ik", json=body)
    assert response.status_code == 422, response.text
    message = response.json()["message"]
    for word in words:
        assert word in message


def test_malformed_json_is_422(client: httpx.Client) -> None:
    response = client.post(
        "/api/v1/ik", content=b"{not json", headers={"content-type": "application/json"}
    )
    assert response.status_code == 422


def test_trajectory_follows_pick_and_place(client: httpx.Client) -> None:
    targets = [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(Robot(), steps=20)
    ]
    response = client.post("/api/v1/ik/trajectory", json={"targets": targets})
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "converged"
    assert len(body["tendons"]) == 20 and len(body["solve_time_per_step"]) == 20
    assert max(body["position_errors"]) < 1e-4
    steps = np.abs(np.diff(np.array(body["tendons"]).reshape(20, -1), axis=0)).sum()
    assert body["smoothness"] >= steps
    assert body["mode"] == "stepwise" and body["method"] == "cost3"
    whole = client.post("/api/v1/ik/trajectory", json={"targets": targets, "mode": "whole"})
    assert whole.status_code == 200 and whole.json()["mode"] == "whole"
    assert whole.json()["smoothness"] <= body["smoothness"] + 1e-9


def test_trajectory_bounds_and_kinds(client: httpx.Client) -> None:
    one = {"position": [0.0, 0.0, 0.3]}
    too_many = client.post("/api/v1/ik/trajectory", json={"targets": [one] * 10_001})
    assert too_many.status_code == 422
    assert "targets" in too_many.json()["message"] and "10000" in too_many.json()["message"]
    mixed = client.post(
        "/api/v1/ik/trajectory",
        json={"targets": [one, {"position": [0.0, 0.0, 0.3], "axis": [0, 0, 1]}]},
    )
    assert mixed.status_code == 422 and "one kind" in mixed.json()["message"]
    empty = client.post("/api/v1/ik/trajectory", json={"targets": []})
    assert empty.status_code == 422


def test_oversized_body_is_413_and_the_server_keeps_serving(client: httpx.Client) -> None:
    big = b'{"targets": [' + b'{"position": [0.0, 0.0, 0.3]},' * (MAX_BODY_BYTES // 28) + b"]}"
    response = client.post(
        "/api/v1/ik/trajectory", content=big, headers={"content-type": "application/json"}
    )
    assert response.status_code == 413
    assert "too large" in response.json()["detail"]
    assert "too large" in response.json()["message"]  # every error body has a message

    def chunks() -> Iterator[bytes]:  # no Content-Length: counted while streaming
        for _ in range(MAX_BODY_BYTES // 65536 + 2):
            yield b" " * 65536

    streamed = client.post(
        "/api/v1/fk", content=chunks(), headers={"content-type": "application/json"}
    )
    assert streamed.status_code == 413
    assert client.get("/api/v1/robot").status_code == 200


def test_every_error_body_has_a_message(client: httpx.Client) -> None:
    missing = client.get("/api/v1/jobs/no-such-job")
    assert missing.status_code == 404
    assert missing.json()["message"]
    unknown = client.get("/api/v1/no-such-route")
    assert unknown.status_code == 404 and unknown.json()["message"] == "Not Found"


def test_openapi_documents_the_contract(client: httpx.Client) -> None:
    schema = client.get("/openapi.json").json()
    components = schema["components"]["schemas"]
    ik = components["IKRequest"]["properties"]
    assert set(ik) == {"target", "method", "initial_tendons", "options"}
    assert ik["method"]["description"]
    response = components["IKResponse"]["properties"]
    for name in ("tendons", "status", "position_error", "orientation_error", "iterations"):
        assert response[name]["description"], name
    trajectory = components["TrajectoryRequest"]["properties"]["targets"]
    assert trajectory["maxItems"] == 10_000
    assert "IkBatchResult" in components and "SweepResult" in components
    assert client.get("/docs").status_code == 200


def test_api_token_is_required_when_set(tmp_path: Path) -> None:
    token = "s3cret-long-enough"
    app = create_api(robot=Robot(), db_path=tmp_path / "s.db", api_token=token)
    with serve_in_thread(app, lifespan=False) as url:
        assert http.get(f"{url}/api/v1/robot").status_code == 401
        wrong = http.get(f"{url}/api/v1/robot", headers={"Authorization": "Bearer nope"})
        assert wrong.status_code == 401
        ok = http.get(f"{url}/api/v1/robot", headers={"Authorization": f"Bearer {token}"})
        assert ok.status_code == 200
        posted = http.post(f"{url}/api/v1/jobs", json={"kind": "sweep", "params": {}})
        assert posted.status_code == 401
        assert http.get(f"{url}/openapi.json").status_code == 401  # every page needs it too
        bearer = {"Authorization": f"Bearer {token}"}
        schema = http.get(f"{url}/openapi.json", headers=bearer).json()
        assert "HTTPBearer" in json.dumps(schema["components"].get("securitySchemes", {}))


def test_the_table_first_guess_converges_more_often_from_a_single_start(
    client: httpx.Client,
) -> None:
    converged = {"initial": 0, "table": 0}
    for target in reachable_random_targets(Robot(), 40, seed=7, kind="position"):
        for guess in converged:
            body = {
                "target": {"position": target.position.tolist()},
                "options": {"restarts": 0, "first_guess": guess},
            }
            converged[guess] += client.post("/api/v1/ik", json=body).json()["status"] == "converged"
    assert converged["table"] > converged["initial"], converged
    assert converged["table"] >= 36, converged  # ~98% of reachable targets


def test_ik_iterations_times_restarts_are_bounded(client: httpx.Client) -> None:
    body = {
        "target": {"position": [0.05, 0.0, 0.40], "axis": [0, 0, 1]},
        "options": {"max_iterations": 20_000, "restarts": 16},
    }
    r = client.post("/api/v1/ik", json=body)
    assert r.status_code == 422
    assert "options" in r.json()["message"] and "at most 40000" in r.json()["message"]


def test_fk_accepts_the_flat_form_too(api_app: Any) -> None:
    from fastapi.testclient import TestClient

    client = TestClient(api_app)
    rows = client.post("/api/v1/fk", json={"tendons": [[0.02, 0.0, 0.01]] * 3})
    flat = client.post("/api/v1/fk", json={"tendons": [0.02, 0.0, 0.01] * 3})
    assert rows.status_code == 200 and flat.status_code == 200
    assert flat.json()["tip"] == rows.json()["tip"]
    bad = client.post("/api/v1/fk", json={"tendons": [0.02, 0.0]})
    assert bad.status_code == 422 and "tendons" in bad.json()["message"]


def test_a_body_without_a_json_content_type_gets_a_hint(api_app: Any) -> None:
    from fastapi.testclient import TestClient

    client = TestClient(api_app)
    body = b'{"target": {"position": [0.05, 0, 0.4]}}'
    response = client.post("/api/v1/ik", content=body)
    assert response.status_code == 415  # refused before the body is parsed
    assert "Content-Type: application/json" in response.json()["detail"]
    ok = client.post("/api/v1/ik", content=body, headers={"content-type": "application/json"})
    assert ok.status_code == 200
