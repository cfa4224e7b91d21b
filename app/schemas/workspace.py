"""The workspace contract: which tip positions the arm reaches for a target kind (base frame, m),
synchronously (``POST /workspace``, bounded) or as a ``workspace`` job (large, chunked)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, ValidationInfo, field_validator

from app.schemas.base import FiniteFloat, StrictModel, Vector3
from core.errors import InvalidInput
from core.workspace import DEFAULT_AXIS_TOLERANCE, DEXTERITY_UNITS, MAX_PATH_POINTS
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

DEFAULT_PATH_VOXEL_SIZE = 0.02
"""Voxel edge of the placements of ``POST /workspace`` (m): a few samples cover coarse voxels."""

PATH_DESCRIPTION = (
    f"A path to place (base frame, m; 1 to {MAX_PATH_POINTS} points, e.g. a drawing's strokes): "
    "the answer then gives every translation of it that keeps all its points in reachable "
    "voxels for the target kind."
)
PLACEMENTS_DESCRIPTION = (
    "Translations [x, y, z] of the path (m, base frame) on the voxel lattice: for each, every "
    "path point plus it lies in a voxel holding a reachable sample. A voxel no sample hit "
    "counts as unreachable, so few samples give fewer placements."
)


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
    path: list[Vector3] | None = Field(
        default=None, min_length=1, max_length=MAX_PATH_POINTS, description=PATH_DESCRIPTION
    )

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
    path_voxel_size: FiniteFloat = Field(
        default=DEFAULT_PATH_VOXEL_SIZE,
        ge=0.005,
        le=0.2,
        description="Voxel edge of the placements of 'path' (m).",
    )

    @field_validator("path_voxel_size")
    @classmethod
    def _with_a_path(cls, value: float, info: ValidationInfo) -> float:
        if info.data.get("path") is None:
            raise ValueError("applies with 'path' only")
        return value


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


class WorkspacePathResponse(WorkspaceResponse):
    """:class:`WorkspaceResponse` of a request with a ``path``: also where the path fits."""

    path_placements: list[list[float]] = Field(description=PLACEMENTS_DESCRIPTION)
    path_voxel_size: float = Field(description="Voxel edge of the placements (m).")
    reachable_voxels: int = Field(description="Voxels holding a reachable sample.")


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
    path_placements: list[list[float]] | None = Field(
        default=None,
        description=f"Only with a 'path' in the params: {PLACEMENTS_DESCRIPTION}",
    )
    points: list[list[float]] = Field(description="Occupied voxel centres (m, base frame).")
    dexterity: list[float] = Field(description=f"Per voxel, the best: {DEXTERITY_DESCRIPTION}")
    count: list[int] = Field(description="Reachable samples per voxel.")
    shell: list[bool] = Field(description="Per voxel: on the outer shell (an empty neighbour).")
