"""Slow and many clients against the real uvicorn server: headers that never finish close the
connection, a body that arrives too slowly answers 408 (one log line), and others are served
meanwhile; beyond the connection budget the longest idle connections make room, beyond it in
requests others wait (503) while an e-stop is still served."""

from __future__ import annotations

import logging
import socket
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from origami_testing import http, wait_for

from app.http import create_api
from app.http.local_server import serve_in_thread
from app.http.server_limits import MAX_HEADER_BYTES
from core import Robot

from .conftest import RecordingStudio

pytestmark = pytest.mark.processes

BUDGET = 16


def _connect(url: str) -> socket.socket:
    host, port = url.removeprefix("http://").split(":")
    sock = socket.create_connection((host, int(port)), timeout=30)
    return sock


def _read_all(sock: socket.socket) -> bytes:
    data = b""
    while chunk := sock.recv(65536):
        data += chunk
    return data


def test_slow_headers_are_cut_off_and_others_are_served(tmp_path: Path) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "jobs.db")
    with serve_in_thread(app, lifespan=False, header_timeout=1.0) as url:
        slow = _connect(url)
        slow.sendall(b"GET /api/v1/robot HTTP/1.1\r\nHost: x\r\n")  # never finished
        assert http.get(f"{url}/api/v1/robot").status_code == 200
        started = time.monotonic()
        while time.monotonic() - started < 5:  # a header line now and then does not help
            try:
                slow.sendall(b"X-Slow: 1\r\n")
            except OSError:
                break
            time.sleep(0.3)
        assert _read_all(slow) == b""  # closed without an answer
        slow.close()


@pytest.fixture
def server_log(caplog: pytest.LogCaptureFixture) -> Iterator[pytest.LogCaptureFixture]:
    """Every record the server logs, uvicorn's own (which do not reach the root logger)
    included."""
    uvicorn_log = logging.getLogger("uvicorn.error")
    uvicorn_log.addHandler(caplog.handler)
    try:
        with caplog.at_level(logging.INFO):
            yield caplog
    finally:
        uvicorn_log.removeHandler(caplog.handler)


def _slow_body(path: str) -> bytes:
    return (
        f"POST {path} HTTP/1.1\r\nHost: x\r\ncontent-type: application/json\r\n"
        'content-length: 1000\r\n\r\n{"target":'
    ).encode()


def test_a_slow_body_answers_408_and_logs_one_line(
    tmp_path: Path, server_log: pytest.LogCaptureFixture
) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "jobs.db", body_timeout=1.0)
    with serve_in_thread(app, lifespan=False) as url:
        for path in ("/api/v1/ik", "/api/v1/paths/text"):  # read raw, and by FastAPI
            slow = _connect(url)
            slow.sendall(_slow_body(path))
            reply = _read_all(slow).decode()
            slow.close()
            assert reply.startswith("HTTP/1.1 408"), reply
            assert "request body too slow" in reply
        assert http.get(f"{url}/api/v1/robot").status_code == 200
    assert not [r for r in server_log.records if r.exc_info], server_log.text
    lines = [r.getMessage() for r in server_log.records if "408" in r.getMessage()]
    assert len(lines) == 2 and "did not arrive within 1 s" in lines[0], lines
    assert "POST /api/v1/ik from 127.0.0.1" in lines[0]


def test_idle_connections_beyond_the_budget_make_room_oldest_first(tmp_path: Path) -> None:
    studio = RecordingStudio()
    app = create_api(robot=Robot(), studio=studio, db_path=tmp_path / "jobs.db")
    with serve_in_thread(app, lifespan=False, max_connections=BUDGET) as url:
        idle = [_connect(url) for _ in range(3 * BUDGET)]  # open, and never a byte sent
        try:
            assert http.post(f"{url}/api/v1/device/stop").status_code == 200
            assert studio.stops == 1
            assert http.get(f"{url}/api/v1/robot").status_code == 200
            assert _read_all(idle[0]) == b""  # closed by the server, without an answer
        finally:
            for sock in idle:
                sock.close()


def test_with_every_request_slot_busy_others_wait_and_a_stop_is_served(tmp_path: Path) -> None:
    studio = RecordingStudio()
    app = create_api(robot=Robot(), studio=studio, db_path=tmp_path / "jobs.db", body_timeout=120.0)
    with serve_in_thread(app, lifespan=False, max_requests=BUDGET) as url:
        busy = [_connect(url) for _ in range(BUDGET)]
        try:
            for sock in busy:
                sock.sendall(_slow_body("/api/v1/ik"))  # each a request waiting for its body

            def refused() -> httpx.Response | None:
                r = http.get(f"{url}/api/v1/robot")
                return r if r.status_code == 503 else None

            shed = wait_for(refused, what="a 503 once every slot is busy")
            assert shed.headers["retry-after"] == "1" and "server busy" in shed.json()["detail"]
            stop = http.post(f"{url}/api/v1/device/stop")
            assert stop.status_code == 200 and stop.json()["estopped"]
            assert http.post(f"{url}/api/v1/studio/stop").status_code == 200
            assert studio.stops == 2
        finally:
            for sock in busy:
                sock.close()
        wait_for(lambda: http.get(f"{url}/api/v1/robot").status_code == 200, what="a free slot")


def test_an_oversized_request_head_answers_400_and_others_are_served(tmp_path: Path) -> None:
    app = create_api(robot=Robot(), db_path=tmp_path / "jobs.db")
    with serve_in_thread(app, lifespan=False) as url:
        big = _connect(url)
        padding = b"".join(
            b"X-Pad-%d: %s\r\n" % (i, b"a" * 1000) for i in range(MAX_HEADER_BYTES // 1000)
        )
        big.sendall(b"GET /api/v1/robot HTTP/1.1\r\nHost: x\r\n" + padding + b"\r\n")
        reply = _read_all(big).decode()
        big.close()
        assert reply.startswith("HTTP/1.1 400"), reply[:200]
        assert "Invalid HTTP request" in reply
        below_the_limit = {f"x-pad-{i}": "a" * 1000 for i in range(8)}
        assert http.get(f"{url}/api/v1/robot", headers=below_the_limit).status_code == 200
