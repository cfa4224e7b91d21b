"""Heavy requests run in the bounded compute pool: cheap routes keep answering while one runs,
a request that takes too long or finds the pool full answers 503, and the server keeps
serving."""

from __future__ import annotations

import multiprocessing
import os
import re
import threading
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

import httpx
import pytest
from origami_testing import wait_for

from app.http import compute as compute_module
from app.http import create_api
from app.http.compute import ComputePool
from app.http.local_server import serve_in_thread
from core import Robot, pick_and_place_targets

pytestmark = pytest.mark.processes

ROBOT = Robot()
IK = {"target": {"position": [0.05, 0.0, 0.40], "axis": [0, 0, 1]}, "method": "cost3"}


def _trajectory(steps: int, *, mode: str = "whole") -> dict[str, Any]:
    """A trajectory request of pick-and-place targets; "whole" makes it heavy enough that
    the cheap requests of a test are answered while it still runs (10,000 steps: seconds)."""
    targets = [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(ROBOT, steps=steps)
    ]
    return {"targets": targets, "mode": mode, "method": "cost3"}


@pytest.fixture
def serve(tmp_path: Any) -> Iterator[Any]:
    """serve(compute) -> (client, pool): the API on a loopback port with that pool."""
    stack: list[Any] = []

    def start(pool: ComputePool) -> tuple[httpx.Client, ComputePool]:
        app = create_api(robot=ROBOT, db_path=tmp_path / "jobs.db", compute=pool)
        server = serve_in_thread(app, lifespan=False)
        url = server.__enter__()
        stack.append(server)
        client = httpx.Client(base_url=url, timeout=300)
        stack.append(client)
        return client, pool

    yield start
    for item in reversed(stack):
        item.__exit__(None, None, None)


def test_cheap_routes_answer_while_a_heavy_request_runs(serve: Any) -> None:
    client, pool = serve(ComputePool(workers=2))
    # Both workers up: until one is, tasks run in the server one at a time, the cheap behind
    # the heavy.
    pool.start(wait=True)
    assert len(pool.worker_pids()) == 2
    assert client.post("/api/v1/ik", json=IK).status_code == 200  # kernels loaded
    with ThreadPoolExecutor(1) as background:
        heavy: Future[httpx.Response] = background.submit(
            client.post, "/api/v1/ik/trajectory", json=_trajectory(10_000)
        )
        wait_for(lambda: pool.pending >= 1, what="the heavy request to start")
        robot = client.get("/api/v1/robot")
        ik = client.post("/api/v1/ik", json=IK)
        still_running = not heavy.done()
        assert robot.status_code == 200 and robot.json()["n_modules"] == 3
        assert ik.status_code == 200 and ik.json()["status"] == "converged"
        assert still_running, "the heavy request ended before the cheap ones were asked"
        assert heavy.result().status_code == 200


def test_a_request_over_the_time_limit_answers_503_and_the_server_serves_on(serve: Any) -> None:
    client, _ = serve(ComputePool(workers=1, timeout=0.2))
    response = client.post("/api/v1/ik/trajectory", json=_trajectory(10_000))
    assert response.status_code == 503
    assert "took longer than 0.2 s" in response.json()["detail"]
    assert client.get("/api/v1/robot").status_code == 200


def test_a_full_pool_answers_503_busy(serve: Any) -> None:
    client, pool = serve(ComputePool(workers=1, max_waiting=0))
    started = threading.Event()
    with ThreadPoolExecutor(1) as background:
        heavy = background.submit(
            lambda: (started.set(), client.post("/api/v1/ik/trajectory", json=_trajectory(10_000)))
        )
        started.wait()
        wait_for(lambda: pool.pending >= 1, what="the heavy request to start")
        busy = client.post("/api/v1/ik", json=IK)
        assert busy.status_code == 503 and "server busy" in busy.json()["detail"]
        assert busy.headers["retry-after"] == "1"
        assert heavy.result()[1].status_code == 200
    assert client.post("/api/v1/ik", json=IK).status_code == 200


