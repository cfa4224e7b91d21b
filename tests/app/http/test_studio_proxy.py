"""The studio through the front door, with raw clients: a real viser studio behind the proxy.

Its page and websocket answer on the public port with the token, and nothing without it or
from another origin; viser's own (internal) port refuses everyone but the proxy.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable, Iterator
from typing import Any

import httpx
import pytest
import viser
import websockets
from origami_testing import RunningStudio, front_door
from websockets.asyncio.client import connect

from app.studio import Studio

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
    free_port: Callable[[], int],
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[str]:
    db = tmp_path_factory.mktemp("proxy") / "jobs.db"
    with front_door(studio, db_path=db, token=TOKEN, port=free_port()) as base:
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
    page = httpx.get(url + "/studio/", headers=BEARER)
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<div id="root">' in page.text
    assert httpx.get(url + "/studio/").status_code == 401
    assert httpx.get(url + "/studio", headers=BEARER, follow_redirects=True).status_code == 200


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
    assert httpx.get(f"http://127.0.0.1:{internal}/").status_code == 403
