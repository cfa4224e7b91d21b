"""GET /api/v1/robot: the loaded robot."""

from __future__ import annotations

from fastapi import APIRouter

from app.http.context import ApiContext, Context
from app.schemas import RobotOut
from core import robot_to_dict


def build_router(context: ApiContext) -> APIRouter:
    """The robot route."""
    router = APIRouter(tags=["robot"])

    @router.get("/robot", response_model=RobotOut, summary="The loaded robot")
    async def get_robot(ctx: Context) -> RobotOut:
        """The robot the server plans for: modules base to tip, actuation (SI units)."""
        robot = ctx.robot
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

    return router
