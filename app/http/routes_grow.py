"""POST /grow, POST /plan, GET /scenes, GET /scenes/{name} (mounted under /api/v1).

Grow-to-shape along a path of constant-curvature arcs (seed "Grow-to-shape algorithm"),
insertion planning in a scene, and the scene files. SI units: m, 1/m, rad, s.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Depends, HTTPException, Request
from pydantic import Field

from app.grow_service import run_grow, run_plan, scene_to_dict
from app.http.errors import invalid
from app.scenes import load_scene, scene_names
from app.schemas import StrictModel
from core import Robot

MAX_ARCS = 32
MAX_STEPS = 1000


def get_robot(request: Request) -> Robot:
    """FastAPI dependency: the robot (``app.state.robot``, else ``app.state.context.robot``)."""
    robot = getattr(request.app.state, "robot", None)
    if robot is None:
        robot = request.app.state.context.robot
    return robot


RobotDep = Annotated[Robot, Depends(get_robot)]


class ArcIn(StrictModel):
    """One desired arc."""

    length: float = Field(gt=0.0, le=5.0, description="Arc length S (m)")
    curvature: float = Field(ge=0.0, le=200.0, description="Curvature K (1/m)")
    direction: float = Field(
        default=0.0, ge=-4 * math.pi, le=4 * math.pi, description="Bending direction Phi (rad)"
    )


class GrowRequest(StrictModel):
    """A grow-to-shape problem."""

    path: list[ArcIn] = Field(min_length=1, max_length=MAX_ARCS)
    method: Literal["heuristic", "full", "selective"] = "heuristic"
    bounds: Literal["physical", "seed"] = Field(
        default="physical",
        description="'physical': tendon bounds; 'seed': the seed's K/Phi ranges of the path",
    )
    min_module_length: float | None = Field(
        default=None, gt=0.0, le=1.0, description="Grow a hypothetical robot with this L0 (m)"
    )
    steps: int = Field(default=50, ge=2, le=MAX_STEPS)
    base_stage: float | None = Field(
        default=None, ge=0.0, le=2.0, description="Largest base-stage insertion (m)"
    )
    points_per_module: int = Field(default=10, ge=1, le=50)
    backbones: bool = Field(default=False, description="Include backbone points per step")


class ModuleArcOut(StrictModel):
    length: float
    theta: float
    phi: float


class GrowStepOut(StrictModel):
    modules: list[ModuleArcOut]
    tendons: list[list[float]]
    stage: float
    tip_error: float
    path_error: float
    solve_time: float
    feasible: bool
    backbone: list[list[float]] | None = None


class GrowResponse(StrictModel):
    method: str
    bounds: str
    min_module_length: float
    path: list[ArcIn]
    steps: list[GrowStepOut]


class PlanRequest(StrictModel):
    """An insertion-planning problem in a scene (world frame)."""

    scene: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_-]+$")
    goal: list[float] | None = Field(default=None, min_length=3, max_length=3)
    approach: list[float] | None = Field(default=None, min_length=3, max_length=3)
    method: Literal["heuristic", "full", "selective"] = "full"
    steps: int = Field(default=30, ge=2, le=200)
    margin: float = Field(default=0.01, ge=0.0, le=0.1, description="Required clearance (m)")


def build_router(context: object | None = None) -> APIRouter:
    """The grow-to-shape routes (``context`` is accepted for the API's router factories)."""
    router = APIRouter(tags=["grow"])

    @router.post("/grow", response_model=GrowResponse, summary="Grow-to-shape along a path")
    def grow(body: GrowRequest, robot: RobotDep) -> dict[str, Any]:
        """Per growth step: module arcs, tendons, tip and path errors (m), solve time (s)."""
        try:
            return run_grow(robot, body.model_dump())
        except ValueError as exc:
            field = str(exc).split(":", 1)[0].split("[", 1)[0].strip()
            known = {"path", "min_module_length", "base_stage", "steps"}
            invalid(("body", field if field in known else "path"), str(exc))
            raise

    not_found: dict[int | str, dict[str, Any]] = {404: {"description": "No scene of that name."}}

    @router.post("/plan", summary="Plan a collision-free insertion in a scene", responses=not_found)
    def plan(body: PlanRequest, robot: RobotDep) -> dict[str, Any]:
        """Path of arcs to the goal, growth along it, clearance and collisions per step."""
        if body.approach is not None and math.hypot(*body.approach) < 1e-9:
            invalid(("body", "approach"), "must be a non-zero direction")
        try:
            return run_plan(robot, body.model_dump())
        except KeyError as exc:
            raise HTTPException(status_code=404, detail=str(exc.args[0])) from exc
        except ValueError as exc:
            field = "goal" if str(exc).startswith("goal") else "scene"
            invalid(("body", field), str(exc))
            raise

    @router.get("/scenes", summary="Scene names")
    def scenes() -> dict[str, list[str]]:
        """Names of the scene files."""
        return {"scenes": scene_names()}

    @router.get("/scenes/{name}", summary="One scene", responses=not_found)
    def scene(name: str) -> dict[str, Any]:
        """The validated scene: base, obstacles (walls as boxes), objects, path, goal, canvas."""
        try:
            return scene_to_dict(load_scene(name))
        except KeyError as exc:
            raise HTTPException(status_code=404, detail=str(exc.args[0])) from exc
        except ValueError as exc:
            raise HTTPException(status_code=500, detail=str(exc)) from exc

    return router


router = build_router()
"""The routes, for ``app.include_router(router, prefix="/api/v1")``."""
