"""POST /api/v1/fk, /api/v1/ik and /api/v1/ik/trajectory."""

from __future__ import annotations

import functools
from typing import Any

import numpy as np
from fastapi import APIRouter
from starlette.concurrency import run_in_threadpool

from app.http.context import ApiContext, Context
from app.http.errors import invalid
from app.schemas import (
    FKRequest,
    FKResponse,
    IKRequest,
    IKResponse,
    TrajectoryRequest,
    TrajectoryResponse,
)
from app.schemas.ik_results import (
    check_trajectory,
    options_from_dict,
    solution_to_dict,
    solve_trajectory_dict,
)
from core import Robot, arc_parameters, backbone_points, forward_kinematics, solve_ik


def checked_tendons(robot: Robot, tendons: Any, field: str) -> np.ndarray:
    """Tendons validated against the robot's shape and bounds, or a 422 naming ``field``."""
    try:
        return robot.check_tendons(tendons, name=field)
    except ValueError as exc:
        invalid(("body", field), str(exc))


def build_router(context: ApiContext) -> APIRouter:
    """The kinematics routes."""
    router = APIRouter(tags=["kinematics"])
    compiled: set[tuple[str, str]] = set()

    @router.post("/fk", response_model=FKResponse, summary="Forward kinematics")
    async def fk(body: FKRequest, ctx: Context) -> dict[str, Any]:
        """Tip pose, arcs and backbone of a tendon configuration (m, rad, base frame)."""
        robot = ctx.robot
        tendons = checked_tendons(robot, body.tendons, "tendons")
        T = forward_kinematics(robot, tendons)
        arcs = arc_parameters(robot, tendons)
        points = backbone_points(robot, tendons, points_per_module=body.points_per_module)
        return {
            "tip": {"position": T[:3, 3].tolist(), "rotation": T[:3, :3].tolist()},
            "arcs": [{"length": a[0], "theta": a[1], "phi": a[2]} for a in arcs.tolist()],
            "backbone": points.tolist(),
        }

    @router.post("/ik", response_model=IKResponse, summary="Inverse kinematics of one target")
    async def ik(body: IKRequest, ctx: Context) -> dict[str, Any]:
        """Tendons that put the tip on the target. Unreachable targets answer 200 with
        status "unreachable" and the best effort."""
        # Solved on the event loop: a warm-started solve takes well under a millisecond, less
        # than a hop to the thread pool and back (latency goal p50 <= 2 ms).
        robot = ctx.robot
        initial = None
        if body.initial_tendons is not None:
            initial = checked_tendons(robot, body.initial_tendons, "initial_tendons")
        options = options_from_dict(body.options.model_dump() if body.options else None)
        target = body.target.to_core()
        solve = functools.partial(
            solve_ik, robot, target, method=body.method, initial=initial, options=options
        )
        key = (target.kind, body.method)
        try:
            if key in compiled:
                return solution_to_dict(solve())
            # The first solve of a (target kind, method) JIT-compiles for a second or two: do
            # it off the event loop so other requests keep being served.
            solution = await run_in_threadpool(solve)
        except ValueError as exc:  # input only the solver could judge
            invalid(("body",), str(exc))
        compiled.add(key)
        return solution_to_dict(solution)

    @router.post("/ik/trajectory", response_model=TrajectoryResponse, summary="IK of a trajectory")
    def ik_trajectory(body: TrajectoryRequest, ctx: Context) -> dict[str, Any]:
        """Tendons per step through targets of one kind (at most 10,000), with errors,
        smoothness and solve time per step. For long ones submit an ik_trajectory job."""
        request = body.model_dump()
        try:
            check_trajectory(ctx.robot, request)
        except ValueError as exc:
            field = str(exc).split(":", 1)[0].split("[", 1)[0]
            invalid(("body", field), str(exc))
        try:
            return solve_trajectory_dict(ctx.robot, request)
        except ValueError as exc:
            invalid(("body",), str(exc))

    return router
