"""The studio's work as one versioned document: what a user made, kept across restarts and
saved or loaded as a session file (``GET``/``PUT /api/v1/studio/work``, "Save session…").

The chosen scene, the grow goal and plan, the LED text, strokes, plan and trail, and the curve's
waypoints and growth. Not the arm's pose, the playbacks or the e-stop: loading work never moves
the arm. Positions are in the robot base frame (m) unless a field says world; plans are kept as
the API answers them (``POST /paths/plan``, ``POST /plan``, ``POST /grow``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, ConfigDict, Field

from app.schemas.base import FiniteFloat, StrictModel, validated
from app.schemas.grow import GrowMethodIn
from core.errors import InvalidInput
from core.grow import BOUNDS_ALIASES

WORK_VERSION = 1
"""The document's schema version this studio writes and reads."""
MAX_WORK_BYTES = 64 * 1024 * 1024
"""Largest session file the studio reads (bytes)."""

Point = Annotated[list[FiniteFloat], Field(min_length=3, max_length=3)]
Polyline = Annotated[list[Point], Field(max_length=1_000_000)]


NON_FINITE = {"Infinity": float("inf"), "-Infinity": float("-inf"), "NaN": float("nan")}
"""How the document writes numbers JSON has no literal for (a clearance with no obstacle)."""


class NewerWork(InvalidInput):
    """A document written by a newer studio (its ``schema_version`` is above this one's)."""


class WorkModel(StrictModel):
    """A part of the document: unknown fields refused, infinities written as strings."""

    model_config = ConfigDict(extra="forbid", ser_json_inf_nan="strings")


def revived(value: Any) -> Any:
    """``value`` (a plan as kept) with the strings of :data:`NON_FINITE` back as numbers."""
    if isinstance(value, str):
        return NON_FINITE.get(value, value)
    if isinstance(value, list):
        return [revived(v) for v in value]
    if isinstance(value, dict):
        return {k: revived(v) for k, v in value.items()}
    return value


class GrowPlanWork(WorkModel):
    """A planned growth as the planner answered it."""

    scene: str = Field(description="The scene planned in ('centreline' for a curve).")
    method: GrowMethodIn
    status: Literal["ok", "collision", "unreachable", "grown"]
    result: dict[str, Any] = Field(
        description="The planner's answer: POST /plan's (a goal) or POST /grow's (a path)."
    )


class GrowWork(WorkModel):
    """The "Grow to shape" folder."""

    method: GrowMethodIn = "heuristic"
    goal: Point | None = Field(default=None, description="Goal (world, m); null: the scene's.")
    plan: GrowPlanWork | None = None


class LedWork(WorkModel):
    """The "LED paths" folder."""

    text: str = Field(default="", max_length=10_000)
    font: str | None = None
    text_height_mm: float = Field(default=0.0, ge=0.0, le=300.0)
    tip_speed_mm_s: float = Field(default=20.0, ge=1.0, le=100.0)
    source: str = Field(default="", max_length=10_000, description="Where the strokes came from.")
    strokes: list[Polyline] = Field(default_factory=list, description="Strokes (base, m).")
    plan: dict[str, Any] | None = Field(
        default=None, description="The plan of the strokes, as POST /paths/plan answers it."
    )
    trail: list[Polyline] = Field(
        default_factory=list, description="Lines the measured tip traced with the LED on (m)."
    )


class CurveWork(WorkModel):
    """The "Grow along a curve" folder."""

    waypoints: Polyline = Field(default_factory=list, description="Centreline (base, m).")
    base_stage: FiniteFloat | None = Field(default=None, description="Stage insertion (m).")
    height_mm: float = Field(default=250.0, ge=0.0, le=10_000.0)
    method: GrowMethodIn = "heuristic"
    bounds: Annotated[
        Literal["physical", "path_arcs", "free"],
        BeforeValidator(lambda v: BOUNDS_ALIASES.get(v, v)),
    ] = "physical"
    fitted: bool = Field(default=False, description="Whether the waypoints were fitted.")
    plan: GrowPlanWork | None = None


class StudioWork(WorkModel):
    """Everything a user made in the studio (one document, schema ``WORK_VERSION``)."""

    schema_version: Literal[1] = WORK_VERSION
    saved_at: str | None = Field(default=None, description="When it was saved (ISO 8601, UTC).")
    n_modules: int | None = Field(
        default=None, ge=1, le=64, description="Modules of the robot the plans are for."
    )
    scene: str | None = Field(default=None, max_length=64, description="The scene shown.")
    grow: GrowWork = Field(default_factory=GrowWork)
    led: LedWork = Field(default_factory=LedWork)
    curve: CurveWork = Field(default_factory=CurveWork)


def work_to_json(work: StudioWork) -> bytes:
    """The document as JSON (UTF-8)."""
    return work.model_dump_json(indent=1).encode()


def parse_work(data: bytes | str | Mapping[str, Any]) -> StudioWork:
    """A document from its JSON (a file's bytes) or a parsed mapping.

    Raises:
        NewerWork: its ``schema_version`` is newer than :data:`WORK_VERSION`.
        InvalidInput: not JSON, not a document, or a field is wrong (named, e.g.
            ``led.strokes[0][2]``).
    """
    if isinstance(data, bytes | str):
        if len(data) > MAX_WORK_BYTES:
            raise InvalidInput("file", f"larger than {MAX_WORK_BYTES} bytes")
        try:
            raw: Any = json.loads(data)
        except (ValueError, UnicodeDecodeError) as exc:
            raise InvalidInput("file", f"not JSON ({exc})") from None
    else:
        raw = dict(data)
    if not isinstance(raw, dict):
        raise InvalidInput("file", "expected a JSON object (a studio session)")
    version = raw.get("schema_version")
    if "schema_version" not in raw:
        raise InvalidInput("schema_version", "missing: this is not a studio session")
    if isinstance(version, int) and not isinstance(version, bool) and version > WORK_VERSION:
        raise NewerWork(
            "schema_version",
            f"{version} is newer than this studio reads ({WORK_VERSION}): "
            "update Origami Studio to load it",
        )
    return validated(StudioWork, raw)


class WorkLoaded(StrictModel):
    """What loading a document did."""

    status: Literal["loaded"] = "loaded"
    notes: list[str] = Field(
        default_factory=list,
        description="What was not taken as it was (a scene that is gone, a plan that now "
        "collides and cannot be played until planned again).",
    )
