"""The LED-path contract: drawing planes, text and freehand drawings to strokes, strokes to a
timed plan, and the params of the ``draw`` job (robot base frame, m, s)."""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, Field, model_validator

from app.paths.svg_strokes import MAX_SVG_BYTES
from app.paths.text_strokes import DEFAULT_FONT, MAX_TEXT_LENGTH, TEXT_FONTS
from app.schemas.base import FiniteFloat, StrictModel
from app.schemas.grow import RobotParam
from core.paths import DEFAULT_SPACING

MAX_STROKES = 500
MAX_POINTS_PER_STROKE = 5_000
MAX_DRAWING_STROKES = 200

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
