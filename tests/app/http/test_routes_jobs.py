"""/api/v1/jobs over HTTP: lifecycle, progress, results as JSON/CSV/PNG/NPZ, cancel, bad input,
concurrent submissions, and a restart in the middle of running jobs."""

from __future__ import annotations

import csv
import io
import sqlite3
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from fastapi import FastAPI
from job_testing import pick_and_place_target_dicts, slow_ik_batch
from origami_testing import fill_filesystem, wait_for

from app.http import create_api
from app.http.local_server import serve_in_thread
from app.schemas.ik_results import options_from_dict, target_from_dict
from core import Robot, solve_ik

pytestmark = pytest.mark.processes

Wait = Callable[..., dict[str, Any]]


def _targets(steps: int) -> list[dict[str, Any]]:
    return pick_and_place_target_dicts(Robot(), steps=steps)


INITIAL = solve_ik(Robot(), target_from_dict(_targets(6)[0])).tendons.tolist()


@pytest.fixture(scope="module")
def api(tmp_path_factory: pytest.TempPathFactory) -> FastAPI:
    db = tmp_path_factory.mktemp("jobs") / "studio.db"
    return create_api(robot=Robot(), db_path=db, max_workers=1)


@pytest.fixture(scope="module")
def client(api: FastAPI) -> Iterator[httpx.Client]:
    with serve_in_thread(api) as url, httpx.Client(base_url=url, timeout=120) as c:
        yield c


def _submit(client: httpx.Client, kind: str, params: dict[str, Any]) -> str:
    response = client.post("/api/v1/jobs", json={"kind": kind, "params": params})
    assert response.status_code == 202, response.text
    assert response.json()["status"] == "queued"
    return response.json()["id"]


def test_ik_batch_lifecycle_results_equal_ik(client: httpx.Client, wait_for_job: Wait) -> None:
    targets = _targets(1500)  # two chunks
    job_id = _submit(client, "ik_batch", {"targets": targets, "initial_tendons": INITIAL})
    seen = []
    while (info := client.get(f"/api/v1/jobs/{job_id}").json())["status"] not in ("done",):
        assert info["status"] in ("queued", "running"), info
        seen.append(info["progress"])
        time.sleep(0.02)
    assert seen == sorted(seen) and all(0 <= p < 1 for p in seen)
    assert info["progress"] == 1.0 and info["chunks_total"] == 2
    assert info["finished_at"] >= info["started_at"] >= info["created_at"]
    assert info["elapsed"] > 0 and info["error"] is None

    results = client.get(f"/api/v1/jobs/{job_id}/result").json()["results"]
    assert len(results) == 1500
    assert {r["status"] for r in results} == {"converged"}
    for i in (0, 333, 1499):
        single = client.post(
            "/api/v1/ik", json={"target": targets[i], "initial_tendons": INITIAL}
        ).json()
        assert np.allclose(results[i]["tendons"], single["tendons"], atol=1e-12)
        assert results[i]["iterations"] == single["iterations"]
        assert set(results[i]) == set(single)

    table = list(
        csv.reader(io.StringIO(client.get(f"/api/v1/jobs/{job_id}/result?format=csv").text))
    )
    assert table[0][:3] == ["index", "status", "position_error"] and len(table) == 1501
    assert float(table[1 + 333][-1]) == pytest.approx(results[333]["tendons"][2][2])
    png = client.get(f"/api/v1/jobs/{job_id}/result", params={"format": "png"})
    assert png.status_code == 422 and "no png" in png.json()["message"]

    download = client.get(f"/api/v1/jobs/{job_id}/result", params={"format": "npz"})
    assert download.status_code == 200
    assert f"ik_batch-{job_id[:8]}.npz" in download.headers["content-disposition"]
    with np.load(io.BytesIO(download.content), allow_pickle=False) as npz:
        assert npz["tendons"].shape == (1500, 3, 3) and npz["T_base_tip"].shape == (1500, 4, 4)
        assert npz["tendons"].tolist() == [r["tendons"] for r in results]
        assert npz["status"].tolist() == [r["status"] for r in results]
        assert npz["iterations"].tolist() == [r["iterations"] for r in results]
        assert npz["T_base_tip"][:, :3, 3].tolist() == [r["tip"]["position"] for r in results]
        assert str(npz["method"]) == "cost3"


