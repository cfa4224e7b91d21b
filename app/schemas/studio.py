"""The live-studio contract: its state, trajectories to play, command acknowledgements."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

from app.schemas.base import (
    MAX_TARGETS,
    StrictModel,
    Tendons,
)


class StudioState(BaseModel):
    """The live studio."""

    target: dict[str, Any] | None = Field(description="The teleop target (SI), or null.")
    commanded_tendons: list[list[float]] | None = Field(
        description="Last commanded tendons (N, 3) (m)."
    )
    measured_tendons: list[list[float]] | None = Field(
        description="Last measured tendons (N, 3) (m), or null without a reading."
    )
    device: dict[str, Any] = Field(
        description="Device status: kind, connected, estopped, ... (see the studio)."
    )
    contact: dict[str, Any] | None = Field(
        default=None,
        description="The measured arm against the scene shown: clearance (m, the body's "
        "smallest; negative inside an obstacle), collides, obstacles (the names touched); "
        "null in a scene without obstacles.",
    )
    led_drawing: dict[str, Any] | None = Field(
        default=None,
        description="What the studio's LED Plan uses now: tip_speed (m/s), plane (origin, "
        "normal, up; base frame, m), initial_tendons (the measured arm, (N, 3) m) and canvas "
        "(the scene's LED canvas as GET /drawings/canvas gives it, or null without one).",
    )


class PayloadRequest(StrictModel):
    """POST /api/v1/studio/payload: the tip payload of a device that carries one."""

    grams: float = Field(
        ge=0, le=5000, allow_inf_nan=False, description="Tip payload (g); 0 removes it."
    )


class PlayRequest(StrictModel):
    """POST /api/v1/studio/play: a tendon trajectory."""

    tendons: list[Tendons] = Field(
        min_length=1,
        max_length=MAX_TARGETS,
        description=f"Tendons per step (K, N, 3) (m), K <= {MAX_TARGETS}.",
    )
    dt: float = Field(
        default=0.02, gt=0, le=10, allow_inf_nan=False, description="Seconds per step."
    )


class StudioAck(BaseModel):
    """What a studio command did."""

    status: Literal["ok", "playing", "stopped"]
    steps: int | None = Field(default=None, description="Steps queued for playback.")
    duration: float | None = Field(default=None, description="Playback duration (s).")
    target_kind: Literal["pose", "position_axis", "position"] | None = Field(
        default=None,
        description="Which part of the target IK meets: the request's own (a rotation: pose; "
        "an axis: position_axis; neither: position).",
    )