def test_a_timed_out_request_stops_its_work_and_its_worker_is_replaced(serve: Any) -> None:
    pool = ComputePool(workers=1, timeout=0.5)
    client, _ = serve(pool)
    pool.start(wait=True)
    (computing,) = pool.worker_pids()
    assert computing != os.getpid()  # the work runs in another process
    response = client.post("/api/v1/ik/trajectory", json=_trajectory(10_000))
    assert response.status_code == 503
    assert "was stopped" in response.json()["detail"]
    assert not Path(f"/proc/{computing}").exists(), "the timed-out work is still running"
    wait_for(lambda: len(pool.worker_pids()) == 1, timeout=180, what="a fresh worker")
    assert pool.worker_pids() != [computing]
    assert client.post("/api/v1/ik", json=IK).json()["status"] == "converged"


def test_errors_of_the_work_keep_their_status(serve: Any) -> None:
    client, _ = serve(ComputePool(workers=1))
    # A 422 raised inside the worker (the glyph check runs with the drawing plane's region).
    response = client.post("/api/v1/paths/text", json={"text": "\u2603"})
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"][:2] == ["body", "text"]


def _without_solve_time(body: bytes) -> bytes:
    """The answer's bytes but its wall-time field (differs from run to run)."""
    return re.sub(rb'"solve_time":[^,}]+', b"", body)


def test_until_a_worker_is_ready_the_server_answers_itself_with_the_same_bytes(
    serve: Any,
) -> None:
    client, pool = serve(ComputePool(workers=1, in_server_until_ready=True))
    first = client.post("/api/v1/ik", json=IK)  # a worker takes a second or more to spawn
    assert first.status_code == 200 and pool.ran_in_server == 1
    refused = client.post("/api/v1/ik", json={**IK, "method": "cost9"})
    assert refused.status_code == 422  # the body is validated where the work runs
    in_server = pool.ran_in_server
    pool.start(wait=True)
    (worker,) = pool.worker_pids()
    assert worker != os.getpid()
    in_worker = client.post("/api/v1/ik", json=IK)
    assert pool.ran_in_server == in_server  # once a worker is up, the work goes there
    assert _without_solve_time(in_worker.content) == _without_solve_time(first.content)
    assert client.post("/api/v1/ik", json={**IK, "method": "cost9"}).content == refused.content


def _compute_workers() -> set[int]:
    """Process ids of this process's live compute workers (a spawned one shows at once; other
    tests' pools may still have some)."""
    return {p.pid or 0 for p in multiprocessing.active_children() if p.name == "compute-worker"}


def test_deferred_workers_spawn_once_allowed_and_the_server_answers_meanwhile(
    serve: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(compute_module, "WORKERS_AFTER_LIMIT", 1e6)  # only the event counts
    others = _compute_workers()
    pool = ComputePool(workers=1, in_server_until_ready=True)
    allowed = threading.Event()
    pool.defer_workers(allowed)
    client, _ = serve(pool)
    for _ in range(3):
        assert client.post("/api/v1/ik", json=IK).status_code == 200
    assert pool.ran_in_server == 3
    held = pool.spawns_held
    wait_for(lambda: pool.spawns_held >= held + 5, timeout=60, what="the spawner holding")
    assert _compute_workers() - others == set()
    allowed.set()
    pool.start(wait=True)
    assert len(pool.worker_pids()) == 1
    client.post("/api/v1/ik", json=IK).raise_for_status()
    assert pool.ran_in_server == 3  # a worker is up: the work goes there


def test_a_task_that_finds_the_server_busy_spawns_deferred_workers_at_once(
    serve: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(compute_module, "WORKERS_AFTER_LIMIT", 1e6)  # never by the clock
    pool = ComputePool(workers=2, in_server_until_ready=True)  # two tasks dispatched at once
    pool.defer_workers(threading.Event())  # never set
    client, _ = serve(pool)
    with ThreadPoolExecutor(2) as clients:  # one runs in the server, the other must wait
        answers = [
            clients.submit(client.post, "/api/v1/ik/trajectory", json=_trajectory(10_000))
            for _ in range(2)
        ]
        # The waiting one may still run here if the first ends before the worker is warm.
        wait_for(lambda: len(pool.worker_pids()) >= 1, timeout=120, what="a worker for it")
        assert [a.result().status_code for a in answers] == [200, 200]
