"""The index page at / and /api/v1, and the API docs served without a CDN."""

from __future__ import annotations

import re
from typing import Any

import pytest
from fastapi.testclient import TestClient

pytestmark = pytest.mark.processes


def test_index_pages_link_the_studio_docs_and_drawing_page(api_app: Any) -> None:
    client = TestClient(api_app)
    api_app.state.studio_url = "/studio/"
    for path in ("/", "/api/v1"):
        page = client.get(path)
        assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
        for link in ('href="/studio/"', 'href="/docs"', 'href="/draw"'):
            assert link in page.text
    del api_app.state.studio_url
    assert "no live studio" in client.get("/").text


def test_docs_load_their_assets_from_this_server(api_app: Any) -> None:
    client = TestClient(api_app)
    for path in ("/docs", "/redoc"):
        page = client.get(path)
        assert page.status_code == 200
        sources = re.findall(r'(?:src|href)="([^"]+)"', page.text)
        assert sources and all(s.startswith("/") for s in sources), sources
        for source in sources:
            assert client.get(source).status_code == 200, source
    assert "openapi" in client.get("/openapi.json").json()
