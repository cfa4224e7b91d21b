"""Wrong API tokens from one client address, against a real uvicorn server: after a few the
address must wait (429, ``Retry-After``, growing), whatever token it sends meanwhile, right or
wrong, gets the same answer; a successful login starts the count afresh. The lockout never
holds back an e-stop with the right token, nor a browser already logged in, and session
cookies, random and unguessable, never count."""

from __future__ import annotations

from collections.abc import Iterator

import httpx
import pytest
from origami_testing import HTTP_TIMEOUT, SteppedClock, http

from app.http import create_api
from app.http.front_door import loopback_hosts
from app.http.local_server import loopback_socket, serve_in_thread
from app.http.token_attempts import TokenAttempts
from core import Robot

from .conftest import RecordingStudio

pytestmark = pytest.mark.processes

TOKEN = "s3cret-token-for-tests"
FREE = 3


@pytest.fixture
def studio() -> RecordingStudio:
    return RecordingStudio()


@pytest.fixture
def clock() -> SteppedClock:
    """The lockout's clock: it stands still unless a test moves it, however loaded the machine."""
    return SteppedClock(now=1000.0)


@pytest.fixture
def url(
    tmp_path_factory: pytest.TempPathFactory,
    studio: RecordingStudio,
    clock: SteppedClock,
) -> Iterator[str]:
    app = create_api(
        robot=Robot(),
        studio=studio,
        db_path=tmp_path_factory.mktemp("attempts") / "jobs.db",
        api_token=TOKEN,
        trusted_hosts=loopback_hosts((sock := loopback_socket()).getsockname()[1]),
        token_attempts=TokenAttempts(
            free_failures=FREE, first_delay=3.0, max_delay=24.0, clock=clock
        ),
    )
    with serve_in_thread(app, sock=sock, lifespan=False) as base:
        yield base.rstrip("/")


def login(url: str, token: str) -> httpx.Response:
    return http.post(url + "/login", json={"token": token})


def wait_out(response: httpx.Response, clock: SteppedClock) -> None:
    """Let the time the answer asks for pass."""
    clock.now += int(response.headers["retry-after"]) + 0.2


def test_after_a_few_wrong_tokens_the_address_must_wait_longer_each_time(
    url: str, clock: SteppedClock
) -> None:
    for _ in range(FREE):
        assert login(url, "wrong").status_code == 401
    first = login(url, "wrong")
    assert first.status_code == 429, first.text
    assert int(first.headers["retry-after"]) >= 1
    assert "try again in" in first.json()["detail"]
    wait_out(first, clock)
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
    bearer = http.get(url + "/api/v1/robot", headers={"authorization": f"Bearer {TOKEN}"})
    assert bearer.status_code == 429 and "retry-after" in bearer.headers
    form = http.post(url + "/login", data={"token": TOKEN}, headers={"accept": "text/html"})
    assert form.status_code == 429 and "try again in" in form.text.lower()
    assert TOKEN not in form.text


def test_wrong_bearer_tokens_count_too(url: str) -> None:
    for _ in range(FREE):
        r = http.get(url + "/api/v1/robot", headers={"authorization": "Bearer wrong"})
        assert r.status_code == 401
    assert login(url, TOKEN).status_code == 429


def test_a_successful_login_starts_the_count_afresh(url: str, clock: SteppedClock) -> None:
    for _ in range(FREE - 1):
        assert login(url, "wrong").status_code == 401
    ok = login(url, TOKEN)
    assert ok.status_code == 200 and "set-cookie" in ok.headers
    for _ in range(FREE):  # a full set of free tries again
        assert login(url, "wrong").status_code == 401
    locked = login(url, "wrong")
    assert locked.status_code == 429
    wait_out(locked, clock)
    assert login(url, TOKEN).status_code == 200
    assert login(url, "wrong").status_code == 401


def test_requests_without_a_token_never_count(url: str) -> None:
    for _ in range(3 * FREE):
        assert http.get(url + "/api/v1/robot").status_code == 401
    assert login(url, TOKEN).status_code == 200


def test_a_stale_session_cookie_is_deleted_and_never_counts(url: str) -> None:
    name = f"origami_session_{url.rsplit(':', 1)[1]}"
    with httpx.Client(timeout=HTTP_TIMEOUT, base_url=url) as client:
        for _ in range(3 * FREE):  # what a page on another port of this host can plant
            client.cookies.set(name, "planted-by-another-page", domain="127.0.0.1", path="/")
            r = client.get("/api/v1/robot")
            assert r.status_code == 401
            assert f"{name}=" in r.headers["set-cookie"]
            assert "max-age=0" in r.headers["set-cookie"].lower()
        assert client.post("/login", json={"token": TOKEN}).status_code == 200


def lock_out(url: str) -> None:
    """Someone else on this address sends wrong tokens until it must wait."""
    for _ in range(FREE):
        assert login(url, "wrong").status_code == 401
    assert login(url, "wrong").status_code == 429


def test_during_a_lockout_the_right_token_still_stops_the_arm(
    url: str, studio: RecordingStudio
) -> None:
    lock_out(url)
    bearer = {"authorization": f"Bearer {TOKEN}"}
    assert http.get(url + "/api/v1/robot", headers=bearer).status_code == 429
    device = http.post(url + "/api/v1/device/stop", headers=bearer)
    assert device.status_code == 200 and device.json()["estopped"]
    assert http.post(url + "/api/v1/studio/stop", headers=bearer).status_code == 200
    assert studio.stops == 2
    wrong = http.post(url + "/api/v1/device/stop", headers={"authorization": "Bearer wrong"})
    assert wrong.status_code == 401 and studio.stops == 2  # a stop still needs the token
    assert http.post(url + "/api/v1/device/stop").status_code == 401
    reset = http.post(url + "/api/v1/device/reset", headers=bearer)
    assert reset.status_code == 429  # only the stop goes past the wait


def test_during_a_lockout_a_logged_in_browser_keeps_working(
    url: str, studio: RecordingStudio
) -> None:
    with httpx.Client(timeout=HTTP_TIMEOUT, base_url=url, headers={"origin": url}) as browser:
        assert browser.post("/login", data={"token": TOKEN}).status_code == 303
        lock_out(url)
        assert browser.get("/api/v1/robot").status_code == 200
        assert browser.post("/api/v1/device/stop").status_code == 200
        assert browser.post("/api/v1/device/reset").status_code == 200
    assert studio.stops == 0  # stopped, then reset
