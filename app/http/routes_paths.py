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
edge (1), and mapped onto a rectangle ``area`` = (u0, u1, v0, v1) (m) of the plane:
``u = u0 + x (u1 - u0)``, ``v = v1 - y (v1 - v0)``, point = ``origin + u * right + v * up``
(:mod:`app.paths.drawing_canvas`). ``GET /drawings/canvas`` gives the LED canvas the page
draws on: with a live studio, the studio's (a scene's canvas, e.g. ``led_canvas``'s 0.30 x
0.30 m, else the largest reachable rectangle of its plane less a 5% margin); without one, the
default plane's. A drawing without ``plane`` and ``area`` lands on that canvas (its centred
part of the drawing's ``aspect``); with a ``plane`` but no ``area``, on the largest reachable
rectangle of that plane with the drawing's aspect, less the margin.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

import anyio.to_thread
import numpy as np
from fastapi import APIRouter, Query, Request
from fastapi.responses import FileResponse, PlainTextResponse, Response
from numpy.typing import NDArray

from app.grow import run_fit_arcs
from app.http.context import ApiContext
from app.http.errors import invalid, invalid_input
from app.paths import MAX_SVG_BYTES, plan_to_csv, plan_to_dict, svg_strokes, text_strokes
from app.paths.drawing_canvas import DrawingCanvas, reachable_canvas, reachable_rectangle
from app.resources import STATIC_DIR
from app.schemas.grow import FitArcsRequest, FitArcsResponse
from app.schemas.paths import (
    DrawingCanvasOut,
    DrawingRequest,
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

PLANE_TOLERANCE = 1e-9
"""How far (m, or unit-vector components) a drawing's plane may be from the studio's."""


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


def _plane_from_dict(plane: dict[str, Any]) -> DrawingPlane:
    return DrawingPlane(
        origin=np.array(plane["origin"], dtype=float),
        normal=np.array(plane["normal"], dtype=float),
        up=np.array(plane["up"], dtype=float),
    )


def _same_plane(a: DrawingPlane, b: DrawingPlane) -> bool:
    return bool(np.allclose(a.key(), b.key(), rtol=0.0, atol=PLANE_TOLERANCE))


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


def _studio_drawing(context: ApiContext) -> dict[str, Any] | None:
    """What the live studio's LED Plan uses now (plane, canvas, tip speed), or None."""
    if context.studio is None or context.studio_starting:
        return None
    return context.studio.state().get("led_drawing")


def _canvas(
    drawing: dict[str, Any] | None, default_plane: DrawingPlane, robot: Robot
) -> DrawingCanvas:
    """The LED canvas of ``GET /drawings/canvas``: the studio's scene canvas, else the
    reachable rectangle of the studio's plane (``drawing``), else of ``default_plane``."""
    if drawing is not None and drawing.get("canvas") is not None:
        canvas = drawing["canvas"]
        return DrawingCanvas(
            plane=_plane_from_dict(canvas["plane"]),
            area=tuple(canvas["area"]),
            label=canvas["label"],
            scene=canvas["scene"],
        )
    plane = _plane_from_dict(drawing["plane"]) if drawing is not None else default_plane
    try:
        return reachable_canvas(_region(plane, robot))
    except InvalidInput as exc:  # a single reachable point: no rectangle
        invalid_input(exc, under=("body", "plane"))


def _map_drawing(
    body: DrawingRequest,
    robot: Robot,
    plane: DrawingPlane,
    area: tuple[float, float, float, float] | None,
) -> tuple[dict[str, Any], tuple[NDArray[np.float64], ...]]:
    """The response of ``POST /drawings`` and its strokes (base frame, m): the drawing on
    ``area`` of ``plane`` (None: its largest reachable rectangle for the drawing's aspect)."""
    for i, stroke in enumerate(body.strokes):
        crossings = [] if body.allow_self_crossing else self_crossings(np.array(stroke))
        if crossings:
            a, b = crossings[0]
            invalid(
                ("body", "strokes", i),
                f"stroke crosses itself (segments {a} and {b}); split it into separate strokes "
                "or set allow_self_crossing",
            )
    region = _region(plane, robot)
    if area is None:
        area = reachable_rectangle(region, body.aspect)
    try:
        canvas = DrawingCanvas(plane=plane, area=area, label="")
    except InvalidInput as exc:  # a single reachable point: no rectangle
        invalid_input(exc, under=("body", "plane"))
    strokes = canvas.place(list(body.strokes), aspect=body.aspect)
    response = _strokes_response(strokes, region)
    response["area"] = list(canvas.fitted(body.aspect))
    return response, strokes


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

    @router.get(
        "/drawings/canvas", response_model=DrawingCanvasOut, summary="The LED canvas to draw on"
    )
    def get_canvas() -> dict[str, Any]:
        """The LED canvas a drawing page draws on: with a live studio the studio's (a scene's
        canvas, else the largest reachable rectangle of its drawing plane less a 5% margin),
        without one the default plane's. Its ``plane`` and ``area`` sent back with a drawing
        put the page's edges on the canvas's edges; ``reach`` says which parts of it the LED
        reaches (1 cm squares, rows from the top)."""
        drawing = _studio_drawing(context)
        canvas = _canvas(drawing, default_plane, robot)
        reach = canvas.reach(_region(canvas.plane, robot))
        return {**canvas.to_dict(), "studio": drawing is not None, "reach": reach}

    @router.post("/drawings", response_model=StrokesResponse, summary="Freehand drawing")
    async def post_drawing(body: DrawingRequest) -> dict[str, Any]:
        """Freehand strokes from the drawing page, mapped onto the LED canvas (see the API
        overview); with a live studio they show in its LED paths at once, and a ``plane``
        other than the studio's is refused."""
        drawing = await anyio.to_thread.run_sync(_studio_drawing, context)
        area = None if body.area is None else tuple(body.area)
        if body.plane is not None:
            plane = _plane(body.plane, robot)
            if drawing is not None and not _same_plane(plane, _plane_from_dict(drawing["plane"])):
                canvas = drawing.get("canvas")
                name = canvas["label"] if canvas else "its drawing plane"
                invalid(
                    ("body", "plane"),
                    f"the studio draws on another plane now ({name}): "
                    "GET /api/v1/drawings/canvas gives its plane and area",
                )
        elif drawing is not None:
            plane = _plane_from_dict(drawing["plane"])
            if area is None and drawing.get("canvas") is not None:
                area = tuple(drawing["canvas"]["area"])
        else:
            plane = default_plane
        result, strokes = await context.compute.run(_map_drawing, body, robot, plane, area)
        context.latest_drawing = result
        if context.drawing_desk is not None:  # the studio, in this process
            await anyio.to_thread.run_sync(context.drawing_desk.show_drawing, strokes)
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
            return run_fit_arcs(robot, body)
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
