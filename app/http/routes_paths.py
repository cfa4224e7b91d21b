"""LED paths over REST: text, SVG and freehand drawings -> strokes; strokes -> a timed plan.

Mounted by the API under ``/api/v1``: ``POST /paths/text``, ``POST /paths/svg``,
``GET /drawings/canvas``, ``POST /drawings``, ``POST /paths/plan``, and ``POST /paths/fit-arcs``
(a 3D centreline from the arm's base -> arcs for ``POST /grow``). ``build_pages_router`` serves
the drawing page ``GET /draw`` (``static/draw.html``).

Strokes are ``[[[x, y, z], ...], ...]`` in the robot base frame (m), on the drawing plane
(default: :func:`core.paths.drawing_plane.default_drawing_plane`, settable per request with
``plane``).

Freehand mapping (``POST /drawings``): a canvas point ``[x, y]`` is given as fractions of the
canvas, x from the left edge (0) to the right edge (1), y from the top edge (0) to the bottom
edge (1). The canvas is mapped onto the largest reachable rectangle of the plane that has the
canvas's aspect ratio (``aspect`` = width / height in pixels; ``GET /drawings/canvas`` tells the
page which aspect fits the plane best), less a 5% margin: ``u = u0 + x (u1 - u0)``,
``v = v1 - y (v1 - v0)``, point = ``origin + u * right + v * up``.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import anyio.to_thread
import numpy as np
from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, PlainTextResponse, Response

from app.grow import run_fit_arcs
from app.http.context import ApiContext
from app.http.errors import invalid, invalid_input
from app.paths import MAX_SVG_BYTES, plan_to_csv, plan_to_dict, svg_strokes, text_strokes
from app.resources import STATIC_DIR
from app.schemas import (
    DrawingRequest,
    FitArcsRequest,
    FitArcsResponse,
    LedPlanRequest,
    PlaneIn,
    StrokesResponse,
    TextRequest,
)
from core import Robot
from core.errors import InvalidInput
from core.paths import (
    DrawingPlane,
    ReachableRegion,
    default_drawing_plane,
    plan_led_path,
    self_crossings,
)

CANVAS_MARGIN = 0.05
"""Share of the canvas rectangle left free on each side."""


def _plane(
    body_plane: PlaneIn | None, robot: Robot, *, default: DrawingPlane | None = None
) -> DrawingPlane:
    if body_plane is None:
        return default if default is not None else default_drawing_plane(robot)
    try:
        return DrawingPlane(
            origin=np.array(body_plane.origin),
            normal=np.array(body_plane.normal),
            up=np.array(body_plane.up),
        )
    except InvalidInput as exc:
        invalid_input(exc, under=("body", "plane"))


def _region(plane: DrawingPlane, robot: Robot) -> ReachableRegion:
    from app.paths.regions import stored_reachable_region  # scipy's sparse solver: ~0.2 s

    region = stored_reachable_region(robot, plane)
    if not region.reachable.any():
        invalid(("body", "plane"), "no point of this plane is reachable with the LED facing it")
    return region


def _strokes_response(strokes: tuple[np.ndarray, ...], region: ReachableRegion) -> dict:
    out = []
    for i, s in enumerate(strokes):
        out.extend([i, int(j)] for j in np.flatnonzero(~region.contains(s)))
    plane = region.plane
    return {
        "strokes": [s.tolist() for s in strokes],
        "plane": {
            "origin": plane.origin.tolist(),
            "normal": plane.normal.tolist(),
            "up": plane.up.tolist(),
        },
        "out_of_reach": out,
        "fits": not out,
    }


def canvas_rectangle(
    region: ReachableRegion, aspect: float | None
) -> tuple[float, float, float, float]:
    """(u0, u1, v0, v1) (m) the canvas maps onto: the best rectangle, shrunk to ``aspect``."""
    u0, u1, v0, v1 = region.best_rectangle(aspect=aspect)
    W, H = (u1 - u0) * (1 - 2 * CANVAS_MARGIN), (v1 - v0) * (1 - 2 * CANVAS_MARGIN)
    if aspect is not None and H > 0:
        if aspect < W / H:
            W = H * aspect
        else:
            H = W / aspect
    cu, cv = (u0 + u1) / 2, (v0 + v1) / 2
    return cu - W / 2, cu + W / 2, cv - H / 2, cv + H / 2


def _map_drawing(
    body: DrawingRequest, robot: Robot
) -> tuple[dict[str, Any], tuple[np.ndarray, ...]]:
    """The response of ``POST /drawings`` and its strokes (base frame, m)."""
    for i, stroke in enumerate(body.strokes):
        crossings = [] if body.allow_self_crossing else self_crossings(np.array(stroke))
        if crossings:
            a, b = crossings[0]
            invalid(
                ("body", "strokes", i),
                f"stroke crosses itself (segments {a} and {b}); split it into separate strokes "
                "or set allow_self_crossing",
            )
    plane = _plane(body.plane, robot)
    region = _region(plane, robot)
    u0, u1, v0, v1 = canvas_rectangle(region, body.aspect)
    strokes = tuple(
        plane.from_plane(np.column_stack([u0 + s[:, 0] * (u1 - u0), v1 - s[:, 1] * (v1 - v0)]))
        for s in (np.asarray(st, dtype=float) for st in body.strokes)
    )
    return _strokes_response(strokes, region), strokes


def _text_strokes(body: TextRequest, plane: DrawingPlane, robot: Robot) -> dict[str, Any]:
    """The response of ``POST /paths/text`` (runs in a compute worker)."""
    region = _region(plane, robot)
    try:
        strokes = text_strokes(body.text, region, height=body.height, font=body.font)
    except InvalidInput as exc:
        invalid_input(exc, known=("text", "font", "height"), default="text")
    return _strokes_response(strokes, region)


def _svg_strokes(data: bytes, height: float | None, robot: Robot) -> dict[str, Any]:
    """The response of ``POST /paths/svg`` (runs in a compute worker)."""
    region = _region(default_drawing_plane(robot), robot)
    try:
        strokes = svg_strokes(data, region, height=height)
    except InvalidInput as exc:
        invalid_input(exc, known=("svg",), default="svg")
    return _strokes_response(strokes, region)


def _led_plan(
    body: LedPlanRequest,
    plane: DrawingPlane,
    initial: np.ndarray | None,
    format: str,
    robot: Robot,
) -> Any:
    """The plan of ``POST /paths/plan``: a JSON dict, or CSV text (runs in a compute worker)."""
    try:
        plan = plan_led_path(
            robot,
            [np.asarray(s, dtype=float) for s in body.strokes],
            tip_speed=body.tip_speed,
            travel_speed=body.travel_speed,
            plane=plane,
            spacing=body.spacing,
            initial=initial,
            mode=body.mode,
        )
    except InvalidInput as exc:
        invalid_input(exc, known=("strokes",), default="strokes")
    return plan_to_csv(plan) if format == "csv" else plan_to_dict(plan)


def build_router(context: ApiContext) -> APIRouter:
    """The LED-path routes: text, SVG and drawings to strokes; strokes to a plan."""
    router = APIRouter(tags=["paths"])
    robot = context.robot
    default_plane = default_drawing_plane(robot)  # built once: requests run on the event loop

    @router.post("/paths/text", response_model=StrokesResponse, summary="Text to strokes")
    async def post_text(body: TextRequest) -> Response:
        """Single-stroke Hershey glyphs for ``text``, centred on the drawing plane."""
        plane = _plane(body.plane, robot, default=default_plane)
        return await context.compute.run_json(StrokesResponse, _text_strokes, body, plane, robot)

    @router.post("/paths/svg", response_model=StrokesResponse, summary="SVG to strokes")
    async def post_svg(
        request: Request,
        height: Annotated[float | None, Query(gt=0.0, le=1.0, description="Height (m).")] = None,
    ) -> Response:
        """Upload an SVG document as the raw request body (``Content-Type: image/svg+xml``); its
        paths, lines, polylines and shapes become strokes fitted onto the drawing plane."""
        data = await request.body()
        if len(data) > MAX_SVG_BYTES:
            invalid(("body", "svg"), f"at most {MAX_SVG_BYTES} bytes, got {len(data)}")

        return await context.compute.run_json(StrokesResponse, _svg_strokes, data, height, robot)

    @router.get("/drawings/canvas", summary="Canvas size that fits the drawing plane")
    def get_canvas() -> dict[str, Any]:
        """The aspect (width / height) and size (m) of the plane region a canvas maps onto."""
        region = _region(default_plane, robot)
        u0, u1, v0, v1 = canvas_rectangle(region, None)
        return {
            "aspect": (u1 - u0) / (v1 - v0) if v1 > v0 else 1.0,
            "width": u1 - u0,
            "height": v1 - v0,
        }

    @router.post("/drawings", response_model=StrokesResponse, summary="Freehand drawing")
    async def post_drawing(body: DrawingRequest) -> dict[str, Any]:
        """Freehand strokes from the drawing page, mapped onto the drawing plane."""
        result, strokes = await context.compute.run(_map_drawing, body, robot)
        context.latest_drawing = result
        if context.on_drawing is not None:  # the studio, in this process
            await anyio.to_thread.run_sync(context.on_drawing, strokes)
        return result

    @router.post(
        "/paths/plan",
        summary="Plan the LED trajectory of strokes",
        responses={
            200: {
                "content": {
                    "application/json": {},
                    "text/csv": {"schema": {"type": "string"}},
                },
                "description": "The plan as JSON, or as CSV of timed tendon and LED commands.",
            }
        },
    )
    async def post_plan(
        body: LedPlanRequest,
        format: Annotated[Literal["json", "csv"], Query(description="json or csv")] = "json",
    ) -> Any:
        """Timed tendon trajectory (K, N, 3) with the LED state per sample; out-of-reach samples
        are listed in ``out_of_reach`` (and ``reachable`` is false) before anything moves."""
        plane = _plane(body.plane, robot, default=default_plane)
        initial = None
        if body.initial_tendons is not None:
            try:
                initial = robot.check_tendons(body.initial_tendons, name="initial_tendons")
            except InvalidInput as exc:
                invalid_input(exc)

        plan = await context.compute.run(_led_plan, body, plane, initial, format, robot)
        if format == "csv":
            return PlainTextResponse(plan, media_type="text/csv")
        return plan

    @router.post(
        "/paths/fit-arcs", response_model=FitArcsResponse, summary="Fit a centreline with arcs"
    )
    def post_fit_arcs(body: FitArcsRequest) -> dict[str, Any]:
        """Fit a polyline from the arm's base (robot base frame, m) with a G1 chain of arcs
        starting along the arm's axis. ``arcs`` feed ``POST /grow``'s ``path`` unchanged;
        ``within_limits`` and ``reasons`` tell whether the modules can bend and reach that far
        (per arc in ``arc_checks``); ``max_error``/``rms_error`` are point distances (m)."""
        try:
            return run_fit_arcs(robot, body.model_dump())
        except InvalidInput as exc:
            invalid_input(exc, known=("points", "limits", "base_stage"), default="points")

    return router


def build_pages_router(context: ApiContext) -> APIRouter:
    """The pages outside /api/v1: ``GET /draw``, the freehand drawing page."""
    router = APIRouter(tags=["pages"])

    @router.get("/draw", include_in_schema=False)
    def get_draw_page() -> FileResponse:
        """The freehand drawing page."""
        return FileResponse(STATIC_DIR / "draw.html", media_type="text/html")

    return router
