"""The IK and FK contract: targets, solver options, requests and responses (base frame, SI)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field, PrivateAttr, field_validator, model_validator

from app.schemas.base import (
    MAX_TARGETS,
    METHOD_DESCRIPTION,
    Matrix3,
    Method,
    Status,
    StrictModel,
    Tendons,
    Vector3,
)
from app.schemas.ik_results import finite_or_none, options_from_dict, target_from_dict
from core import IKOptions, IKSolution, Target


class TargetIn(StrictModel):
    """A desired tip pose in the robot base frame."""

    position: Vector3 = Field(description="Desired tip position [x, y, z] (m), |x| <= 100.")
    axis: Vector3 | None = Field(
        default=None,
        description="Desired tip z-axis (any non-zero length; normalized) for a 5-DOF "
        "position + axis target, or null.",
    )
    rotation: Matrix3 | None = Field(
        default=None,
        description="Desired tip rotation (3x3, rows) for a full-pose target, or null. "
        "Overrides axis.",
    )
    _core: Target | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _valid_target(self) -> TargetIn:
        self._core = target_from_dict(self.model_dump())  # ValueError -> 422 naming the field
        return self

    def to_core(self) -> Target:
        """The validated core Target."""
        assert self._core is not None
        return self._core


MAX_IK_ITERATIONS = 40_000
"""Most solver iterations one IK solve may spend over all its starts (the defaults spend
5000 x 7 = 35,000 at worst)."""


class IKOptionsIn(StrictModel):
    """Solver settings; omitted fields keep the core defaults."""

    tolerance: float | None = Field(
        default=None,
        gt=0,
        le=1000,
        allow_inf_nan=False,
        description="Stop when sqrt((e_p/1 mm)^2 + (e_o/1 deg)^2) < tolerance (default 0.01).",
    )
    max_iterations: int | None = Field(
        default=None, ge=1, le=20_000, description="Iteration cap per start (default 5000)."
    )
    dls_epsilon: float | None = Field(
        default=None,
        gt=0,
        le=10,
        allow_inf_nan=False,
        description="Chiaverini singular-region size (default 0.05).",
    )
    dls_lambda_max: float | None = Field(
        default=None,
        ge=0,
        le=10,
        allow_inf_nan=False,
        description="Chiaverini maximum damping (default 0.05).",
    )
    dls_fixed_lambda: float | None = Field(
        default=None,
        ge=0,
        le=10,
        allow_inf_nan=False,
        description="Damping of 'dls_fixed' (default 0.5).",
    )
    trust_radius: float | None = Field(
        default=None,
        gt=0,
        le=1,
        allow_inf_nan=False,
        description="Largest tendon change per iteration (m) (default 0.02).",
    )
    restarts: int | None = Field(
        default=None,
        ge=0,
        le=16,
        description="Extra starts tried when the first does not converge (default 6).",
    )
    position_weight: float | None = Field(
        default=None,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="Cost 1 position weight w_p; w_p + w_o must be 1 (default 0.5).",
    )
    orientation_weight: float | None = Field(
        default=None,
        ge=0,
        le=1,
        allow_inf_nan=False,
        description="Cost 1 orientation weight w_o; w_p + w_o must be 1 (default 0.5).",
    )
    stall_iterations: int | None = Field(
        default=None,
        ge=1,
        le=1000,
        description="Stop as unreachable after this many iterations without progress (default 25).",
    )
    first_guess: Literal["initial", "table"] | None = Field(
        default=None,
        description="Where the first start begins: 'initial' (initial_tendons, else a straight "
        "arm; the default) or 'table' (the tendons of the nearest tip in a fixed table of "
        "sampled configurations: the first start converges far more often, fewer restarts).",
    )

    _core: IKOptions | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _valid_options(self) -> IKOptionsIn:
        options = options_from_dict(self.model_dump())  # ValueError (e.g. weights) -> 422
        work = options.max_iterations * (1 + options.restarts)
        if work > MAX_IK_ITERATIONS:
            raise ValueError(
                f"max_iterations x (1 + restarts) = {options.max_iterations} x "
                f"{1 + options.restarts} = {work} iterations; at most {MAX_IK_ITERATIONS}"
            )
        self._core = options
        return self

    def to_core(self) -> IKOptions:
        """The validated core IKOptions (omitted fields at their defaults)."""
        assert self._core is not None
        return self._core


class IKRequest(StrictModel):
    """POST /api/v1/ik."""

    target: TargetIn = Field(description="The desired tip pose.")
    method: Method = Field(default="cost3", description=METHOD_DESCRIPTION)
    initial_tendons: Tendons | None = Field(
        default=None, description="Start tendons (N, 3) (m); default a straight arm."
    )
    options: IKOptionsIn | None = Field(default=None, description="Solver settings.")


class TipPose(BaseModel):
    """A tip pose in the robot base frame."""

    position: list[float] = Field(description="Tip position [x, y, z] (m).")
    rotation: list[list[float]] = Field(description="Tip rotation (3x3, rows).")


class ArcOut(BaseModel):
    """Constant-curvature arc of one module."""

    length: float = Field(description="Arc length S (m).")
    theta: float = Field(description="Bending angle (rad).")
    phi: float = Field(description="Bending direction (rad).")


class IKResponse(BaseModel):
    """An IK solution; unreachable targets return the best effort."""

    tendons: list[list[float]] = Field(description="Tendon extensions (N, 3) (m).")
    status: Status = Field(
        description="'converged', 'unreachable' (best effort) or 'failed' (numerical trouble)."
    )
    position_error: float | None = Field(
        description="|p_desired - p| (m); null if the solver failed numerically."
    )
    orientation_error: float | None = Field(
        description="Angle to the desired orientation, or between tip axis and desired axis "
        "(rad); 0 for position targets; null if the solver failed numerically."
    )
    iterations: int = Field(description="Solver iterations over all starts.")
    solve_time: float = Field(description="Solver wall time (s).")
    method: Method = Field(description="The method that produced it.")
    tip: TipPose = Field(description="Achieved tip pose.")
    arcs: list[ArcOut] = Field(description="Arc parameters per module.")

    @classmethod
    def from_solution(cls, solution: IKSolution) -> IKResponse:
        """The answer for a core solution; non-finite errors (a numerical failure) are null."""
        T = solution.T_base_tip
        return cls(
            tendons=solution.tendons.tolist(),
            status=solution.status,
            position_error=finite_or_none(solution.position_error),
            orientation_error=finite_or_none(solution.orientation_error),
            iterations=solution.iterations,
            solve_time=solution.solve_time,
            method=solution.method,
            tip=TipPose(position=T[:3, 3].tolist(), rotation=T[:3, :3].tolist()),
            arcs=[ArcOut(length=s, theta=t, phi=p) for s, t, p in solution.arcs.tolist()],
        )


class FKRequest(StrictModel):
    """POST /api/v1/fk."""

    tendons: Tendons = Field(
        description="Tendon extensions beyond L0 (m): rows per module (N, 3), base to tip, "
        "or the same flat (3N,)."
    )
    points_per_module: int = Field(
        default=10, ge=1, le=200, description="Backbone samples per module."
    )

    @field_validator("tendons", mode="before")
    @classmethod
    def _rows_from_flat(cls, value: object) -> object:
        """Accept the flat (3N,) form the robot accepts: [l11, l12, l13, l21, ...]."""
        if (
            isinstance(value, list)
            and value
            and len(value) % 3 == 0
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
        ):
            return [value[i : i + 3] for i in range(0, len(value), 3)]
        return value


class FKResponse(BaseModel):
    """Forward kinematics of a tendon configuration."""

    tip: TipPose = Field(description="Tip pose T_base_tip.")
    arcs: list[ArcOut] = Field(description="Arc parameters per module, base to tip.")
    backbone: list[list[float]] = Field(
        description="Backbone points [x, y, z] (m), base to tip (N * points_per_module + 1)."
    )


class TrajectoryRequest(StrictModel):
    """POST /api/v1/ik/trajectory."""

    targets: list[TargetIn] = Field(
        min_length=1,
        max_length=MAX_TARGETS,
        description=f"Tip targets per step, all of one kind (at most {MAX_TARGETS}).",
    )
    method: Method = Field(default="cost3", description=METHOD_DESCRIPTION)
    mode: Literal["stepwise", "whole"] = Field(
        default="stepwise",
        description="'stepwise': each step warm-started from the previous (as in the paper); "
        "'whole': then minimize the sum of squared tendon changes over all steps.",
    )
    initial_tendons: Tendons | None = Field(
        default=None, description="Tendons before the first step (N, 3) (m); default straight."
    )
    options: IKOptionsIn | None = Field(default=None, description="Solver settings.")


class TrajectoryResponse(BaseModel):
    """Per-step IK results of a trajectory."""

    tendons: list[list[list[float]]] = Field(description="Tendons per step (K, N, 3) (m).")
    tip_positions: list[list[float]] = Field(description="Achieved tip position per step (m).")
    position_errors: list[float | None] = Field(description="Position error per step (m).")
    orientation_errors: list[float | None] = Field(description="Orientation error per step (rad).")
    statuses: list[Status] = Field(description="Status per step.")
    iterations: list[int] = Field(description="Solver iterations per step.")
    status: Status = Field(
        description="'converged' if every step converged, else 'failed' if any failed, "
        "else 'unreachable'."
    )
    smoothness: float = Field(
        description="Sum of |tendon change| over all steps from the initial tendons (m)."
    )
    solve_time_per_step: list[float] = Field(description="Wall time per step (s).")
    total_time: float = Field(description="Wall time of the whole solve (s).")
    mode: Literal["stepwise", "whole"]
    method: Method
