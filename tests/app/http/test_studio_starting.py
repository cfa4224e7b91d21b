"""While the studio is being built, ``/studio/`` answers a page that reloads itself, its
websocket "try again later", and ``/api/v1/studio`` 503 "starting"; then they serve. An
e-stop is executed meanwhile, and holds once the studio is up."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
import viser
import websockets
from origami_testing import http, wait_for
from websockets.asyncio.client import connect

from app.devices.simulator import SimulatorDevice
from app.http import create_api
from app.http.local_server import serve_in_thread
from app.live import StudioController
from core import Robot

pytestmark = pytest.mark.processes


def test_while_the_studio_starts_its_page_socket_and_routes_say_so(
    tmp_path: Path, recording_studio: Any
) -> None:
    app = create_api(robot=Robot(), studio=recording_studio, db_path=tmp_path / "jobs.db")
    app.state.context.studio_starting = True
    with serve_in_thread(app, lifespan=False) as url:
        page = http.get(f"{url}/studio/", headers={"accept": "text/html"})
        assert page.status_code == 503 and page.headers["retry-after"] == "1"
        assert 'http-equiv="refresh"' in page.text and "starting" in page.text
        state = http.get(f"{url}/api/v1/studio/state")
        assert state.status_code == 503 and "starting" in state.json()["detail"]
        assert state.headers["retry-after"] == "1"

        async def socket_close() -> int | None:
            protocol = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
            async with connect(url.replace("http", "ws") + "/studio", subprotocols=protocol) as ws:
                with pytest.raises(websockets.ConnectionClosed):
                    await asyncio.wait_for(ws.recv(), 30)
                return ws.close_code

        assert asyncio.run(socket_close()) == 1013  # "try again later"
        app.state.context.studio_starting = False
        assert http.get(f"{url}/api/v1/studio/state").status_code == 200


def test_a_stop_while_the_studio_starts_is_executed_and_holds_once_it_is_up(
    tmp_path: Path,
) -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))  # as serve makes it at once
    app = create_api(robot=robot, studio=controller, db_path=tmp_path / "jobs.db")
    app.state.context.studio_starting = True
    before = controller.state()["measured_tendons"]
    try:
        with serve_in_thread(app, lifespan=False) as url:
            assert http.get(f"{url}/api/v1/studio/state").status_code == 503
            stop = http.post(f"{url}/api/v1/device/stop")
            assert stop.status_code == 200, stop.text
            assert stop.json()["estopped"] and stop.json()["why"][0]["code"] == "estop"
            assert http.post(f"{url}/api/v1/studio/stop").json()["status"] == "stopped"
            controller.start()  # the studio is up: its control loop runs
            app.state.context.studio_starting = False
            wait_for(lambda: controller.loop.latest is not None, what="a control-loop frame")
            target = {"position": [0.05, 0.0, 0.35], "axis": [0, 0, 1]}
            refused = http.post(f"{url}/api/v1/studio/target", json=target)
            assert refused.status_code == 409 and "E-stop active" in refused.json()["detail"]
            state = http.get(f"{url}/api/v1/studio/state").json()
            assert state["device"]["estopped"] and state["measured_tendons"] == before
    finally:
        controller.close()
