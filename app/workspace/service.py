"""Workspace answers in their JSON form: the synchronous sample (``POST /workspace``) and the
voxel result of a job (base frame, m)."""

from __future__ import annotations

from typing import Any

import numpy as np

from app.schemas.workspace import WorkspaceRequest
from core import Robot
from core.workspace import VoxelGrid, Voxels, VoxelTally, path_placements, sample_workspace


def run_workspace(robot: Robot, request: WorkspaceRequest) -> dict[str, Any]:
    """What ``POST /workspace`` answers to ``request`` (with a ``path``, also its placements:
    :class:`~app.schemas.workspace.WorkspacePathResponse`)."""
    found = sample_workspace(
        robot,
        target=request.target,
        samples=request.samples,
        axis=request.axis,
        axis_tolerance=request.axis_tolerance,
        seed=request.seed,
    )
    out: dict[str, Any] = {
        "target": found.target,
        "axis": None if found.axis is None else found.axis.tolist(),
        "points": np.round(found.positions, 7).tolist(),
        "dexterity": np.round(found.dexterity, 6).tolist(),
        "samples": found.samples,
        "candidates": found.candidates,
    }
    if request.path is not None:
        grid = VoxelGrid.for_robot(robot, voxel_size=request.path_voxel_size)
        tally = VoxelTally.of_points(grid, found.positions, found.dexterity)
        placed = path_placements(grid, tally.flat, request.path)
        out["path_placements"] = np.round(placed.translations, 6).tolist()
        out["path_voxel_size"] = grid.voxel_size
        out["reachable_voxels"] = len(tally.flat)
    return out


def voxel_result(
    voxels: Voxels,
    *,
    target: str,
    axis: list[float] | None,
    samples: int,
    candidates: int,
    reachable: int,
) -> dict[str, Any]:
    """A ``workspace`` job's result (:class:`WorkspaceJobResult`) from its merged voxels."""
    return {
        "target": target,
        "axis": axis,
        "samples": int(samples),
        "candidates": int(candidates),
        "reachable": int(reachable),
        "voxel_size": voxels.voxel_size,
        "volume": voxels.volume,
        "points": np.round(voxels.centres, 6).tolist(),
        "dexterity": np.round(voxels.dexterity, 5).tolist(),
        "count": voxels.count.tolist(),
        "shell": voxels.shell.tolist(),
    }
