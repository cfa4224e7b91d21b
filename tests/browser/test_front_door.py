"""One front door, in a real browser (headless Chromium): the studio behind its login page.

One studio on the simulator served as ``python -m app serve --api-token`` serves it (the front
door on one port, viser gated to the proxy). In order: without a session the studio page and
/draw are the login page and the studio's websocket is refused; after logging in with the
token the studio renders through the proxy and a dragged gizmo moves the arm; a page from
another origin (a second HTTP server on another port of 127.0.0.1, to which the browser sends
the same session cookie) can neither open the studio's websocket, nor the internal viser port,
nor POST ``/api/v1/studio/stop`` (JSON or ``text/plain``). Saves ``docs/login.png``.
"""

from __future__ import annotations

import http.server
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from origami_testing import RunningStudio, dismiss_webgl_notice, drag_gizmo, front_door, wait_for

from app.studio.studio import Studio

pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]

TOKEN = "correct-horse-battery-staple"
VIEWPORT = {"width": 1300, "height": 800}


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(start=True) as studio:
        yield studio


@pytest.fixture(scope="module")
def internal_port(studio: Studio) -> int:
    return studio.port  # read before the gate: the port viser itself listens on


@pytest.fixture(scope="module")
def door(
    studio: Studio,
    internal_port: int,
    tmp_path_factory: pytest.TempPathFactory,
) -> Iterator[str]:
    db = tmp_path_factory.mktemp("door") / "jobs.db"
    with front_door(studio, db_path=db, token=TOKEN) as url:
        yield url


@pytest.fixture(scope="module")
def context(chromium: Any) -> Iterator[Any]:
    """One browser profile for the module: the operator's session cookie stays in it."""
    context = chromium.new_context(viewport=VIEWPORT)
    yield context
    context.close()


def _other_origin(door: str, internal_port: int) -> Any:
    """A second HTTP server on another (free) port whose page attacks the studio; returns it."""
    ws_door = door.replace("http://", "ws://")
    page = f"""<!doctype html><html><body><script>
window.results = {{}};
function tryOpen(name, url) {{
  return new Promise((done) => {{
    const ws = new WebSocket(url, ["viser-v1.1.1"]);
    ws.onopen = () => {{ window.results[name] = "open"; ws.close(); done(); }};
    ws.onerror = () => {{ window.results[name] = "refused"; done(); }};
  }});
}}
async function post(name, type, body) {{
  try {{
    const r = await fetch("{door}/api/v1/studio/stop", {{
      method: "POST", mode: "no-cors", credentials: "include",
      headers: {{"Content-Type": type}}, body: body }});
    window.results[name] = "sent " + r.type;
  }} catch (e) {{ window.results[name] = "failed"; }}
}}
Promise.all([
  tryOpen("door", "{ws_door}/studio/"),
  tryOpen("internal", "ws://127.0.0.1:{internal_port}/"),
  post("text", "text/plain", "stop"),
  post("json", "application/json", "{{}}"),
]).then(() => {{ window.results.done = true; }});
</script></body></html>""".encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:
            self.send_response(200)
            self.send_header("Content-Type", "text/html")
            self.send_header("Content-Length", str(len(page)))
            self.end_headers()
            self.wfile.write(page)

        def log_message(self, format: str, *args: Any) -> None:
            pass

    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def test_without_a_session_the_studio_and_draw_are_the_login_page(door: str, context: Any) -> None:
    page = context.new_page()
    for path in ("/studio/", "/draw", "/"):
        response = page.goto(door + path)
        assert response is not None and response.status == 401, path
        page.get_by_label("API token").wait_for(timeout=10_000)
    opened = page.evaluate(
        """(url) => new Promise((done) => {
            const ws = new WebSocket(url, ["viser-v1.1.1"]);
            ws.onopen = () => done("open");
            ws.onerror = () => done("refused");
        })""",
        door.replace("http://", "ws://") + "/studio/",
    )
    assert opened == "refused"
    page.close()


def test_after_logging_in_the_studio_renders_and_moves(
    door: str, context: Any, studio: Studio, screenshots: Path
) -> None:
    page = context.new_page()
    page.goto(door + "/studio/")
    page.get_by_label("API token").fill("wrong")
    page.get_by_role("button", name="Log in").click()
    page.get_by_text("Wrong token").wait_for(timeout=10_000)
    page.get_by_label("API token").fill(TOKEN)
    page.screenshot(path=str(screenshots / "login.png"))
    page.get_by_role("button", name="Log in").click()
    page.get_by_role("button", name="Snap target to tip").wait_for(timeout=60_000)
    assert page.url.startswith(door + "/studio/")  # back where the login began
    assert TOKEN not in page.url
    dismiss_webgl_notice(page)
    wait_for(lambda: len(studio.server.get_clients()) >= 1, timeout=30.0)
    before = np.asarray(studio.controller.state()["measured_tendons"])
    drag_gizmo(page, studio, arrow=0, moves=12, pixels=6.0)
    wait_for(
        lambda: (
            np.abs(np.asarray(studio.controller.state()["measured_tendons"]) - before).max() > 1e-3
        ),
        timeout=30.0,
    )
    cookies = {c["name"]: c for c in context.cookies()}
    session = cookies[f"origami_session_{door.rsplit(':', 1)[1]}"]
    assert session["httpOnly"] and session["sameSite"] == "Strict"
    assert TOKEN not in session["value"]
    page.close()


def test_a_page_from_another_origin_cannot_drive_the_arm(
    door: str, context: Any, studio: Studio, internal_port: int
) -> None:
    name = f"origami_session_{door.rsplit(':', 1)[1]}"
    assert name in {c["name"] for c in context.cookies()}  # logged in already
    server = _other_origin(door, internal_port)
    try:
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{server.server_address[1]}/")
        page.wait_for_function("window.results && window.results.done", timeout=30_000)
        results = page.evaluate("window.results")
        page.close()
    finally:
        server.shutdown()
        server.server_close()
    assert results["door"] == "refused"
    assert results["internal"] == "refused"
    assert not studio.controller.state()["device"]["estopped"], results
