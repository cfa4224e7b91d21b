"""While the studio is being built, ``/studio/`` answers a page that reloads itself, its
websocket "try again later", and ``/api/v1/studio`` 503 "starting"; then they serve."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import httpx
import pytest
import viser
import websockets
from websockets.asyncio.client import connect

from app.http import create_api
from app.http.local_server import serve_in_thread
from core import Robot


def test_while_the_studio_starts_its_page_socket_and_routes_say_so(
    tmp_path: Path, recording_studio: Any
) -> None:
    app = create_api(robot=Robot(), studio=recording_studio, db_path=tmp_path / "jobs.db")
    app.state.context.studio_starting = True
    with serve_in_thread(app, lifespan=False) as url:
        page = httpx.get(f"{url}/studio/", headers={"accept": "text/html"})
        assert page.status_code == 503 and page.headers["retry-after"] == "1"
        assert 'http-equiv="refresh"' in page.text and "starting" in page.text
        state = httpx.get(f"{url}/api/v1/studio/state")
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
        assert httpx.get(f"{url}/api/v1/studio/state").status_code == 200
