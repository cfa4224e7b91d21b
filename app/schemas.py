"""The JSON contract of /api/v1 as pydantic models (SI units), shared by the REST API, the
batch jobs and the CLI.

Field names are the public contract of ``/api/v1``; limits are enforced here so invalid input
is a 422 naming the field and the limit.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, model_validator

from core import Target

MAX_TARGETS = 10_000
"""Most targets in one trajectory, batch or sweep."""

MAX_MODULES = 64

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-100.0, le=100.0)]
Vector3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
MatrixEntry = Annotated[float, Field(allow_inf_nan=False, ge=-1.5, le=1.5)]
Matrix3 = Annotated[
    list[Annotated[list[MatrixEntry], Field(min_length=3, max_length=3)]],
    Field(min_length=3, max_length=3),
]
TendonRow = Annotated[
    list[FiniteFloat],
    Field(min_length=3, max_length=3, description="Tendon extensions l1, l2, l3 of a module (m)."),
]
Tendons = Annotated[
    list[TendonRow],
    Field(
        min_length=1,
        max_length=MAX_MODULES,
        description="Tendon extensions beyond L0 per module, base to tip, shape (N, 3) (m).",
    ),
]
Method = Literal["dls", "dls_fixed", "cost1", "cost2", "cost3"]
Status = Literal["converged", "unreachable", "failed"]

METHOD_DESCRIPTION = (
    "IK method: 'dls' (damped least squares, Chiaverini variable damping), 'dls_fixed' "
    "(fixed damping), 'cost1' (weighted pose error), 'cost2' (curvature, pose equality), "
    "'cost3' (smallest tendon change, pose equality; the seed's choice)."
)


class StrictModel(BaseModel):
    """Rejects unknown fields so typos fail loudly."""

    model_config = ConfigDict(extra="forbid")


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
        from app.ik_service import target_from_dict

        self._core = target_from_dict(self.model_dump())  # ValueError -> 422 naming the field
        return self

    def to_core(self) -> Target:
        """The validated core Target."""
        assert self._core is not None
        return self._core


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

    @model_validator(mode="after")
    def _valid_options(self) -> IKOptionsIn:
        from app.ik_service import options_from_dict

        options_from_dict(self.model_dump())  # ValueError (e.g. weights) -> 422
        return self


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


class FKRequest(StrictModel):
    """POST /api/v1/fk."""

    tendons: Tendons
    points_per_module: int = Field(
        default=10, ge=1, le=200, description="Backbone samples per module."
    )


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
        description="'stepwise': each step warm-started from the previous (the seed); "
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


class ModuleOut(BaseModel):
    """One origami module."""

    min_length: float = Field(description="Fully compressed length L0 (m).")
    max_length: float = Field(description="Fully extended length Lmax (m).")
    radius: float = Field(description="Tendon circle radius r (m).")
    mass: float = Field(description="Mass (kg).")
    axial_stiffness: float = Field(description="Axial stiffness (N/m).")
    torsional_stiffness: float = Field(description="Torsional stiffness (N·m/rad).")
    max_extension: float = Field(description="Largest tendon extension Lmax - L0 (m).")
    max_bend: float = Field(description="Largest bending angle (rad).")


class ActuationOut(BaseModel):
    """Motor, spool and encoder parameters shared by every tendon."""

    spool_radius: float = Field(description="Spool radius (m).")
    counts_per_revolution: int = Field(description="Encoder counts per spool revolution.")
    max_tendon_speed: float = Field(description="Tendon speed limit (m/s).")
    max_tendon_acceleration: float = Field(description="Tendon acceleration limit (m/s^2).")
    motor_time_constant: float = Field(description="Position-loop lag (s).")
    metres_per_count: float = Field(description="Tendon travel per encoder count (m).")


class RobotOut(BaseModel):
    """The loaded robot."""

    name: str
    mounting: Literal["upright", "hanging"] = Field(
        description="'upright' (base on the ground) or 'hanging' (base on the ceiling)."
    )
    n_modules: int
    n_tendons: int
    max_reach: float = Field(description="Length of the fully extended straight arm (m).")
    modules: list[ModuleOut] = Field(description="Modules, base to tip.")
    actuation: ActuationOut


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


class ErrorMessage(BaseModel):
    """An error that is not a validation error."""

    detail: str = Field(description="What went wrong.")