def test_trajectory_job_equals_the_endpoint_across_chunks(
    client: httpx.Client, wait_for_job: Wait
) -> None:
    targets = _targets(1100)  # two chunks, the second warm-started from the first
    job_id = _submit(client, "ik_trajectory", {"targets": targets})
    direct = client.post("/api/v1/ik/trajectory", json={"targets": targets}).json()
    assert wait_for_job(client, job_id)["status"] == "done"
    result = client.get(f"/api/v1/jobs/{job_id}/result").json()
    assert np.allclose(result["tendons"], direct["tendons"], atol=1e-12)
    assert result["smoothness"] == pytest.approx(direct["smoothness"])
    assert result["statuses"] == direct["statuses"]
    rows = client.get(f"/api/v1/jobs/{job_id}/result?format=csv").text.strip().split("\n")
    assert len(rows) == 1101


def test_sweep_gives_points_csv_and_a_png(client: httpx.Client, wait_for_job: Wait) -> None:
    params = {
        "preset_steps": 12,
        "methods": ["dls", "cost3"],
        "grid": {"trust_radius": [0.01, 0.02]},
    }
    job_id = _submit(client, "sweep", params)
    info = wait_for_job(client, job_id)
    assert info["status"] == "done", info
    result = client.get(f"/api/v1/jobs/{job_id}/result").json()
    assert [(p["method"], p["options"]["trust_radius"]) for p in result["points"]] == [
        ("dls", 0.01),
        ("dls", 0.02),
        ("cost3", 0.01),
        ("cost3", 0.02),
    ]
    assert all(p["converged_fraction"] == 1.0 for p in result["points"])
    assert result["n_targets"] == 12
    png = client.get(f"/api/v1/jobs/{job_id}/result?format=png")
    assert png.headers["content-type"] == "image/png" and png.content[:8] == b"\x89PNG\r\n\x1a\n"
    table = list(
        csv.DictReader(io.StringIO(client.get(f"/api/v1/jobs/{job_id}/result?format=csv").text))
    )
    assert [r["method"] for r in table] == ["dls", "dls", "cost3", "cost3"]


def test_cancel_a_running_job(client: httpx.Client, api: FastAPI, wait_for_job: Wait) -> None:
    job_id = _submit(client, "ik_batch", slow_ik_batch(1000))  # one chunk of tens of seconds
    while client.get(f"/api/v1/jobs/{job_id}").json()["status"] == "queued":
        time.sleep(0.02)
    cancelled = client.delete(f"/api/v1/jobs/{job_id}")
    assert cancelled.status_code == 200 and cancelled.json()["status"] == "cancelled"
    assert client.get(f"/api/v1/jobs/{job_id}/result").status_code == 409
    assert client.delete(f"/api/v1/jobs/{job_id}").status_code == 409
    runner = api.state.context.runner
    wait_for(lambda: job_id not in runner.active_job_ids, what="the runner dropping the job")
    info = client.get(f"/api/v1/jobs/{job_id}").json()
    assert info["status"] == "cancelled" and info["progress"] < 1
    # the runner moved on: a new job still completes
    quick = _submit(client, "ik_batch", {"targets": _targets(6), "initial_tendons": INITIAL})
    assert wait_for_job(client, quick)["status"] == "done"


