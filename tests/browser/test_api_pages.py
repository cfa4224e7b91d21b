"""The API's pages in a real browser with no internet: the index links work, /docs renders.

Every request outside 127.0.0.1 is refused (and recorded), as on an offline robot PC. Saves
the screenshot ``docs/api_docs.png``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.http import create_api
from app.http.local_server import serve_in_thread
from core import Robot

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def api_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    app = create_api(robot=Robot(), db_path=tmp_path_factory.mktemp("pages") / "jobs.db")
    with serve_in_thread(app, lifespan=False) as url:
        yield url.rstrip("/")


@pytest.fixture
def offline_page(chromium: Any) -> Iterator[tuple[Any, list[str]]]:
    page = chromium.new_page(viewport={"width": 1200, "height": 800})
    outside: list[str] = []

    def route(request_route: Any) -> None:
        url = request_route.request.url
        if url.startswith("http://127.0.0.1"):
            request_route.continue_()
        else:
            outside.append(url)
            request_route.abort()

    page.route("**/*", route)
    yield page, outside
    page.close()


def test_docs_render_offline(
    api_url: str, offline_page: tuple[Any, list[str]], screenshots: Path
) -> None:
    page, outside = offline_page
    page.goto(f"{api_url}/docs")
    page.locator(".swagger-ui .info .title").get_by_text("Origami Studio API").wait_for(
        timeout=30_000
    )
    page.get_by_text("/api/v1/studio/target").first.wait_for(timeout=10_000)
    assert outside == []
    page.screenshot(path=str(screenshots / "api_docs.png"))


def test_the_index_links_to_the_docs(api_url: str, offline_page: tuple[Any, list[str]]) -> None:
    page, outside = offline_page
    for path in ("/", "/api/v1"):
        page.goto(f"{api_url}{path}")
        page.get_by_role("heading", name="Origami Studio").wait_for(timeout=10_000)
    page.get_by_role("link", name="/docs").click()
    page.locator(".swagger-ui .info .title").wait_for(timeout=30_000)
    assert outside == []
