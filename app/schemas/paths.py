"""The LED-path contract: drawing planes, text and freehand drawings to strokes, strokes to a
timed plan, and the params of the ``draw`` job (robot base frame, m, s)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, Field, field_validator, model_validator

from app.paths.svg_strokes import MAX_SVG_BYTES
from app.paths.text_strokes import DEFAULT_FONT, MAX_TEXT_LENGTH, TEXT_FONTS
from app.schemas.base import FiniteFloat, StrictModel
from app.schemas.grow import RobotParam
from core.paths import DEFAULT_SPACING

MAX_STROKES = 500
MAX_POINTS_PER_STROKE = 5_000
MAX_DRAWING_STROKES = 200
MAX_AREA_EXTENT = 2.0
"""Largest |bound| (m) of a drawing's area on its plane."""

Point3 = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
StrokeCoordinate = Annotated[float, Field(strict=True, allow_inf_nan=False)]
"""A stroke point's coordinate (m): a JSON number; ``true`` is not 1 (nor "1" one)."""
StrokePoint3 = Annotated[list[StrokeCoordinate], Field(min_length=3, max_length=3)]
CanvasCoordinate = Annotated[float, Field(strict=True, ge=0.0, le=1.0, allow_inf_nan=False)]
Point2 = Annotated[list[CanvasCoordinate], Field(min_length=2, max_length=2)]
Stroke3 = Annotated[list[StrokePoint3], Field(min_length=1, max_length=MAX_POINTS_PER_STROKE)]
Stroke2 = Annotated[list[Point2], Field(min_length=1, max_length=MAX_POINTS_PER_STROKE)]


class PlaneIn(StrictModel):
    """A drawing plane in the robot base frame."""

    origin: Point3 = Field(description="A point on the plane (m); plane coordinates (0, 0).")
    normal: Point3 = Field(description="Normal; the LED (tip axis) points along it.")
    up: Point3 = Field(description="In-plane up direction (made orthogonal to the normal).")


class TextRequest(StrictModel):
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


class DrawingRequest(StrictModel):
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
    area: list[FiniteFloat] | None = Field(
        default=None,
        min_length=4,
        max_length=4,
        description="The rectangle [u0, u1, v0, v1] (m, plane coordinates: u along the "
        "plane's right, v along its up, from its origin) the canvas maps onto, as "
        "GET /drawings/canvas gives it; default that canvas (or, with a plane, the plane's "
        "largest reachable rectangle).",
    )

    @field_validator("area")
    @classmethod
    def _area_is_a_rectangle(cls, area: list[float] | None) -> list[float] | None:
        if area is not None:
            u0, u1, v0, v1 = area
            if not (u0 < u1 and v0 < v1):
                raise ValueError(f"expected [u0, u1, v0, v1] with u0 < u1 and v0 < v1, got {area}")
            if max(abs(x) for x in area) > MAX_AREA_EXTENT:
                raise ValueError(f"every bound must be within ±{MAX_AREA_EXTENT} m, got {area}")
        return area


class DrawingCanvasOut(BaseModel):
    """The LED canvas a drawing page draws on (robot base frame, m)."""

    aspect: float = Field(description="Width / height.")
    width: float = Field(description="Extent along the plane's right (m).")
    height: float = Field(description="Extent along the plane's up (m).")
    area: list[float] = Field(
        description="[u0, u1, v0, v1] (m, plane coordinates): send it back with a drawing."
    )
    plane: dict[str, list[float]] = Field(description="origin, normal, up (base frame).")
    label: str = Field(description='What the studio calls it, e.g. "LED canvas 0.30 × 0.30 m".')
    scene: str | None = Field(description="The scene whose canvas it is; null without one.")
    studio: bool = Field(description="True when it is a live studio's canvas.")
    reach: dict[str, Any] = Field(
        description="Where the LED reaches: columns, rows and reachable (rows of booleans from "
        "the top edge, each from the left edge), one per square of about 1 cm."
    )


class LedPlanRequest(StrictModel):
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
    area: list[float] | None = Field(
        default=None, description="[u0, u1, v0, v1] (m): where on the plane the canvas landed."
    )


class DrawJobParams(RobotParam):
    """Params of a ``draw`` job: exactly one of ``text``, ``svg`` or ``strokes``."""

    text: str | None = Field(
        default=None, min_length=1, max_length=MAX_TEXT_LENGTH, description="Text to draw."
    )
    font: str = Field(
        default=DEFAULT_FONT, description=f"Hershey font: one of {', '.join(TEXT_FONTS)}."
    )
    svg: str | None = Field(
        default=None,
        min_length=1,
        max_length=MAX_SVG_BYTES,
        description=f"An SVG document (at most {MAX_SVG_BYTES} characters).",
    )
    strokes: list[Stroke3] | None = Field(
        default=None, min_length=1, max_length=MAX_STROKES, description="Strokes (base frame, m)."
    )
    height: float | None = Field(
        default=None,
        gt=0.0,
        le=1.0,
        allow_inf_nan=False,
        description="Height of the text or SVG (m); default the largest that fits.",
    )
    tip_speed: float = Field(
        default=0.02, gt=0.0, le=0.2, allow_inf_nan=False, description="Tip speed (m/s)."
    )
    spacing: float = Field(
        default=DEFAULT_SPACING,
        ge=0.0005,
        le=0.05,
        allow_inf_nan=False,
        description="Arc-length step of the LED-on samples (m).",
    )
    mode: Literal["whole", "stepwise"] = "whole"

    @model_validator(mode="after")
    def _one_source(self) -> DrawJobParams:
        sources = [s for s in (self.text, self.svg, self.strokes) if s is not None]
        if len(sources) != 1:
            raise ValueError("give exactly one of 'text', 'svg' or 'strokes'")
        return self
