"""The drawing page in headless Chromium: draw with the mouse -> strokes reach the API."""

from __future__ import annotations

import shutil
import socket
import threading
import time
from collections.abc import Iterator

import pytest
import uvicorn
from fastapi import FastAPI

pytestmark = pytest.mark.browser

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"


@pytest.fixture(scope="module")
def server(api_app: FastAPI) -> Iterator[tuple[str, FastAPI]]:
    app = api_app
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    srv = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=srv.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 20
    while not srv.started and time.monotonic() < deadline:
        time.sleep(0.05)
    yield f"http://127.0.0.1:{port}", app
    srv.should_exit = True
    thread.join(timeout=10)


def test_mouse_stroke_is_sent_and_planned(server: tuple[str, FastAPI]) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    if not shutil.which(CHROMIUM):
        pytest.skip("chromium is not installed")
    url, app = server
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, args=["--no-sandbox", "--disable-dev-shm-usage"]
        )
        try:
            page = browser.new_page()
            page.goto(url + "/draw")
            status = page.get_by_role("status")
            page.get_by_role("button", name="Send to studio").click()
            sync_api.expect(status).to_contain_text("the drawing is empty")
            box = page.get_by_test_id("pad").bounding_box()
            assert box is not None
            x0, y0 = box["x"] + 0.3 * box["width"], box["y"] + 0.5 * box["height"]
            page.mouse.move(x0, y0)
            page.mouse.down()
            for i in range(1, 21):
                page.mouse.move(x0 + i * 0.02 * box["width"], y0 - i * 0.01 * box["height"])
            page.mouse.up()
            page.get_by_role("button", name="Plan").click()
            sync_api.expect(status).to_contain_text("Planned (no live studio):", timeout=60_000)
            drawing = app.state.context.latest_drawing
            assert len(drawing["strokes"]) == 1 and len(drawing["strokes"][0]) >= 10
            assert drawing["fits"]
        finally:
            browser.close()
