"""LED paths over REST: text, SVG and freehand drawings -> strokes; strokes -> a timed plan.

Mounted by the API under ``/api/v1``: ``POST /paths/text``, ``POST /paths/svg``,
``GET /drawings/canvas``, ``POST /drawings``, ``POST /paths/plan``. ``pages_router`` serves the
drawing page ``GET /draw`` (``static/draw.html``).

Strokes are ``[[[x, y, z], ...], ...]`` in the robot base frame (m), on the drawing plane
(default: :func:`core.drawing_plane.default_drawing_plane`, settable per request with
``plane``).

Freehand mapping (``POST /drawings``): a canvas point ``[x, y]`` is given as fractions of the
canvas, x from the left edge (0) to the right edge (1), y from the top edge (0) to the bottom
edge (1). The canvas is mapped onto the largest reachable rectangle of the plane that has the
canvas's aspect ratio (``aspect`` = width / height in pixels; ``GET /drawings/canvas`` tells the
page which aspect fits the plane best), less a 5% margin: ``u = u0 + x (u1 - u0)``,
``v = v1 - y (v1 - v0)``, point = ``origin + u * right + v * up``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from fastapi import APIRouter, Depends, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, PlainTextResponse
from pydantic import BaseModel, ConfigDict, Field

from app.led_exports import plan_to_csv, plan_to_dict
from app.svg_strokes import MAX_SVG_BYTES, svg_strokes
from app.text_strokes import DEFAULT_FONT, MAX_TEXT_LENGTH, TEXT_FONTS, text_strokes
from core import Robot
from core.drawing_plane import (
    DrawingPlane,
    ReachableRegion,
    default_drawing_plane,
    reachable_region,
)
from core.led_path_plan import DEFAULT_SPACING, plan_led_path
from core.strokes import self_crossings

STATIC_DIR = Path(__file__).resolve().parents[2] / "static"

MAX_STROKES = 500
MAX_POINTS_PER_STROKE = 5_000
MAX_DRAWING_STROKES = 200
CANVAS_MARGIN = 0.05

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Point3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
CanvasCoordinate = Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)]
Point2 = Annotated[list[CanvasCoordinate], Field(min_length=2, max_length=2)]
Stroke3 = Annotated[list[Point3], Field(min_length=1, max_length=MAX_POINTS_PER_STROKE)]
Stroke2 = Annotated[list[Point2], Field(min_length=1, max_length=MAX_POINTS_PER_STROKE)]


def get_robot(request: Request) -> Robot:
    """FastAPI dependency: the robot this API serves (``app.state.robot``, else the robot of
    ``app.state.context``)."""
    state = request.app.state
    robot = getattr(state, "robot", None)
    if robot is None:
        robot = state.context.robot
    return robot


RobotDep = Annotated[Robot, Depends(get_robot)]


def _invalid(loc: tuple[str | int, ...], message: str) -> RequestValidationError:
    """A 422 for body field ``loc``; a leading "<field>: " in ``message`` is dropped."""
    prefix = f"{loc[0]}: "
    if message.startswith(prefix):
        message = message[len(prefix) :]
    return RequestValidationError([{"loc": ("body", *loc), "msg": message, "type": "value_error"}])


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class PlaneIn(_Strict):
    """A drawing plane in the robot base frame."""

    origin: Point3 = Field(description="A point on the plane (m); plane coordinates (0, 0).")
    normal: Point3 = Field(description="Normal; the LED (tip axis) points along it.")
    up: Point3 = Field(description="In-plane up direction (made orthogonal to the normal).")


class TextRequest(_Strict):
    """Typed text to single-stroke glyphs on the drawing plane."""

    text: str = Field(min_length=1, max_length=MAX_TEXT_LENGTH, description="Text to draw.")
    height: float | None = Field(
        default=None,
        gt=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="Cap height (m); default the largest that fits the reachable region.",
    )
    font: str = Field(
        default=DEFAULT_FONT, description=f"Hershey font: one of {', '.join(TEXT_FONTS)}."
    )
    plane: PlaneIn | None = None


class DrawingRequest(_Strict):
    """Freehand strokes in normalized canvas coordinates (see the module docs)."""

    strokes: list[Stroke2] = Field(min_length=1, max_length=MAX_DRAWING_STROKES)
    aspect: float | None = Field(
        default=None,
        gt=0.05,
        le=20.0,
        allow_inf_nan=False,
        description="Canvas width / height; default the best-fitting aspect of the plane.",
    )
    allow_self_crossing: bool = Field(
        default=False, description="Accept strokes that cross themselves."
    )
    plane: PlaneIn | None = None


class PlanRequest(_Strict):
    """Strokes to a timed tendon + LED trajectory."""

    strokes: list[Stroke3] = Field(min_length=1, max_length=MAX_STROKES)
    tip_speed: float = Field(
        default=0.02, gt=0.0, le=0.2, allow_inf_nan=False, description="Tip speed (m/s)."
    )
    travel_speed: float | None = Field(
        default=None, gt=0.0, le=0.4, allow_inf_nan=False, description="LED-off speed (m/s)."
    )
    spacing: float = Field(
        default=DEFAULT_SPACING,
        ge=0.0005,
        le=0.05,
        allow_inf_nan=False,
        description="Arc-length step of the LED-on samples (m).",
    )
    mode: Literal["whole", "stepwise"] = "whole"
    initial_tendons: list[Point3] | None = Field(
        default=None, description="Tendons at the start (N, 3) (m); default a straight arm."
    )
    plane: PlaneIn | None = None


class StrokesResponse(BaseModel):
    """Strokes on the drawing plane (robot base frame, m)."""

    strokes: list[list[list[float]]]
    plane: dict[str, list[float]]
    out_of_reach: list[list[int]] = Field(
        description="[stroke, point] of points outside the plane's reachable region."
    )
    fits: bool = Field(description="True when every point is inside the reachable region.")


def _plane(body_plane: PlaneIn | None, robot: Robot) -> DrawingPlane:
    if body_plane is None:
        return default_drawing_plane(robot)
    try:
        return DrawingPlane(
            origin=np.array(body_plane.origin),
            normal=np.array(body_plane.normal),
            up=np.array(body_plane.up),
        )
    except ValueError as exc:
        raise _invalid(("plane",), str(exc)) from None


def _region(plane: DrawingPlane, robot: Robot) -> ReachableRegion:
    region = reachable_region(robot, plane)
    if not region.reachable.any():
        raise _invalid(("plane",), "no point of this plane is reachable with the LED facing it")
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


router = APIRouter(tags=["paths"])


@router.post("/paths/text", response_model=StrokesResponse, summary="Text to strokes")
def post_text(body: TextRequest, robot: RobotDep) -> dict[str, Any]:
    """Single-stroke Hershey glyphs for ``text``, centred on the drawing plane."""
    plane = _plane(body.plane, robot)
    region = _region(plane, robot)
    try:
        strokes = text_strokes(body.text, region, height=body.height, font=body.font)
    except ValueError as exc:
        field = str(exc).split(":", 1)[0]
        loc = field if field in ("text", "font", "height") else "text"
        raise _invalid((loc,), str(exc)) from None
    return _strokes_response(strokes, region)


@router.post("/paths/svg", response_model=StrokesResponse, summary="SVG to strokes")
async def post_svg(
    request: Request,
    robot: RobotDep,
    height: Annotated[float | None, Query(gt=0.0, le=1.0, description="Height (m).")] = None,
) -> dict[str, Any]:
    """Upload an SVG document as the raw request body (``image/svg+xml`` or text); its paths,
    lines, polylines and shapes become strokes fitted onto the drawing plane."""
    data = await request.body()
    if len(data) > MAX_SVG_BYTES:
        raise _invalid(("svg",), f"at most {MAX_SVG_BYTES} bytes, got {len(data)}")
    region = _region(default_drawing_plane(robot), robot)
    try:
        strokes = svg_strokes(data, region, height=height)
    except ValueError as exc:
        raise _invalid(("svg",), str(exc)) from None
    return _strokes_response(strokes, region)


@router.get("/drawings/canvas", summary="Canvas size that fits the drawing plane")
def get_canvas(robot: RobotDep) -> dict[str, Any]:
    """The aspect (width / height) and size (m) of the plane region a canvas maps onto."""
    region = _region(default_drawing_plane(robot), robot)
    u0, u1, v0, v1 = canvas_rectangle(region, None)
    return {
        "aspect": (u1 - u0) / (v1 - v0) if v1 > v0 else 1.0,
        "width": u1 - u0,
        "height": v1 - v0,
    }


@router.post("/drawings", response_model=StrokesResponse, summary="Freehand drawing")
def post_drawing(body: DrawingRequest, request: Request, robot: RobotDep) -> dict[str, Any]:
    """Freehand strokes from the drawing page, mapped onto the drawing plane."""
    for i, stroke in enumerate(body.strokes):
        crossings = [] if body.allow_self_crossing else self_crossings(np.array(stroke))
        if crossings:
            a, b = crossings[0]
            raise _invalid(
                ("strokes", i),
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
    result = _strokes_response(strokes, region)
    request.app.state.latest_drawing = result
    listener = getattr(request.app.state, "on_drawing", None)
    if callable(listener):
        listener(strokes)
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
def post_plan(
    body: PlanRequest,
    robot: RobotDep,
    format: Annotated[Literal["json", "csv"], Query(description="json or csv")] = "json",
) -> Any:
    """Timed tendon trajectory (K, N, 3) with the LED state per sample; out-of-reach samples
    are listed in ``out_of_reach`` (and ``reachable`` is false) before anything moves."""
    plane = _plane(body.plane, robot)
    initial = None
    if body.initial_tendons is not None:
        try:
            initial = robot.check_tendons(body.initial_tendons, name="initial_tendons")
        except ValueError as exc:
            raise _invalid(("initial_tendons",), str(exc)) from None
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
    except ValueError as exc:
        raise _invalid(("strokes",), str(exc)) from None
    if format == "csv":
        return PlainTextResponse(plan_to_csv(plan), media_type="text/csv")
    return plan_to_dict(plan)


pages_router = APIRouter(tags=["pages"])


@pages_router.get("/draw", include_in_schema=False)
def get_draw_page() -> FileResponse:
    """The freehand drawing page."""
    return FileResponse(STATIC_DIR / "draw.html", media_type="text/html")
