"""Shared set-up of the browser tests: headless Debian Chromium (SwiftShader WebGL) driven by
Playwright."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-dev-shm-usage",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
]
"""Flags that render WebGL through SwiftShader with no GPU and no network (CONTRIBUTING.md,
"Browser tests"); --disable-gpu would break WebGL."""


@pytest.fixture(scope="module")
def chromium() -> Iterator[Any]:
    """One headless Chromium per test file."""
    if not CHROMIUM.exists():
        pytest.skip(f"needs {CHROMIUM}")
    playwright_sync = pytest.importorskip("playwright.sync_api")
    with playwright_sync.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        yield browser
        browser.close()


SCREENSHOTS_DIR_ENV = "ORIGAMI_SCREENSHOTS_DIR"
"""Set by ``make screenshots`` to the guide's ``docs/``: the tests then refresh its pictures."""


@pytest.fixture
def screenshots(tmp_path: Path) -> Path:
    """The folder a test saves its screenshots in: the test's own ``tmp_path``, or the folder
    named by ``ORIGAMI_SCREENSHOTS_DIR`` (``make screenshots`` names ``docs/``)."""
    folder = os.environ.get(SCREENSHOTS_DIR_ENV)
    if not folder:
        return tmp_path
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    return path


DEFAULT_VIEWPORT = {"width": 1300, "height": 800}


@pytest.fixture(scope="module")
def page(request: pytest.FixtureRequest, chromium: Any) -> Iterator[Any]:
    """One page of the test file's ``studio`` fixture (which each file defines: its scene,
    device and start-up differ), the GUI loaded and viser's WebGL notice closed.

    The viewport is the file's ``VIEWPORT`` if it sets one.
    """
    from origami_testing import dismiss_webgl_notice

    studio = request.getfixturevalue("studio")
    viewport = getattr(request.module, "VIEWPORT", DEFAULT_VIEWPORT)
    page = chromium.new_page(viewport=viewport)
    page.goto(studio.url)
    page.get_by_role("button", name="Snap target to tip").wait_for(timeout=60_000)
    dismiss_webgl_notice(page, timeout=10_000)
    yield page
    page.close()
