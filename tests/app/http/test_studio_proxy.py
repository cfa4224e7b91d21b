"""The studio through the front door, with raw clients: a real viser studio behind the proxy.

Its page and websocket answer on the public port with the token, and nothing without it or
from another origin; viser's own (internal) port refuses everyone but the proxy. A browser
connection that floods the studio with messages, or sends what viser's client never sends, is
closed with a code and a reason, logged once.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Iterator
from typing import Any

import msgspec
import pytest
import viser
import websockets
from origami_testing import RunningStudio, front_door, http
from websockets.asyncio.client import connect

from app.studio.studio import Studio

pytestmark = pytest.mark.processes

TOKEN = "another-s3cret-for-the-proxy"
BEARER = {"authorization": f"Bearer {TOKEN}"}
PROTOCOL = [websockets.Subprotocol(f"viser-v{viser.__version__}")]


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


@pytest.fixture(scope="module")
def internal(studio: Studio) -> int:
    return studio.port


@pytest.fixture(scope="module")
def url(
    studio: Studio,
    internal: int,
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[str]:
    db = tmp_path_factory.mktemp("proxy") / "jobs.db"
    with front_door(studio, db_path=db, token=TOKEN) as base:
        yield base


def _ws(url: str) -> str:
    return url.replace("http://", "ws://") + "/studio"


async def _first_messages(uri: str, count: int, **options: Any) -> list[bytes | str]:
    async with connect(uri, subprotocols=PROTOCOL, max_size=None, **options) as ws:
        assert ws.subprotocol == PROTOCOL[0]
        return [await asyncio.wait_for(ws.recv(), 30.0) for _ in range(count)]


async def _refused(uri: str, **options: Any) -> int:
    """The HTTP status a websocket handshake to ``uri`` was refused with."""
    with pytest.raises(websockets.InvalidStatus) as refused:
        async with connect(uri, subprotocols=PROTOCOL, **options):
            pass
    return refused.value.response.status_code


def test_the_page_is_served_with_the_token_only(url: str) -> None:
    page = http.get(url + "/studio/", headers=BEARER)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<div id="root">' in page.text
    assert http.get(url + "/studio/").status_code == 401
    assert http.get(url + "/studio", headers=BEARER, follow_redirects=True).status_code == 200


def test_the_websocket_relays_the_scene_with_the_token(url: str) -> None:
    messages = asyncio.run(_first_messages(_ws(url), 1, additional_headers=BEARER))
    assert all(isinstance(m, bytes) and m for m in messages)  # binary frames, as viser sends


def test_the_websocket_needs_the_token_and_this_origin(url: str) -> None:
    assert asyncio.run(_refused(_ws(url))) == 403
    wrong = {"authorization": "Bearer nope"}
    assert asyncio.run(_refused(_ws(url), additional_headers=wrong)) == 403
    evil = asyncio.run(_refused(_ws(url), additional_headers=BEARER, origin="http://evil.example"))
    assert evil == 403
    own = asyncio.run(_first_messages(_ws(url), 1, additional_headers=BEARER, origin=url))
    assert own


def test_the_internal_viser_port_refuses_direct_clients(url: str, internal: int) -> None:
    assert asyncio.run(_refused(f"ws://127.0.0.1:{internal}/")) == 403
    assert asyncio.run(_refused(f"ws://127.0.0.1:{internal}/", additional_headers=BEARER)) == 403
    assert http.get(f"http://127.0.0.1:{internal}/").status_code == 403


CAMERA = msgspec.msgpack.encode(
    {
        "type": "ViewerCameraMessage",
        "wxyz": [1.0, 0.0, 0.0, 0.0],
        "position": [0.5, 0.5, 0.5],
        "fov": 1.0,
        "near": 0.01,
        "far": 100.0,
        "image_height": 600,
        "image_width": 800,
        "look_at": [0.0, 0.0, 0.3],
        "up_direction": [0.0, 0.0, 1.0],
    }
)
"""A message viser's client sends whenever its camera moves."""


async def _close_after_sending(uri: str, frame: bytes | str, *, most: int) -> tuple[int, str]:
    """Send ``frame`` up to ``most`` times as fast as possible; the close code and reason."""
    # No cap on the messages queued unread: a client that stops reading would never see the
    # server's close frame behind the scene the studio streams to it.
    options = {"additional_headers": BEARER, "max_size": None, "max_queue": None}
    async with connect(uri, subprotocols=PROTOCOL, **options) as ws:
        with contextlib.suppress(websockets.ConnectionClosed):
            for _ in range(most):
                await ws.send(frame)
                await asyncio.sleep(0)  # read between sends, as a browser's event loop does
        await asyncio.wait_for(ws.wait_closed(), 30.0)
        assert ws.close_code is not None
        return ws.close_code, ws.close_reason or ""


def _proxy_lines(caplog: pytest.LogCaptureFixture) -> list[str]:
    return [r.getMessage() for r in caplog.records if r.name == "app.http.studio_proxy"]


def test_a_flood_of_messages_closes_the_connection_with_a_reason_logged_once(
    url: str, caplog: pytest.LogCaptureFixture
) -> None:
    with caplog.at_level(logging.INFO):
        code, reason = asyncio.run(_close_after_sending(_ws(url), CAMERA, most=100_000))
    assert code == 1008 and reason.startswith("too many messages"), (code, reason)
    (line,) = _proxy_lines(caplog)
    assert "too many messages" in line and "127.0.0.1" in line
    assert not [r for r in caplog.records if r.exc_info], caplog.text
    again = asyncio.run(_first_messages(_ws(url), 1, additional_headers=BEARER))
    assert again  # one connection's flood closes that connection only


@pytest.mark.parametrize("frame", ["not msgpack", b"\x00garbage"])
def test_a_frame_viser_never_sends_closes_the_connection_without_a_traceback(
    url: str, caplog: pytest.LogCaptureFixture, frame: bytes | str
) -> None:
    with caplog.at_level(logging.INFO):
        code, reason = asyncio.run(_close_after_sending(_ws(url), frame, most=50))
    assert code == 1003 and reason.startswith("not a studio message"), (code, reason)
    assert len(_proxy_lines(caplog)) == 1
    assert not [r for r in caplog.records if r.exc_info], caplog.text
