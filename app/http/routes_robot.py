"""GET /api/v1/robot: the loaded robot."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from app.http.context import ApiContext
from app.schemas.robot import RobotOut
from core import Robot, robot_to_dict


def robot_out(robot: Robot) -> RobotOut:
    """What ``GET /robot`` answers for ``robot``: modules base to tip, actuation (SI units)."""
    data = robot_to_dict(robot)
    for out, module in zip(data["modules"], robot.modules, strict=True):
        out["max_extension"] = module.max_extension
        out["max_bend"] = module.max_bend
    data["actuation"]["metres_per_count"] = robot.actuation.metres_per_count
    return RobotOut(
        **data,
        n_modules=robot.n_modules,
        n_tendons=robot.n_tendons,
        max_reach=robot.max_reach,
    )


def build_router(context: ApiContext) -> APIRouter:
    """The robot route; its answer is encoded once, as the API's robot never changes."""
    router = APIRouter(tags=["robot"])
    body = robot_out(context.robot).model_dump_json().encode()

    @router.get("/robot", response_model=RobotOut, summary="The loaded robot")
    async def get_robot() -> Response:
        """The robot the server plans for: modules base to tip, actuation (SI units)."""
        return Response(body, media_type="application/json")

    return router
