"""``python -m app serve --api-token``: one port, one secret, and the token in no log line.

Starts the real server as an operator would, logs in as a browser does (form POST, cookie),
uses the bearer header as a raw client does, opens the studio's websocket through the one
port, and reads everything the server printed.
"""

from __future__ import annotations

import asyncio
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import httpx
import viser
import websockets
from websockets.asyncio.client import connect

TOKEN = "operator-token-7d1f"


async def _one_studio_message(uri: str, headers: dict[str, str]) -> bytes | str:
    protocol = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
    async with connect(uri, subprotocols=protocol, additional_headers=headers, max_size=None) as ws:
        return await asyncio.wait_for(ws.recv(), 60.0)


def test_one_port_one_token_and_the_token_in_no_log(
    tmp_path: Path, free_port: Callable[[], int]
) -> None:
    port = free_port()
    out, err = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    command = [sys.executable, "-m", "app", "serve", "--api-token", TOKEN, "--port", str(port)]
    with out.open("w") as stdout, err.open("w") as stderr:
        server = subprocess.Popen(
            [*command, "--db", str(tmp_path / "jobs.db")], stdout=stdout, stderr=stderr
        )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 240
        while "Origami Studio:" not in out.read_text():
            assert server.poll() is None, err.read_text()
            assert time.monotonic() < deadline, "the server did not start"
            time.sleep(0.2)
        assert httpx.get(f"{base}/studio/").status_code == 401
        assert httpx.get(f"{base}/api/v1/robot").status_code == 401
        bearer = {"authorization": f"Bearer {TOKEN}"}
        assert httpx.get(f"{base}/api/v1/robot", headers=bearer).status_code == 200
        with httpx.Client(base_url=base) as browser:
            assert browser.post("/login", data={"token": TOKEN[:-1]}).status_code == 401
            login = browser.post("/login", data={"token": TOKEN, "next": "/studio/"})
            assert login.status_code == 303 and TOKEN not in login.headers["location"]
            assert browser.get("/studio/").status_code == 200
            assert browser.get("/draw").status_code == 200
            cookie = {"cookie": f"origami_session={browser.cookies['origami_session']}"}
        ws = f"ws://127.0.0.1:{port}/studio"
        assert asyncio.run(_one_studio_message(ws, {**cookie, "origin": base}))
    finally:
        server.send_signal(signal.SIGINT)
        try:
            server.wait(timeout=120)
        except subprocess.TimeoutExpired:
            server.kill()
    printed = out.read_text() + err.read_text()
    assert TOKEN not in printed and TOKEN[:-1] not in printed
    urls = [line for line in out.read_text().splitlines() if "http://" in line]
    assert urls and all(f"127.0.0.1:{port}/" in line for line in urls), urls
    assert f"Origami Studio: {base}/studio/" in printed