def test_list_filters_and_unknown_ids(client: httpx.Client, wait_for_job: Wait) -> None:
    job_id = _submit(client, "ik_batch", {"targets": _targets(6), "initial_tendons": INITIAL})
    wait_for_job(client, job_id)
    done = client.get("/api/v1/jobs", params={"status": "done"}).json()["jobs"]
    assert job_id in [j["id"] for j in done] and {j["status"] for j in done} == {"done"}
    both = client.get("/api/v1/jobs", params=[("status", "done"), ("status", "cancelled")])
    assert {j["status"] for j in both.json()["jobs"]} <= {"done", "cancelled"}
    assert client.get("/api/v1/jobs", params={"status": "sleeping"}).status_code == 422
    assert client.get("/api/v1/jobs", params={"kind": "sweep"}).status_code == 200
    assert client.get("/api/v1/jobs/nope").status_code == 404
    assert client.get("/api/v1/jobs/nope/result").status_code == 404
    assert client.delete("/api/v1/jobs/nope").status_code == 404


@pytest.mark.parametrize(
    ("job", "words"),
    [
        ({"kind": "teleport", "params": {}}, ["kind"]),
        ({"kind": "ik_batch", "params": {"targets": []}}, ["params.targets", "at least 1"]),
        (
            {"kind": "ik_batch", "params": {"targets": [{"position": [0, 0, 0.3]}] * 10_001}},
            ["params.targets", "10000"],
        ),
        (
            {
                "kind": "ik_batch",
                "params": {
                    "targets": [{"position": [0, 0, 0.3]}],
                    "initial_tendons": [[1, 0, 0]] * 3,
                },
            },
            ["params.initial_tendons", "bounds"],
        ),
        (
            {"kind": "sweep", "params": {"grid": {"trust_radius": [-1.0]}}},
            ["trust_radius"],
        ),
        (
            {"kind": "sweep", "params": {"methods": ["dls"] * 6}},
            ["params.methods", "at most 5"],
        ),
        ({"kind": "ik_batch"}, ["params", "Field required"]),
    ],
)
def test_bad_jobs_are_rejected(client: httpx.Client, job: Any, words: list[str]) -> None:
    response = client.post("/api/v1/jobs", json=job)
    assert response.status_code == 422, response.text
    for word in words:
        assert word in response.json()["message"]


def test_concurrent_submissions_are_all_kept(client: httpx.Client, wait_for_job: Wait) -> None:
    params = {"targets": _targets(6), "initial_tendons": INITIAL}

    def submit(_: int) -> str:
        with httpx.Client(base_url=str(client.base_url), timeout=60) as own:
            return _submit(own, "ik_batch", params)

    with ThreadPoolExecutor(max_workers=8) as pool:
        ids = list(pool.map(submit, range(32)))
    assert len(set(ids)) == 32
    listed = {j["id"] for j in client.get("/api/v1/jobs", params={"limit": 1000}).json()["jobs"]}
    assert set(ids) <= listed
    assert {wait_for_job(client, i)["status"] for i in ids} == {"done"}


def _expected_chained(params: dict[str, Any], chunk: int) -> list[np.ndarray]:
    robot, out, targets = Robot(), [], params["targets"]
    options = options_from_dict(params.get("options"))
    for start in range(0, len(targets), chunk):
        q = None
        for raw in targets[start : start + chunk]:
            solution = solve_ik(robot, target_from_dict(raw), initial=q, options=options)
            out.append(solution.tendons)
            q = solution.tendons
    return out


