"""POST /api/v1/fk, /api/v1/ik and /api/v1/ik/trajectory.

Their bodies are validated in a compute worker, not by FastAPI on the event loop: validating
and checking 10,000 trajectory targets takes about 0.6 s of CPU, which every other route
waited for, and under load the validation of many small ``/ik`` and ``/fk`` bodies was a fifth
of the event loop's work. The errors are the same 422 answers.
"""

from __future__ import annotations

import json
from typing import Any, TypeVar

import numpy as np
from fastapi import APIRouter, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import Response
from pydantic import BaseModel, ValidationError

from app.http.compute_worker import encode_json
from app.http.context import ApiContext, Context
from app.http.errors import invalid
from app.ik.single import solve_request
from app.ik.trajectories import solve_trajectory_request
from app.schemas.ik import (
    FKRequest,
    FKResponse,
    IKRequest,
    IKResponse,
    TrajectoryRequest,
    TrajectoryResponse,
)
from core import Robot, arc_parameters, backbone_points, forward_kinematics
from core.errors import InvalidInput


def checked_tendons(robot: Robot, tendons: Any, field: str) -> np.ndarray:
    """Tendons validated against the robot's shape and bounds, or a 422 naming ``field``."""
    try:
        return robot.check_tendons(tendons, name=field)
    except ValueError as exc:
        invalid(("body", field), str(exc))


def build_router(context: ApiContext) -> APIRouter:
    """The kinematics routes."""
    router = APIRouter(tags=["kinematics"])

    @router.post(
        "/fk",
        response_model=FKResponse,
        summary="Forward kinematics",
        openapi_extra=json_body(FKRequest),
    )
    async def fk(request: Request, ctx: Context) -> Response:
        """Tip pose, arcs and backbone of a tendon configuration (m, rad, base frame)."""
        body = await request.body()
        return await ctx.compute.run_json(FKResponse, fk_body, ctx.robot, body)

    @router.post(
        "/ik",
        response_model=IKResponse,
        summary="Inverse kinematics of one target",
        openapi_extra=json_body(IKRequest),
    )
    async def ik(request: Request, ctx: Context) -> Response:
        """Tendons that put the tip on the target. Unreachable targets answer 200 with
        status "unreachable" and the best effort."""
        body = await request.body()
        return await ctx.compute.run_json(IKResponse, ik_body, ctx.robot, body)

    @router.post(
        "/ik/trajectory",
        response_model=TrajectoryResponse,
        summary="IK of a trajectory",
        openapi_extra=json_body(TrajectoryRequest),
    )
    async def ik_trajectory(request: Request, ctx: Context) -> Response:
        """Tendons per step through targets of one kind (at most 10,000), with errors,
        smoothness and solve time per step. For long ones submit an ik_trajectory job."""
        body = await request.body()
        return await ctx.compute.run_json(
            TrajectoryResponse, solve_trajectory_body, ctx.robot, body
        )

    return router


BODY_MODELS: list[type[BaseModel]] = [FKRequest, IKRequest, TrajectoryRequest]
"""Request bodies validated in a compute worker; the API documents them as components."""


def json_body(model: type[BaseModel]) -> dict[str, Any]:
    """``openapi_extra`` of a route that reads ``model`` from its raw JSON body itself."""
    ref = {"$ref": f"#/components/schemas/{model.__name__}"}
    invalid_body = {"$ref": "#/components/schemas/HTTPValidationError"}
    return {
        "requestBody": {"required": True, "content": {"application/json": {"schema": ref}}},
        "responses": {
            "422": {
                "description": "Validation Error",
                "content": {"application/json": {"schema": invalid_body}},
            }
        },
    }


ModelT = TypeVar("ModelT", bound=BaseModel)


def parsed_body(model: type[ModelT], body: bytes) -> ModelT:
    """A raw JSON request body validated against ``model``.

    Raises:
        RequestValidationError: The same 422 FastAPI answers for the body, naming the field.
    """
    if not body:
        raise RequestValidationError(
            [{"loc": ("body",), "msg": "Field required", "type": "missing", "input": None}]
        )
    try:
        return model.model_validate_json(body)
    except ValidationError as exc:
        raise RequestValidationError(_body_errors(exc)) from None


def fk_body(robot: Robot, body: bytes) -> dict[str, Any]:
    """An FK request's raw JSON body validated, checked and computed (compute worker)."""
    request = parsed_body(FKRequest, body)
    tendons = checked_tendons(robot, request.tendons, "tendons")
    T = forward_kinematics(robot, tendons)
    arcs = arc_parameters(robot, tendons)
    points = backbone_points(robot, tendons, points_per_module=request.points_per_module)
    return {
        "tip": {"position": T[:3, 3].tolist(), "rotation": T[:3, :3].tolist()},
        "arcs": [{"length": a[0], "theta": a[1], "phi": a[2]} for a in arcs.tolist()],
        "backbone": points.tolist(),
    }


def ik_body(robot: Robot, body: bytes) -> IKResponse:
    """An IK request's raw JSON body validated, checked and solved (compute worker)."""
    request = parsed_body(IKRequest, body)
    try:
        return solve_request(robot, request)
    except InvalidInput as exc:
        invalid(("body", exc.root) if exc.root == "initial_tendons" else ("body",), str(exc))
    except ValueError as exc:  # input only the solver could judge
        invalid(("body",), str(exc))


def warm_up_ik(robot: Robot) -> None:
    """A ``/ik`` of a pose of ``robot`` (cost3, position and axis) run as the route runs it in a
    compute worker, its answer dropped: the kernels and models it needs are loaded."""
    tip = forward_kinematics(robot, robot.straight_tendons(extension=0.03))
    target = {"position": tip[:3, 3].tolist(), "axis": tip[:3, 2].tolist()}
    body = json.dumps({"target": target, "method": "cost3"}).encode()
    encode_json(IKResponse, ik_body, (robot, body), {})


def solve_trajectory_body(robot: Robot, body: bytes) -> TrajectoryResponse:
    """A trajectory request's raw JSON body validated, checked and solved (compute worker).

    Raises:
        RequestValidationError: Bad input (a 422 naming the field, as FastAPI would answer).
    """
    request = parsed_body(TrajectoryRequest, body)
    try:
        return solve_trajectory_request(robot, request)
    except InvalidInput as exc:
        if exc.root in ("targets", "initial_tendons"):
            invalid(("body", exc.root), str(exc))
        invalid(("body",), str(exc))
    except ValueError as exc:  # input only the solver could judge
        invalid(("body",), str(exc))


def _body_errors(exc: ValidationError) -> list[dict[str, Any]]:
    """pydantic's errors located under ``body`` as FastAPI locates them, in plain data."""
    errors: list[dict[str, Any]] = []
    for detail in exc.errors(include_url=False):
        error: dict[str, Any] = {**detail, "loc": ("body", *detail["loc"])}
        if "ctx" in detail:
            error["ctx"] = {
                k: v if isinstance(v, (int, float, str)) else str(v)
                for k, v in detail["ctx"].items()
            }
        errors.append(error)
    return errors
