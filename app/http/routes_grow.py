"""POST /grow, POST /plan, GET /scenes, GET /scenes/{name} (mounted under /api/v1).

Grow-to-shape along a path of constant-curvature arcs (the paper's "Grow-to-shape algorithm"),
insertion planning in a scene, and the scene files. SI units: m, 1/m, rad, s. ``?format=csv``
answers a growth or plan as the CSV of its steps (:func:`app.grow.exports.growth_to_csv`, the
studio's "Growth CSV" download too).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from fastapi import APIRouter, HTTPException, Path, Query
from fastapi.responses import PlainTextResponse, Response

from app.grow import run_grow, run_plan, scene_to_dict
from app.grow.exports import service_csv
from app.http.context import ApiContext
from app.http.errors import invalid, invalid_input
from app.scenes import load_scene, scene_names
from app.schemas.grow import GrowRequest, GrowResponse, InsertionPlanRequest
from core.errors import InvalidInput, SceneNotFound

SCENE_NAME_MAX = 64
"""Longest scene name (as in ``InsertionPlanRequest.scene``); longer ones answer 422."""
ExportFormat = Annotated[Literal["json", "csv"], Query(description="json or csv")]
_CSV_ANSWER: dict[int | str, dict[str, Any]] = {
    200: {
        "content": {"application/json": {}, "text/csv": {"schema": {"type": "string"}}},
        "description": "The answer as JSON, or as CSV of its steps (stage, errors, clearance, "
        "tendons; m).",
    }
}


def build_router(context: ApiContext) -> APIRouter:
    """The grow-to-shape routes: growth along a path, insertion planning, the scene files."""
    router = APIRouter(tags=["grow"])
    robot = context.robot

    @router.post(
        "/grow",
        response_model=GrowResponse,
        summary="Grow-to-shape along a path",
        responses=_CSV_ANSWER,
    )
    async def grow(body: GrowRequest, format: ExportFormat = "json") -> Response:
        """Per growth step: module arcs, tendons, tip and path errors (m), solve time (s).

        Give ``path`` (arcs), or ``points``: a centreline from the arm's base (base frame, m),
        fitted with arcs first (the fit is in ``fit``; refused naming ``points`` when the
        modules cannot bend or reach as it asks)."""
        try:
            if format == "csv":
                text = await context.compute.run(service_csv, run_grow, robot, body)
                return PlainTextResponse(text, media_type="text/csv")
            return await context.compute.run_json(GrowResponse, run_grow, robot, body)
        except InvalidInput as exc:
            invalid_input(
                exc,
                known=(
                    "path",
                    "points",
                    "limits",
                    "bounds",
                    "min_module_length",
                    "base_stage",
                    "steps",
                ),
                default="path" if body.path is not None else "points",
            )

    not_found: dict[int | str, dict[str, Any]] = {404: {"description": "No scene of that name."}}

    @router.post(
        "/plan",
        summary="Plan a collision-free insertion in a scene",
        responses={**not_found, **_CSV_ANSWER},
    )
    async def plan(body: InsertionPlanRequest, format: ExportFormat = "json") -> Any:
        """Path of arcs to the goal, growth along it, clearance and collisions per step."""
        if body.approach is not None and math.hypot(*body.approach) < 1e-9:
            invalid(("body", "approach"), "must be a non-zero direction")
        try:
            if format == "csv":
                text = await context.compute.run(service_csv, run_plan, robot, body)
                return PlainTextResponse(text, media_type="text/csv")
            return await context.compute.run(run_plan, robot, body)
        except SceneNotFound as exc:
            raise HTTPException(status_code=404, detail=str(exc)) from exc
        except InvalidInput as exc:
            invalid_input(exc, known=("goal",), default="scene")

    @router.get("/scenes", summary="Scene names")
    def scenes() -> dict[str, list[str]]:
        """Names of the scene files."""
        return {"scenes": scene_names()}

    @router.get("/scenes/{name}", summary="One scene", responses=not_found)
    def scene(name: Annotated[str, Path(max_length=SCENE_NAME_MAX)]) -> dict[str, Any]:
        """The validated scene: base, obstacles (walls as boxes), objects, path, goal, canvas."""
        try:
            return scene_to_dict(load_scene(name))
        except SceneNotFound as exc:
            raise HTTPException(status_code=404, detail=str(exc)) from exc
        except InvalidInput as exc:
            raise HTTPException(status_code=500, detail=str(exc)) from exc

    return router
