"""Wrong API tokens from one client address, against a real uvicorn server: after a few the
address must wait (429, ``Retry-After``, growing), whatever it sends meanwhile, right token or
wrong, gets the same answer; a successful login starts the count afresh."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import httpx
import pytest

from app.http import create_api
from app.http.front_door import loopback_hosts
from app.http.local_server import serve_in_thread
from app.http.token_attempts import TokenAttempts
from core import Robot

from .conftest import RecordingStudio

TOKEN = "s3cret-token-for-tests"
FREE = 3


@pytest.fixture
def url(tmp_path_factory: pytest.TempPathFactory, free_port: Callable[[], int]) -> Iterator[str]:
    app = create_api(
        robot=Robot(),
        studio=RecordingStudio(),
        db_path=tmp_path_factory.mktemp("attempts") / "jobs.db",
        api_token=TOKEN,
        trusted_hosts=loopback_hosts(port := free_port()),
        # A first wait of 3 s: long enough that a loaded machine does not outlast it mid-test.
        token_attempts=TokenAttempts(free_failures=FREE, first_delay=3.0, max_delay=24.0),
    )
    with serve_in_thread(app, port=port, lifespan=False) as base:
        yield base.rstrip("/")


def login(url: str, token: str) -> httpx.Response:
    return httpx.post(url + "/login", json={"token": token})


def wait_out(response: httpx.Response) -> None:
    time.sleep(int(response.headers["retry-after"]) + 0.2)


def test_after_a_few_wrong_tokens_the_address_must_wait_longer_each_time(url: str) -> None:
    for _ in range(FREE):
        assert login(url, "wrong").status_code == 401
    first = login(url, "wrong")
    assert first.status_code == 429, first.text
    assert int(first.headers["retry-after"]) >= 1
    assert "try again in" in first.json()["detail"]
    wait_out(first)
    assert login(url, "still wrong").status_code == 401  # one more try, then a longer wait
    second = login(url, "wrong")
    assert second.status_code == 429
    assert int(second.headers["retry-after"]) > int(first.headers["retry-after"])


def test_while_waiting_the_right_token_gets_the_same_answer_as_a_wrong_one(url: str) -> None:
    wrong = [login(url, "wrong") for _ in range(FREE + 1)][-1]
    right = login(url, TOKEN)
    close = login(url, TOKEN[:-1] + "X")  # one character off
    for r in (right, close):
        assert (r.status_code, r.json()) == (wrong.status_code, wrong.json())
        assert "set-cookie" not in r.headers
    bearer = httpx.get(url + "/api/v1/robot", headers={"authorization": f"Bearer {TOKEN}"})
    assert bearer.status_code == 429 and "retry-after" in bearer.headers
    form = httpx.post(url + "/login", data={"token": TOKEN}, headers={"accept": "text/html"})
    assert form.status_code == 429 and "try again in" in form.text.lower()
    assert TOKEN not in form.text


def test_wrong_bearer_tokens_count_too(url: str) -> None:
    for _ in range(FREE):
        r = httpx.get(url + "/api/v1/robot", headers={"authorization": "Bearer wrong"})
        assert r.status_code == 401
    assert login(url, TOKEN).status_code == 429


def test_a_successful_login_starts_the_count_afresh(url: str) -> None:
    for _ in range(FREE - 1):
        assert login(url, "wrong").status_code == 401
    ok = login(url, TOKEN)
    assert ok.status_code == 200 and "set-cookie" in ok.headers
    for _ in range(FREE):  # a full set of free tries again
        assert login(url, "wrong").status_code == 401
    locked = login(url, "wrong")
    assert locked.status_code == 429
    wait_out(locked)
    assert login(url, TOKEN).status_code == 200
    assert login(url, "wrong").status_code == 401


def test_requests_without_a_token_never_count(url: str) -> None:
    for _ in range(3 * FREE):
        assert httpx.get(url + "/api/v1/robot").status_code == 401
    assert login(url, TOKEN).status_code == 200


def test_a_stale_session_cookie_is_deleted_so_it_counts_once(url: str) -> None:
    with httpx.Client(base_url=url) as client:
        client.cookies.set("origami_session", "from-an-old-token", domain="127.0.0.1", path="/")
        r = client.get("/api/v1/robot")
        assert r.status_code == 401
        assert "origami_session=" in r.headers["set-cookie"]
        assert "max-age=0" in r.headers["set-cookie"].lower()
        for _ in range(2 * FREE):  # the browser dropped it: plain unauthenticated requests
            assert client.get("/api/v1/robot").status_code == 401
        assert client.post("/login", json={"token": TOKEN}).status_code == 200
