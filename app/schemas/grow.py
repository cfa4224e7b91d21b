"""The grow-to-shape contract: desired arcs, growth requests and results, insertion planning,
and the params of the ``grow`` and ``grow_sweep`` jobs (SI units: m, 1/m, rad, s)."""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationInfo, field_validator

from app.schemas.base import StrictModel, Vector3
from core import robot_from_dict
from core.grow import GROW_METHODS

MAX_ARCS = 32
"""Most arcs in a desired path."""

MAX_JOB_MODULES = 8
"""Most modules of a robot a job brings in its params (the paper's arm has 3); a job's memory
and time grow with the module count."""

MAX_STEPS = 1000
"""Most growth steps of one growth (REST and jobs alike)."""

MAX_CENTRELINE_POINTS = 5000
"""Most points of a centreline polyline."""

GrowMethodIn = Literal["heuristic", "full", "selective"]
BoundsIn = Literal["physical", "path_arcs", "free", "paper", "seed"]
BOUNDS_DESCRIPTION = (
    "'physical': tendon bounds (every command executable); 'path_arcs': the K/Phi ranges of "
    "the path's arcs, as the paper bounds them; 'free': curvature unbounded (a simulation "
    "study, e.g. the paper's Fig. 7A); 'paper' and 'seed' are other names of 'path_arcs'."
)
CentrelinePoints = Annotated[
    list[Vector3],
    Field(
        min_length=1,
        max_length=MAX_CENTRELINE_POINTS,
        description="Centreline polyline [[x, y, z], ...] from the arm's base, robot base frame "
        "(m); the fitted arcs start at the base along the arm's axis.",
    ),
]


class ArcIn(StrictModel):
    """One desired arc."""

    length: float = Field(gt=0.0, le=5.0, description="Arc length S (m)")
    curvature: float = Field(ge=0.0, le=200.0, description="Curvature K (1/m)")
    direction: float = Field(
        default=0.0, ge=-4 * math.pi, le=4 * math.pi, description="Bending direction Phi (rad)"
    )


class ArcLimitsIn(StrictModel):
    """Limits of the fitted arcs; each one left out is the robot's (its modules' bend and
    length, enough arcs for its reach)."""

    max_curvature: float | None = Field(default=None, gt=0.0, le=200.0, description="1/m")
    min_length: float | None = Field(default=None, gt=0.0, le=5.0, description="Shortest arc (m)")
    max_length: float | None = Field(default=None, gt=0.0, le=5.0, description="Longest arc (m)")
    max_arcs: int | None = Field(default=None, ge=1, le=MAX_ARCS, description="Most arcs")


class FitArcsRequest(StrictModel):
    """A centreline to fit with arcs (``POST /api/v1/paths/fit-arcs``)."""

    points: CentrelinePoints
    limits: ArcLimitsIn | None = None
    base_stage: float | None = Field(
        default=None, ge=0.0, le=2.0, description="Largest base-stage insertion (m) in the reach"
    )
    tolerance: float = Field(
        default=1e-3, gt=0.0, le=0.1, description="Fit error (m) that is good enough"
    )


class ArcCheckOut(StrictModel):
    """One fitted arc against the modules."""

    within_limits: bool
    curvature_limit: float = Field(description="Most curvature a module makes that way (1/m)")
    reason: str | None = None


class FitArcsResponse(StrictModel):
    """Fitted arcs (they feed ``POST /api/v1/grow``'s ``path`` unchanged) and the fit."""

    arcs: list[ArcIn]
    max_error: float = Field(description="Largest point distance to the arcs (m)")
    rms_error: float = Field(description="RMS point distance to the arcs (m)")
    within_limits: bool = Field(description="Whether the arm can grow along the arcs")
    reasons: list[str] = Field(description="Why not (empty when it can)")
    arc_checks: list[ArcCheckOut]
    length: float = Field(description="Total length of the arcs (m)")
    reach: list[float] = Field(description="Shortest and longest path the arm covers (m)")


class GrowRequest(StrictModel):
    """A grow-to-shape problem (``POST /api/v1/grow``): a path of arcs, or a centreline
    polyline (``points``) that is fitted with arcs first."""

    path: list[ArcIn] | None = Field(
        default=None, min_length=1, max_length=MAX_ARCS, description="Desired arcs"
    )
    points: CentrelinePoints | None = Field(default=None, validate_default=True)
    limits: ArcLimitsIn | None = Field(
        default=None, description="Arc limits of the fit of ``points``"
    )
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

    @field_validator("points")
    @classmethod
    def _path_or_points(cls, points: list[list[float]] | None, info: ValidationInfo) -> Any:
        has_path = info.data.get("path") is not None
        if points is None and not has_path and "path" in info.data:
            raise ValueError("give a path of arcs or the centreline points (one of them)")
        if points is not None and has_path:
            raise ValueError("give a path of arcs or the centreline points, not both")
        return points

    @field_validator("limits")
    @classmethod
    def _limits_with_points(cls, limits: ArcLimitsIn | None, info: ValidationInfo) -> Any:
        if limits is not None and info.data.get("points") is None:
            raise ValueError("limits apply to the fit of points; give points")
        return limits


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
    fit: FitArcsResponse | None = Field(
        default=None, description="The fit of the centreline points, when they were given"
    )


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
    bounds: BoundsIn = Field(default="path_arcs", description=BOUNDS_DESCRIPTION)
    steps: int = Field(default=40, ge=2, le=MAX_STEPS)
