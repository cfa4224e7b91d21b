"""The front door with raw HTTP clients: a token guards every route, the login cookie, Origin,
Host and content-type checks, and credentials checked before any body is read.

A real uvicorn server on a free port of 127.0.0.1 (the API with a recording studio).
"""

from __future__ import annotations

import socket
from collections.abc import Callable, Iterator

import httpx
import pytest

from app.http import create_api
from app.http.front_door import loopback_hosts
from app.http.local_server import serve_in_thread
from core import Robot

from .conftest import RecordingStudio

TOKEN = "s3cret-token-for-tests"
BEARER = {"authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def studio() -> RecordingStudio:
    return RecordingStudio()


@pytest.fixture(scope="module")
def url(
    tmp_path_factory: pytest.TempPathFactory,
    free_port: Callable[[], int],
    studio: RecordingStudio,
) -> Iterator[str]:
    app = create_api(
        robot=Robot(),
        studio=studio,
        db_path=tmp_path_factory.mktemp("door") / "jobs.db",
        api_token=TOKEN,
        trusted_hosts=loopback_hosts(port := free_port()),
        body_timeout=120.0,  # a server waiting for a body would outlast the client's timeout
    )
    with serve_in_thread(app, port=port, lifespan=False) as base:
        yield base.rstrip("/")


@pytest.mark.parametrize(
    "path", ["/", "/draw", "/docs", "/openapi.json", "/studio/", "/api/v1/robot", "/api/v1"]
)
def test_without_credentials_nothing_answers(url: str, path: str) -> None:
    r = httpx.get(url + path)
    assert r.status_code == 401, path
    assert "log in at /login" in r.json()["detail"]


def test_a_wrong_bearer_token_is_refused(url: str) -> None:
    r = httpx.get(url + "/api/v1/robot", headers={"authorization": "Bearer wrong"})
    assert r.status_code == 401 and "wrong API token" in r.json()["detail"]


def test_an_html_request_without_credentials_gets_the_login_form(url: str) -> None:
    r = httpx.get(url + "/draw?size=2", headers={"accept": "text/html"})
    assert r.status_code == 401
    assert 'action="/login"' in r.text and 'value="/draw?size=2"' in r.text
    assert TOKEN not in r.text


def test_the_bearer_token_opens_everything(url: str) -> None:
    for path in ("/", "/draw", "/docs", "/api/v1/robot"):
        assert httpx.get(url + path, headers=BEARER).status_code == 200, path
    assert httpx.get(url + "/studio/", headers=BEARER).status_code == 503  # no live studio here


def test_the_login_form_sets_a_strict_http_only_cookie_without_the_token(url: str) -> None:
    with httpx.Client(base_url=url) as client:
        wrong = client.post("/login", data={"token": "nope", "next": "/draw"})
        assert wrong.status_code == 401 and "Wrong token" in wrong.text
        assert "set-cookie" not in wrong.headers
        r = client.post("/login", data={"token": TOKEN, "next": "/draw"})
        assert r.status_code == 303 and r.headers["location"] == "/draw"
        cookie = r.headers["set-cookie"]
        assert "httponly" in cookie.lower() and "samesite=strict" in cookie.lower()
        assert TOKEN not in cookie
        assert client.get("/draw").status_code == 200  # the cookie alone
        own = {"origin": url}
        stop = client.post("/api/v1/studio/stop", headers=own)
        assert stop.status_code == 200, stop.text
        assert client.post("/logout", headers=own).status_code == 303
        assert client.get("/draw").status_code == 401


def test_login_takes_json_and_never_redirects_off_this_server(url: str) -> None:
    r = httpx.post(url + "/login", json={"token": TOKEN})
    assert r.status_code == 200 and "origami_session" in r.headers["set-cookie"]
    assert httpx.post(url + "/login", json={"token": "x"}).status_code == 401
    away = httpx.post(url + "/login", data={"token": TOKEN, "next": "//evil.example/"})
    assert away.headers["location"] == "/"


@pytest.mark.parametrize("content_type", ["text/plain", "application/json"])
def test_a_post_from_another_origin_is_refused_even_with_the_token(
    url: str, studio: RecordingStudio, content_type: str, free_port: Callable[[], int]
) -> None:
    stops = studio.stops
    other = f"http://127.0.0.1:{free_port()}"
    r = httpx.post(
        url + "/api/v1/studio/stop",
        content=b"{}",
        headers={**BEARER, "origin": other, "content-type": content_type},
    )
    assert r.status_code == 403 and "cross-origin" in r.json()["detail"]
    assert studio.stops == stops


def test_a_body_that_is_not_json_is_415_naming_the_header(
    url: str, studio: RecordingStudio
) -> None:
    stops = studio.stops
    r = httpx.post(
        url + "/api/v1/studio/stop",
        content=b"stop",
        headers={**BEARER, "content-type": "text/plain"},
    )
    assert r.status_code == 415 and "Content-Type: application/json" in r.json()["detail"]
    assert studio.stops == stops
    svg = httpx.post(
        url + "/api/v1/paths/svg",
        content=b"<svg/>",
        headers={**BEARER, "content-type": "text/plain"},
    )
    assert svg.status_code == 415 and "image/svg+xml" in svg.json()["detail"]
    bare = httpx.post(url + "/api/v1/studio/stop", headers=BEARER)  # no body: curl -X POST
    assert bare.status_code == 200 and studio.stops == stops + 1


def test_a_host_that_is_not_this_machine_is_refused(url: str) -> None:
    r = httpx.get(url + "/api/v1/robot", headers={**BEARER, "host": "evil.example"})
    assert r.status_code == 403 and "unknown Host" in r.json()["detail"]


def test_an_unauthenticated_big_body_is_refused_before_it_is_sent(url: str) -> None:
    host, port = url.removeprefix("http://").split(":")
    size = 7 * 1024 * 1024
    head = (
        f"POST /api/v1/ik HTTP/1.1\r\nHost: {host}:{port}\r\n"
        f"Content-Type: application/json\r\nContent-Length: {size}\r\n\r\n"
    ).encode()
    with socket.create_connection((host, int(port)), timeout=60) as conn:
        conn.sendall(head + b"[" * 65536)  # headers and the first 64 KiB only
        reply = conn.recv(4096)
    assert reply.startswith(b"HTTP/1.1 401"), reply[:200]


@pytest.fixture(scope="module")
def open_url(
    tmp_path_factory: pytest.TempPathFactory,
    free_port: Callable[[], int],
    studio: RecordingStudio,
) -> Iterator[str]:
    """The loopback default: no token, the Origin and Host checks still on."""
    app = create_api(
        robot=Robot(),
        studio=studio,
        db_path=tmp_path_factory.mktemp("open") / "jobs.db",
        trusted_hosts=loopback_hosts(port := free_port()),
    )
    with serve_in_thread(app, port=port, lifespan=False) as base:
        yield base.rstrip("/")


def test_without_a_token_other_origins_are_still_refused(
    open_url: str, studio: RecordingStudio, free_port: Callable[[], int]
) -> None:
    stops = studio.stops
    other = {"origin": f"http://127.0.0.1:{free_port()}"}
    assert httpx.post(open_url + "/api/v1/studio/stop", headers=other).status_code == 403
    assert studio.stops == stops
    own = {"origin": open_url.replace("127.0.0.1", "localhost")}
    assert httpx.post(open_url + "/api/v1/studio/stop", headers=own).status_code == 403
    assert httpx.post(open_url + "/api/v1/studio/stop", headers={"origin": open_url}).is_success
    assert httpx.post(open_url + "/api/v1/studio/stop").is_success  # curl: no Origin
    assert studio.stops == stops + 2
    rebound = httpx.get(open_url + "/api/v1/robot", headers={"host": f"evil.example:{1}"})
    assert rebound.status_code == 403  # DNS rebinding: a foreign name for this port
