"""The grow-to-shape contract: desired arcs, growth requests and results, insertion planning,
and the params of the ``grow`` and ``grow_sweep`` jobs (SI units: m, 1/m, rad, s)."""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, field_validator

from app.schemas.base import StrictModel
from core import robot_from_dict
from core.grow import GROW_METHODS

MAX_ARCS = 32
"""Most arcs in a desired path."""

MAX_JOB_MODULES = 8
"""Most modules of a robot a job brings in its params (the paper's arm has 3); a job's memory
and time grow with the module count."""

MAX_STEPS = 1000
"""Most growth steps of one growth (REST and jobs alike)."""

GrowMethodIn = Literal["heuristic", "full", "selective"]
BoundsIn = Literal["physical", "paper", "seed"]
BOUNDS_DESCRIPTION = (
    "'physical': tendon bounds (every command executable); 'paper': the paper's K/Phi ranges "
    "of the path; 'seed' is an older name of 'paper'."
)


class ArcIn(StrictModel):
    """One desired arc."""

    length: float = Field(gt=0.0, le=5.0, description="Arc length S (m)")
    curvature: float = Field(ge=0.0, le=200.0, description="Curvature K (1/m)")
    direction: float = Field(
        default=0.0, ge=-4 * math.pi, le=4 * math.pi, description="Bending direction Phi (rad)"
    )


class GrowRequest(StrictModel):
    """A grow-to-shape problem (``POST /api/v1/grow``)."""

    path: list[ArcIn] = Field(min_length=1, max_length=MAX_ARCS)
    method: GrowMethodIn = "heuristic"
    bounds: BoundsIn = Field(default="physical", description=BOUNDS_DESCRIPTION)
    min_module_length: float | None = Field(
        default=None, gt=0.0, le=1.0, description="Grow a hypothetical robot with this L0 (m)"
    )
    steps: int = Field(default=50, ge=2, le=MAX_STEPS)
    base_stage: float | None = Field(
        default=None, ge=0.0, le=2.0, description="Largest base-stage insertion (m)"
    )
    points_per_module: int = Field(default=10, ge=1, le=50)
    backbones: bool = Field(default=False, description="Include backbone points per step")


class RobotParam(StrictModel):
    """A job's own robot (a robot file's JSON); the job runs for the server's robot without it."""

    robot: dict[str, Any] | None = Field(
        default=None,
        description=f"Robot JSON as in scenes/robots/*.json (at most {MAX_JOB_MODULES} modules).",
    )

    @field_validator("robot")
    @classmethod
    def _bounded_robot(cls, value: dict[str, Any] | None) -> dict[str, Any] | None:
        if value is None:
            return None
        modules = value.get("modules")
        count = modules.get("count") if isinstance(modules, dict) else None
        if isinstance(modules, list):
            count = len(modules)
        if isinstance(count, int) and count > MAX_JOB_MODULES:
            raise ValueError(f"at most {MAX_JOB_MODULES} modules, got {count}")
        robot = robot_from_dict(value)  # its ValueError names the field
        if robot.n_modules > MAX_JOB_MODULES:
            raise ValueError(f"at most {MAX_JOB_MODULES} modules, got {robot.n_modules}")
        return value


class GrowJobParams(GrowRequest, RobotParam):
    """Params of a ``grow`` job: the body of ``POST /grow``, plus an optional robot."""


class ModuleArcOut(StrictModel):
    """One module's arc: length S (m), bend theta (rad), direction phi (rad)."""

    length: float
    theta: float
    phi: float


class GrowStepOut(StrictModel):
    """One growth step."""

    modules: list[ModuleArcOut]
    tendons: list[list[float]]
    stage: float
    tip_error: float
    path_error: float
    solve_time: float
    feasible: bool
    backbone: list[list[float]] | None = None


class GrowResponse(StrictModel):
    """A growth: the path grown along and every step."""

    method: str
    bounds: str
    min_module_length: float
    path: list[ArcIn]
    steps: list[GrowStepOut]


class InsertionPlanRequest(StrictModel):
    """An insertion-planning problem in a scene (world frame)."""

    scene: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")
    goal: list[float] | None = Field(default=None, min_length=3, max_length=3)
    approach: list[float] | None = Field(default=None, min_length=3, max_length=3)
    method: GrowMethodIn = "full"
    steps: int = Field(default=30, ge=2, le=200)
    margin: float = Field(default=0.01, ge=0.0, le=0.1, description="Required clearance (m)")


class GrowSweepParams(RobotParam):
    """Params of a ``grow_sweep`` job: the paper's Fig. 7A study."""

    parameter: Literal["min_module_length", "segment_length"] = Field(
        default="min_module_length", description="The length swept."
    )
    values: list[float] | None = Field(
        default=None,
        min_length=1,
        max_length=100,
        description="Lengths to sweep (m); default the paper's values for the parameter.",
    )
    methods: list[GrowMethodIn] = Field(
        default_factory=lambda: list(GROW_METHODS), min_length=1, description="Grow methods."
    )
    bounds: BoundsIn = Field(default="paper", description=BOUNDS_DESCRIPTION)
    steps: int = Field(default=40, ge=2, le=MAX_STEPS)
