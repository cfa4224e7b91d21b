"""POST /api/v1/workspace: where the tip reaches for a target kind (small, synchronous)."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from app.http.context import ApiContext
from app.http.errors import invalid_input
from app.schemas.workspace import WorkspacePathResponse, WorkspaceRequest, WorkspaceResponse
from app.workspace import run_workspace
from core.errors import InvalidInput


def build_router(context: ApiContext) -> APIRouter:
    """The workspace route."""
    router = APIRouter(tags=["workspace"])
    robot = context.robot

    @router.post(
        "/workspace",
        response_model=WorkspaceResponse | WorkspacePathResponse,
        summary="Reachable workspace",
    )
    async def workspace(body: WorkspaceRequest) -> Response:
        """Tip positions reachable with in-bound tendons (target 'position'), or with the tip
        axis along ``axis`` (target 'axis', each verified by IK), from ``samples`` random
        configurations, with a dexterity per point (base frame, m). With a ``path``, also
        ``path_placements``: the translations of the path that keep all of it reachable. For
        more samples, voxels and PLY/NPZ/PNG files submit a ``workspace`` job."""
        model = WorkspaceResponse if body.path is None else WorkspacePathResponse
        try:
            return await context.compute.run_json(model, run_workspace, robot, body)
        except InvalidInput as exc:
            invalid_input(
                exc,
                known=("target", "axis", "samples", "axis_tolerance", "seed", "path"),
                default="path",
            )

    return router
