"""``python -m app serve --api-token``: one port, one secret, and the token in no log line.

Starts the real server as an operator would, logs in as a browser does (form POST, cookie),
uses the bearer header as a raw client does, opens the studio's websocket through the one
port, and reads everything the server printed. A token too short is refused at start; a
loopback address other than 127.0.0.1 answers at the address it prints.
"""

from __future__ import annotations

import asyncio
import subprocess
import sys
from pathlib import Path

import httpx
import pytest
import viser
import websockets
from origami_testing import HTTP_TIMEOUT, http, served_url, serving
from websockets.asyncio.client import connect

from app.serve import TOKEN_ENV
from app.serve import main as serve_main

pytestmark = pytest.mark.processes

TOKEN = "operator-token-7d1f"


async def _one_studio_message(uri: str, headers: dict[str, str]) -> bytes | str:
    protocol = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
    async with connect(uri, subprotocols=protocol, additional_headers=headers, max_size=None) as ws:
        return await asyncio.wait_for(ws.recv(), 60.0)


def test_one_port_one_token_and_the_token_in_no_log(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "app", "serve", "--api-token", TOKEN, "--port", "0"]
    with serving([*command, "--db", str(tmp_path / "jobs.db")], tmp_path) as (_, out, err):
        base = served_url(out)
        port = int(base.rsplit(":", 1)[1])
        assert http.get(f"{base}/studio/").status_code == 401
        assert http.get(f"{base}/api/v1/robot").status_code == 401
        bearer = {"authorization": f"Bearer {TOKEN}"}
        assert http.get(f"{base}/api/v1/robot", headers=bearer).status_code == 200
        with httpx.Client(timeout=HTTP_TIMEOUT, base_url=base) as browser:
            assert browser.post("/login", data={"token": TOKEN[:-1]}).status_code == 401
            login = browser.post("/login", data={"token": TOKEN, "next": "/studio/"})
            assert login.status_code == 303 and TOKEN not in login.headers["location"]
            assert browser.get("/studio/").status_code == 200
            assert browser.get("/draw").status_code == 200
            name = f"origami_session_{port}"
            cookie = {"cookie": f"{name}={browser.cookies[name]}"}
        ws = f"ws://127.0.0.1:{port}/studio"
        assert asyncio.run(_one_studio_message(ws, {**cookie, "origin": base}))
    printed = out.read_text() + err.read_text()
    assert TOKEN not in printed and TOKEN[:-1] not in printed
    urls = [line for line in out.read_text().splitlines() if "http://" in line]
    assert urls and all(f"127.0.0.1:{port}/" in line for line in urls), urls
    assert f"Origami Studio: {base}/studio/" in printed


def test_the_token_file_keeps_the_token_out_of_ps(tmp_path: Path) -> None:
    token_file = tmp_path / "token"
    token_file.write_text(TOKEN + "\n")  # as `echo TOKEN > FILE` writes it
    command = [sys.executable, "-m", "app", "serve", "--api-token-file", str(token_file)]
    command += ["--port", "0", "--db", str(tmp_path / "jobs.db")]
    with serving(command, tmp_path) as (server, out, err):
        base = served_url(out)
        processes = subprocess.run(
            ["ps", "-eo", "pid,args"], capture_output=True, text=True, check=True
        ).stdout
        assert str(server.pid) in processes and TOKEN not in processes
        assert http.get(f"{base}/api/v1/robot").status_code == 401
        bearer = {"authorization": f"Bearer {TOKEN}"}  # the newline is not part of the token
        assert http.get(f"{base}/api/v1/robot", headers=bearer).status_code == 200
        login = http.post(f"{base}/login", json={"token": TOKEN})
        assert login.status_code == 200
    assert TOKEN not in out.read_text() + err.read_text()


@pytest.mark.parametrize(
    ("content", "message"),
    [(None, "cannot read it"), ("", "the file is empty"), ("\n", "the file is empty")],
)
def test_an_unreadable_or_empty_token_file_is_an_error_naming_the_option(
    tmp_path: Path, content: str | None, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    token_file = tmp_path / "token"
    if content is not None:
        token_file.write_text(content)
    assert serve_main(["--api-token-file", str(token_file)]) == 2
    assert f"--api-token-file {token_file}: {message}" in capsys.readouterr().err


@pytest.mark.parametrize("source", ["--api-token", "--api-token-file", TOKEN_ENV])
def test_a_short_token_is_refused_at_start_naming_where_it_came_from(
    tmp_path: Path,
    source: str,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    short = "s3cret-7"
    argv = ["--db", str(tmp_path / "jobs.db")]
    if source == "--api-token":
        argv += ["--api-token", short]
    elif source == "--api-token-file":
        (tmp_path / "token").write_text(short + "\n")
        argv += ["--api-token-file", str(tmp_path / "token")]
        source = f"--api-token-file {tmp_path / 'token'}"
    else:
        monkeypatch.setenv(TOKEN_ENV, short)
    assert serve_main(argv) == 2
    err = capsys.readouterr().err
    assert f"error: {source}: the API token must have at least 16 characters, got 8" in err
    assert short not in err


def test_another_loopback_address_answers_at_the_address_it_prints(tmp_path: Path) -> None:
    command = [sys.executable, "-m", "app", "serve", "--host", "127.0.0.2", "--port", "0"]
    with serving([*command, "--db", str(tmp_path / "jobs.db")], tmp_path) as (_, out, _err):
        printed = out.read_text()
        api = next(line for line in printed.splitlines() if line.startswith("REST API:"))
        url = api.split()[2]
        port = int(url.removesuffix("/api/v1").rsplit(":", 1)[1])
        assert port > 0 and url == f"http://127.0.0.2:{port}/api/v1"
        assert http.get(url + "/robot").status_code == 200
        studio = printed.split("Origami Studio: ", 1)[1].split()[0]
        assert http.get(studio).status_code == 200
        rebound = http.get(url + "/robot", headers={"host": f"evil.example:{port}"})
        assert rebound.status_code == 403  # DNS rebinding: still a foreign name
        elsewhere = http.get(url + "/robot", headers={"host": f"127.0.0.1:{port}"})
        assert elsewhere.status_code == 403  # not the address this server is bound to