def test_jobs_survive_a_restart_mid_run(tmp_path: Path, wait_for_job: Wait) -> None:
    from app.jobs.kind import CHUNK_TARGETS

    db = tmp_path / "studio.db"
    chained = [{"targets": _targets(n), "warm_start": "previous"} for n in (1400, 1300)]
    jobs = [slow_ik_batch(3000, stall_iterations=100), *chained]  # job 0: three chunks of seconds
    app = create_api(robot=Robot(), db_path=db, max_workers=1)
    with serve_in_thread(app) as url, httpx.Client(base_url=url, timeout=60) as client:
        ids = [_submit(client, "ik_batch", params) for params in jobs]
        deadline = time.monotonic() + 60
        while client.get(f"/api/v1/jobs/{ids[0]}").json()["chunks_done"] == 0:
            assert time.monotonic() < deadline
            time.sleep(0.02)
    # the server is gone; the jobs are still on disk, unfinished
    with sqlite3.connect(db) as con:
        statuses = dict(con.execute("SELECT id, status FROM jobs").fetchall())
    assert set(statuses) == set(ids)
    unfinished = [i for i in ids if statuses[i] in ("queued", "running")]
    assert ids[2] in unfinished and statuses[ids[0]] != "done"

    app = create_api(robot=Robot(), db_path=db, max_workers=1)  # a new server, same file
    with serve_in_thread(app) as url, httpx.Client(base_url=url, timeout=60) as client:
        infos = [wait_for_job(client, i, timeout=120) for i in ids]
        assert [i["status"] for i in infos] == ["done"] * 3
        for info in infos:  # jobs interrupted while running were picked up again
            assert info["attempts"] == (2 if statuses[info["id"]] == "running" else 1)
        for job_id, params in zip(ids, jobs, strict=True):
            results = client.get(f"/api/v1/jobs/{job_id}/result").json()["results"]
            expected = _expected_chained(params, CHUNK_TARGETS)
            assert len(results) == len(params["targets"])
            for got, want in zip(results, expected, strict=True):
                assert np.allclose(got["tendons"], want, atol=1e-12)


def test_a_job_that_fills_the_disk_fails_saying_so_and_the_server_serves_on(
    small_filesystem: Callable[[int], Path], wait_for_job: Wait
) -> None:
    directory = small_filesystem(8 * 1024)
    app = create_api(robot=Robot(), db_path=directory / "studio.db", max_workers=1)
    params = {"targets": _targets(4000)}  # 0.5 MB of params, 0.8 MB of chunks: over 1 MiB
    with serve_in_thread(app) as url, httpx.Client(base_url=url, timeout=60) as client:
        ballast = fill_filesystem(directory, leave_bytes=1024 * 1024)
        job_id = _submit(client, "ik_batch", params)
        info = wait_for_job(client, job_id, timeout=120)
        assert info["status"] == "failed", info
        assert "could not be stored: database or disk is full" in info["error"]
        result = client.get(f"/api/v1/jobs/{job_id}/result")
        assert result.status_code == 409, result.text  # no half result
        assert client.get("/api/v1/robot").status_code == 200
        ballast.unlink()
        again = _submit(client, "ik_batch", params)
        assert wait_for_job(client, again, timeout=120)["status"] == "done"
        results = client.get(f"/api/v1/jobs/{again}/result").json()["results"]
        assert len(results) == 4000


def _robot_of(modules: int) -> dict[str, Any]:
    module = {
        "min_length": 0.08,
        "max_length": 0.18,
        "radius": 0.04,
        "mass": 0.135,
        "axial_stiffness": 261.25,
        "torsional_stiffness": 25.668,
    }
    return {"name": "long", "modules": {"count": modules, "module": module}}


@pytest.mark.parametrize(
    ("kind", "params"),
    [
        ("grow", {"path": [{"length": 0.3, "curvature": 2.0}], "robot": _robot_of(64)}),
        ("grow_sweep", {"robot": _robot_of(9)}),
        ("draw", {"text": "WPI", "robot": _robot_of(64)}),
        ("draw", {"svg": "<svg>" + " " * 2_000_001 + "</svg>"}),
        ("grow", {"path": [{"length": 0.3, "curvature": 2.0}], "steps": 100_000}),
    ],
)
def test_every_kind_validates_its_params_at_submission(
    client: httpx.Client, kind: str, params: dict[str, Any]
) -> None:
    response = client.post("/api/v1/jobs", json={"kind": kind, "params": params})
    assert response.status_code == 422, response.text
    message = response.json()["message"]
    assert "params." in message and ("at most" in message or "less than" in message), message
