"""``python -m app serve`` answers REST while the studio is still being built (``/studio/``
says "starting" meanwhile), then the studio serves; an e-stop sent right after launch is
answered and still holds once the studio is up; a studio that cannot start stops the server
with the reason."""

from __future__ import annotations

import socket
import subprocess
import sys
import threading
from pathlib import Path

import httpx
import pytest
from origami_testing import served_url, serving, wait_for

pytestmark = pytest.mark.processes

IK = {"target": {"position": [0.05, 0.0, 0.40], "axis": [0, 0, 1]}, "method": "dls"}


def _answers(client: httpx.Client, path: str) -> bool:
    try:
        return client.get(path).status_code == 200
    except httpx.TransportError:
        return False


def _serve_command(tmp_path: Path, *extra: str) -> list[str]:
    """``python -m app serve`` on a port of its choosing and a fresh job database, plus
    ``extra``."""
    db = str(tmp_path / "jobs.db")
    return [sys.executable, "-m", "app", "serve", "--port", "0", *extra, "--db", db]


def test_rest_answers_first_and_the_studio_follows(tmp_path: Path) -> None:
    command = _serve_command(tmp_path)
    with serving(command, tmp_path, ready="REST API:") as (_, out, _err):
        with httpx.Client(base_url=served_url(out), timeout=120) as client:
            wait_for(lambda: _answers(client, "/api/v1/robot"), timeout=240, what="the API")
            ik = client.post("/api/v1/ik", json=IK)  # whether or not a worker is up yet
            assert ik.status_code == 200 and ik.json()["status"] == "converged"

            def studio_serves() -> bool:
                page = client.get("/studio/")
                if page.status_code == 503:  # still starting: the page reloads itself
                    assert "starting" in page.text and page.headers["retry-after"] == "1"
                return page.status_code == 200

            wait_for(studio_serves, timeout=240, poll=0.1, what="the studio")
            assert client.get("/api/v1/studio/state").status_code == 200
        printed = out.read_text()
        assert printed.index("REST API:") < printed.index("Origami Studio:"), printed


def test_a_stop_right_after_launch_is_answered_and_holds_once_the_studio_is_up(
    tmp_path: Path,
) -> None:
    command = _serve_command(tmp_path)
    with (
        serving(command, tmp_path, ready="REST API:") as (_, out, _err),
        httpx.Client(base_url=served_url(out), timeout=120) as client,
    ):

        def stopped() -> httpx.Response | None:
            try:
                return client.post("/api/v1/device/stop")
            except httpx.TransportError:  # not accepting yet
                return None

        stop = wait_for(stopped, timeout=240, poll=0.01, what="the API")
        assert stop.status_code == 200, stop.text  # not 503, studio or not
        assert stop.json()["estopped"]
        wait_for(lambda: _answers(client, "/studio/"), timeout=240, what="the studio")
        device = client.get("/api/v1/device").json()
        assert device["estopped"] and "estop" in {why["code"] for why in device["why"]}
        target = {"position": [0.05, 0.0, 0.35], "axis": [0, 0, 1]}
        assert client.post("/api/v1/studio/target", json=target).status_code == 409


def test_a_bridge_that_hangs_up_stops_the_server_with_the_reason(tmp_path: Path) -> None:
    listener = socket.create_server(("127.0.0.1", 0))
    bridge = listener.getsockname()[1]

    def hang_up() -> None:  # the port probe's connection is held, the link's is dropped
        probe, _ = listener.accept()
        link, _ = listener.accept()
        link.close()
        probe.close()

    threading.Thread(target=hang_up, daemon=True).start()
    device = f"serial:socket://127.0.0.1:{bridge}"
    command = _serve_command(tmp_path, "--device", device)
    try:
        done = subprocess.run(command, capture_output=True, text=True, timeout=240)
    finally:
        listener.close()
    assert done.returncode == 1, done.stderr
    assert f"error: --device {device}:" in done.stderr
    assert "Traceback" not in done.stderr and "Origami Studio:" not in done.stdout


def test_a_fresh_server_runs_a_job_at_once_and_documents_every_model(tmp_path: Path) -> None:
    with serving(_serve_command(tmp_path), tmp_path, ready="REST API:") as (_, out, _err):
        base = served_url(out)
        with httpx.Client(base_url=f"{base}/api/v1", timeout=120) as client:
            wait_for(lambda: _answers(client, "/robot"), timeout=240, what="the API")
            job = {"kind": "ik_batch", "params": {"targets": [IK["target"]], "method": "dls"}}
            job_id = client.post("/jobs", json=job).json()["id"]  # before any worker is warm
            ik = client.post("/ik", json=IK).json()
            wait_for(
                lambda: client.get(f"/jobs/{job_id}").json()["status"] == "done",
                timeout=240,
                what="the job",
            )
            (solved,) = client.get(f"/jobs/{job_id}/result").json()["results"]
            assert solved["status"] == ik["status"] == "converged"
            assert solved["tendons"] == ik["tendons"]  # what /ik answers, in the server or not
            document = client.get(f"{base}/openapi.json").json()
            schemas = document["components"]["schemas"]
            assert {"IKRequest", "IKResponse", "IkBatchResult", "JobCreated"} <= set(schemas)
