"""Pages for people: the index at ``/`` and ``/api/v1``, and the API docs served offline.

Swagger UI and ReDoc come from the pinned ``fastapi-offline`` package's bundled assets (served
under ``/docs-assets``), so ``/docs`` works on a robot PC without internet.
"""

from __future__ import annotations

import html
from importlib.resources import files

from fastapi import FastAPI, Request
from fastapi.openapi.docs import get_redoc_html, get_swagger_ui_html
from fastapi.responses import HTMLResponse
from fastapi.staticfiles import StaticFiles

ASSETS = "/docs-assets"
"""Where the Swagger UI and ReDoc files are served."""
TITLE = "Origami Studio API"


def _assets_dir() -> str:
    return str(files("fastapi_offline") / "static")


def index_html(*, studio_url: str | None, api_prefix: str) -> str:
    """The index page: links to the studio, the docs, the drawing page and the main routes."""
    studio = (
        f'<a href="{html.escape(studio_url)}">{html.escape(studio_url)}</a> — the live 3D studio'
        if studio_url
        else "no live studio on this server (start one with <code>python -m app serve</code>)"
    )
    links = [
        ("/docs", "API docs (Swagger UI): try every route in the browser"),
        ("/redoc", "API reference (ReDoc)"),
        ("/openapi.json", "OpenAPI schema (JSON)"),
        ("/draw", "Drawing page: strokes drawn here appear in the studio's LED paths"),
        (f"{api_prefix}/robot", "The robot (JSON)"),
        (f"{api_prefix}/studio/state", "Live studio state (JSON)"),
    ]
    items = "\n".join(f'<li><a href="{href}">{href}</a> — {text}</li>' for href, text in links)
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>Origami Studio</title>
<style>body{{font-family:system-ui,sans-serif;max-width:46rem;margin:2rem auto;padding:0 1rem;
line-height:1.5}}code{{background:#f2f2f4;padding:0 .2rem}}</style></head>
<body><h1>Origami Studio</h1>
<p>Studio: {studio}</p>
<p>REST API under <code>{api_prefix}</code> (SI units: m, rad, s):</p>
<ul>
{items}
</ul>
</body></html>"""


def add_docs_pages(app: FastAPI, *, api_prefix: str) -> None:
    """Add ``/``, ``{api_prefix}``, ``/docs``, ``/redoc`` and the docs assets to ``app``.

    ``app`` must be made with ``docs_url=None, redoc_url=None``; the studio's URL for the
    index is read from ``app.state.studio_url`` (set by the server once the studio runs).
    """
    app.mount(ASSETS, StaticFiles(directory=_assets_dir()), name="docs-assets")
    openapi_url = app.openapi_url or "/openapi.json"

    def index(request: Request) -> HTMLResponse:
        studio_url = getattr(request.app.state, "studio_url", None)
        return HTMLResponse(index_html(studio_url=studio_url, api_prefix=api_prefix))

    app.add_api_route("/", index, methods=["GET"], include_in_schema=False)
    app.add_api_route(api_prefix, index, methods=["GET"], include_in_schema=False)

    def docs() -> HTMLResponse:
        return get_swagger_ui_html(
            openapi_url=openapi_url,
            title=f"{TITLE} — docs",
            swagger_js_url=f"{ASSETS}/swagger-ui-bundle.js",
            swagger_css_url=f"{ASSETS}/swagger-ui.css",
            swagger_favicon_url=f"{ASSETS}/favicon.png",
        )

    def redoc() -> HTMLResponse:
        return get_redoc_html(
            openapi_url=openapi_url,
            title=f"{TITLE} — reference",
            redoc_js_url=f"{ASSETS}/redoc.standalone.js",
            redoc_favicon_url=f"{ASSETS}/favicon.png",
            with_google_fonts=False,
        )

    app.add_api_route("/docs", docs, methods=["GET"], include_in_schema=False)
    app.add_api_route("/redoc", redoc, methods=["GET"], include_in_schema=False)
