"""The front door with raw HTTP clients: a token guards every route, the login cookie (a new
random session each login, gone after logout or a restart), Origin, Host and content-type
checks, and credentials checked before any body is read.

A real uvicorn server on a free port of 127.0.0.1 (the API with a recording studio).
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from contextlib import AbstractContextManager
from pathlib import Path
from typing import Any

import httpx
import pytest
from origami_testing import HTTP_TIMEOUT, http

from app.http import create_api
from app.http.front_door import loopback_hosts
from app.http.local_server import loopback_socket, serve_in_thread
from app.http.sessions import Sessions
from core import Robot
from core.errors import InvalidInput

from .conftest import RecordingStudio

pytestmark = pytest.mark.processes

TOKEN = "s3cret-token-for-tests"
BEARER = {"authorization": f"Bearer {TOKEN}"}


@pytest.fixture(scope="module")
def studio() -> RecordingStudio:
    return RecordingStudio()


@pytest.fixture(scope="module")
def url(
    tmp_path_factory: pytest.TempPathFactory,
    studio: RecordingStudio,
) -> Iterator[str]:
    app = create_api(
        robot=Robot(),
        studio=studio,
        db_path=tmp_path_factory.mktemp("door") / "jobs.db",
        api_token=TOKEN,
        trusted_hosts=loopback_hosts((sock := loopback_socket()).getsockname()[1]),
        body_timeout=120.0,  # a server waiting for a body would outlast the client's timeout
    )
    with serve_in_thread(app, sock=sock, lifespan=False) as base:
        yield base.rstrip("/")


@pytest.mark.parametrize(
    "path", ["/", "/draw", "/docs", "/openapi.json", "/studio/", "/api/v1/robot", "/api/v1"]
)
def test_without_credentials_nothing_answers(url: str, path: str) -> None:
    r = http.get(url + path)
    assert r.status_code == 401, path
    assert "log in at /login" in r.json()["detail"]


def test_a_wrong_bearer_token_is_refused(url: str) -> None:
    r = http.get(url + "/api/v1/robot", headers={"authorization": "Bearer wrong"})
    assert r.status_code == 401 and "wrong API token" in r.json()["detail"]


def test_an_html_request_without_credentials_gets_the_login_form(url: str) -> None:
    r = http.get(url + "/draw?size=2", headers={"accept": "text/html"})
    assert r.status_code == 401
    assert 'action="/login"' in r.text and 'value="/draw?size=2"' in r.text
    assert TOKEN not in r.text


def test_the_bearer_token_opens_everything(url: str) -> None:
    for path in ("/", "/draw", "/docs", "/api/v1/robot"):
        assert http.get(url + path, headers=BEARER).status_code == 200, path
    assert http.get(url + "/studio/", headers=BEARER).status_code == 503  # no live studio here


def test_the_login_form_sets_a_strict_http_only_cookie_without_the_token(url: str) -> None:
    with httpx.Client(timeout=HTTP_TIMEOUT, base_url=url) as client:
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


def _session_of(response: httpx.Response, port: str) -> str:
    """The session id a login response sets (its cookie is named after the port)."""
    name, _, rest = response.headers["set-cookie"].partition("=")
    assert name == f"origami_session_{port}"
    return rest.split(";", 1)[0]


def _replayed(url: str, session: str, port: str) -> httpx.Response:
    """A stop sent with ``session`` as curl would replay a copied cookie (with an Origin)."""
    cookie = {"cookie": f"origami_session_{port}={session}", "origin": url}
    return http.post(url + "/api/v1/studio/stop", headers=cookie)


def test_every_login_is_a_new_session_that_logout_ends(url: str, studio: RecordingStudio) -> None:
    port = url.rsplit(":", 1)[1]
    first = http.post(url + "/login", json={"token": TOKEN})
    second = http.post(url + "/login", json={"token": TOKEN})
    session, other = _session_of(first, port), _session_of(second, port)
    assert session != other and TOKEN not in session
    assert "max-age=43200" in first.headers["set-cookie"].lower()  # 12 h
    stops = studio.stops
    assert _replayed(url, session, port).status_code == 200
    cookie = {"cookie": f"origami_session_{port}={session}", "origin": url}
    assert http.post(url + "/logout", headers=cookie).status_code == 303
    after = _replayed(url, session, port)
    assert after.status_code == 401 and studio.stops == stops + 1
    assert _replayed(url, other, port).status_code == 200  # another login's session lives on


def test_a_cookie_authenticated_change_must_say_origin(url: str, studio: RecordingStudio) -> None:
    port = url.rsplit(":", 1)[1]
    session = _session_of(http.post(url + "/login", json={"token": TOKEN}), port)
    cookie = {"cookie": f"origami_session_{port}={session}"}
    stops = studio.stops
    bare = http.post(url + "/api/v1/studio/stop", headers=cookie)
    assert bare.status_code == 403 and "must say Origin" in bare.json()["detail"]
    assert studio.stops == stops
    assert http.get(url + "/api/v1/robot", headers=cookie).status_code == 200  # reading is fine
    own = http.post(url + "/api/v1/studio/stop", headers={**cookie, "origin": url})
    assert own.status_code == 200
    assert http.post(url + "/api/v1/studio/stop", headers=BEARER).status_code == 200
    assert studio.stops == stops + 2


def test_a_session_expires(tmp_path: Path) -> None:
    now = [0.0]
    app = create_api(
        robot=Robot(),
        db_path=tmp_path / "jobs.db",
        api_token=TOKEN,
        sessions=Sessions(max_age=60.0, clock=lambda: now[0]),
    )
    with (
        serve_in_thread(app, lifespan=False) as base,
        httpx.Client(timeout=HTTP_TIMEOUT, base_url=base) as browser,
    ):
        assert browser.post("/login", json={"token": TOKEN}).status_code == 200
        assert browser.get("/api/v1/robot").status_code == 200
        now[0] = 61.0
        assert browser.get("/api/v1/robot").status_code == 401


def test_a_session_ends_with_the_server(tmp_path: Path) -> None:
    first = loopback_socket()
    port = first.getsockname()[1]

    def server(sock: socket.socket) -> AbstractContextManager[str]:
        app = create_api(robot=Robot(), db_path=tmp_path / "jobs.db", api_token=TOKEN)
        return serve_in_thread(app, sock=sock, lifespan=False)

    with server(first) as base:
        session = _session_of(http.post(base + "/login", json={"token": TOKEN}), str(port))
        cookie = {"cookie": f"origami_session_{port}={session}"}
        assert http.get(base + "/api/v1/robot", headers=cookie).status_code == 200
    with server(loopback_socket(port)) as base:  # restarted: same token, same port
        assert http.get(base + "/api/v1/robot", headers=cookie).status_code == 401
        assert http.get(base + "/api/v1/robot", headers=BEARER).status_code == 200


def test_a_short_token_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InvalidInput) as refused:
        create_api(robot=Robot(), db_path=tmp_path / "jobs.db", api_token="s3cret")
    assert refused.value.field == "api_token" and "at least 16 characters" in str(refused.value)


def test_login_takes_json_and_never_redirects_off_this_server(url: str) -> None:
    r = http.post(url + "/login", json={"token": TOKEN})
    assert r.status_code == 200 and "origami_session" in r.headers["set-cookie"]
    assert http.post(url + "/login", json={"token": "x"}).status_code == 401
    away = http.post(url + "/login", data={"token": TOKEN, "next": "//evil.example/"})
    assert away.headers["location"] == "/"


@pytest.mark.parametrize("content_type", ["text/plain", "application/json"])
def test_a_post_from_another_origin_is_refused_even_with_the_token(
    url: str, studio: RecordingStudio, content_type: str
) -> None:
    stops = studio.stops
    other = f"http://127.0.0.1:{int(url.rsplit(':', 1)[1]) + 1}"  # another port: another origin
    r = http.post(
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
    r = http.post(
        url + "/api/v1/studio/stop",
        content=b"stop",
        headers={**BEARER, "content-type": "text/plain"},
    )
    assert r.status_code == 415 and "Content-Type: application/json" in r.json()["detail"]
    assert r.json()["message"] == r.json()["detail"]  # the shape of every early answer
    assert studio.stops == stops
    svg = http.post(
        url + "/api/v1/paths/svg",
        content=b"<svg/>",
        headers={**BEARER, "content-type": "text/plain"},
    )
    assert svg.status_code == 415 and "image/svg+xml" in svg.json()["detail"]
    bare = http.post(url + "/api/v1/studio/stop", headers=BEARER)  # no body: curl -X POST
    assert bare.status_code == 200 and studio.stops == stops + 1


@pytest.mark.parametrize(
    ("body", "status", "says"),
    [
        ({"content": b"token", "headers": {"content-type": "text/plain"}}, 415, "as a form"),
        ({"content": b"x" * 5000, "headers": {"content-type": "application/json"}}, 413, "large"),
        ({"json": {"token": "not it"}}, 401, "wrong API token"),
    ],
)
def test_a_refused_login_answers_with_a_message(
    url: str, body: dict[str, Any], status: int, says: str
) -> None:
    r = http.post(url + "/login", **body)
    assert r.status_code == status
    assert says in r.json()["message"]
    assert r.json()["message"] == r.json()["detail"]  # the shape of every early answer


def test_a_host_that_is_not_this_machine_is_refused(url: str) -> None:
    r = http.get(url + "/api/v1/robot", headers={**BEARER, "host": "evil.example"})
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
    studio: RecordingStudio,
) -> Iterator[str]:
    """The loopback default: no token, the Origin and Host checks still on."""
    app = create_api(
        robot=Robot(),
        studio=studio,
        db_path=tmp_path_factory.mktemp("open") / "jobs.db",
        trusted_hosts=loopback_hosts((sock := loopback_socket()).getsockname()[1]),
    )
    with serve_in_thread(app, sock=sock, lifespan=False) as base:
        yield base.rstrip("/")


def test_without_a_token_other_origins_are_still_refused(
    open_url: str, studio: RecordingStudio
) -> None:
    stops = studio.stops
    other = {"origin": f"http://127.0.0.1:{int(open_url.rsplit(':', 1)[1]) + 1}"}
    assert http.post(open_url + "/api/v1/studio/stop", headers=other).status_code == 403
    assert studio.stops == stops
    own = {"origin": open_url.replace("127.0.0.1", "localhost")}
    assert http.post(open_url + "/api/v1/studio/stop", headers=own).status_code == 403
    assert http.post(open_url + "/api/v1/studio/stop", headers={"origin": open_url}).is_success
    assert http.post(open_url + "/api/v1/studio/stop").is_success  # curl: no Origin
    assert studio.stops == stops + 2
    rebound = http.get(open_url + "/api/v1/robot", headers={"host": f"evil.example:{1}"})
    assert rebound.status_code == 403  # DNS rebinding: a foreign name for this port
