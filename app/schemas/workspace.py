"""The workspace contract: which tip positions the arm reaches for a target kind (base frame, m),
synchronously (``POST /workspace``, bounded) or as a ``workspace`` job (large, chunked)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, ValidationInfo, field_validator

from app.schemas.base import FiniteFloat, StrictModel, Vector3
from core.errors import InvalidInput
from core.workspace import DEFAULT_AXIS_TOLERANCE, DEXTERITY_UNITS
from core.workspace.explore import unit_axis

MAX_REQUEST_SAMPLES = 20_000
"""Most configurations ``POST /workspace`` samples (a job takes more)."""

MAX_JOB_SAMPLES = 10_000_000
"""Most configurations one ``workspace`` job samples."""

CHUNK_SAMPLES = 100_000
"""Configurations per chunk of a ``workspace`` job (progress and cancel granularity)."""

DEXTERITY_DESCRIPTION = (
    "Smallest singular value of the position Jacobian d(tip position)/d(tendons) "
    f"({DEXTERITY_UNITS}: tip metres per tendon metre in the least mobile direction)."
)

WorkspaceTargetIn = Literal["position", "axis"]


class _WorkspaceBase(StrictModel):
    target: WorkspaceTargetIn = Field(
        default="position",
        description="'position': every tip position reachable with in-bound tendons; "
        "'axis': positions reachable with the tip axis along 'axis' (IK-verified).",
    )
    axis: Vector3 | None = Field(
        default=None,
        description="Tip axis for target 'axis' (base frame, any non-zero length); default "
        "[0, 0, 1], the end plate parallel to the ground (the paper's pick-and-place).",
    )
    axis_tolerance: FiniteFloat = Field(
        default=DEFAULT_AXIS_TOLERANCE,
        gt=0.0,
        le=90.0,
        description="Samples whose tip axis is within this angle of 'axis' (deg) are verified "
        "by IK for target 'axis'.",
    )
    seed: int = Field(default=0, ge=0, le=2**32 - 1, description="RNG seed of the samples.")

    @field_validator("axis")
    @classmethod
    def _non_zero_axis(cls, value: list[float] | None, info: ValidationInfo) -> list[float] | None:
        if value is None:
            return None
        if info.data.get("target") == "position":
            raise ValueError("applies to target 'axis' only")
        try:
            unit_axis(value)
        except InvalidInput as exc:
            raise ValueError(exc.message) from None
        return value


class WorkspaceRequest(_WorkspaceBase):
    """``POST /workspace``: sample the reachable workspace (small, synchronous)."""

    samples: int = Field(
        default=5_000,
        ge=1,
        le=MAX_REQUEST_SAMPLES,
        description=f"Configurations sampled within the tendon bounds (at most "
        f"{MAX_REQUEST_SAMPLES}; submit a 'workspace' job for more).",
    )


class WorkspaceResponse(BaseModel):
    """Reachable tip positions, each verified for the target kind."""

    target: WorkspaceTargetIn
    axis: list[float] | None = Field(description="The unit tip axis of target 'axis'.")
    points: list[list[float]] = Field(description="Reachable tip positions [x, y, z] (m, base).")
    dexterity: list[float] = Field(description=f"Per point: {DEXTERITY_DESCRIPTION}")
    samples: int = Field(description="Configurations sampled.")
    candidates: int = Field(
        description="Samples verified by IK (target 'axis'); equal to samples for 'position'."
    )


class WorkspaceJobParams(_WorkspaceBase):
    """Params of a ``workspace`` job: the workspace sampled in chunks, as voxels."""

    samples: int = Field(
        default=1_000_000,
        ge=1,
        le=MAX_JOB_SAMPLES,
        description=f"Configurations sampled (at most {MAX_JOB_SAMPLES}), in chunks of "
        f"{CHUNK_SAMPLES}.",
    )
    voxel_size: FiniteFloat = Field(default=0.01, ge=0.002, le=0.5, description="Voxel edge (m).")


class WorkspaceJobResult(BaseModel):
    """Result of a ``workspace`` job: occupied voxels. NPZ, PLY and a PNG projection at
    ``/result?format=npz|ply|png``."""

    target: WorkspaceTargetIn
    axis: list[float] | None = Field(description="The unit tip axis of target 'axis'.")
    samples: int = Field(description="Configurations sampled.")
    candidates: int = Field(description="Samples verified by IK (target 'axis').")
    reachable: int = Field(description="Reachable (verified) samples.")
    voxel_size: float = Field(description="Voxel edge (m).")
    volume: float = Field(description="Volume of the occupied voxels (m³).")
    points: list[list[float]] = Field(description="Occupied voxel centres (m, base frame).")
    dexterity: list[float] = Field(description=f"Per voxel, the best: {DEXTERITY_DESCRIPTION}")
    count: list[int] = Field(description="Reachable samples per voxel.")
    shell: list[bool] = Field(description="Per voxel: on the outer shell (an empty neighbour).")
