"""Job kind ``workspace``: the reachable workspace of many samples, chunked, as voxels.

Each chunk samples its own configurations (seed = (params seed, chunk index), so a job gives the
same voxels on the local pool, on Dask and after a resume) and tallies them into the robot's
voxel grid; the chunks' tallies merge into occupied voxels with their best dexterity and shell
flags. Exports: NPZ arrays, a PLY point cloud and a PNG projection.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.jobs._csv import csv_text
from app.jobs.array_result import NPZ_MEDIA_TYPE
from app.jobs.kind import ChunkResult, JsonJobKind, Payload
from app.schemas.workspace import CHUNK_SAMPLES, WorkspaceJobParams, WorkspaceJobResult
from app.workspace import voxel_result, workspace_npz, workspace_ply, workspace_png
from core import Robot
from core.workspace import VoxelGrid, VoxelTally, path_placements, sample_workspace


def _plan_workspace(robot: Robot, params: dict[str, Any]) -> list[Payload]:
    total = int(params["samples"])
    common = {k: params.get(k) for k in ("target", "axis", "axis_tolerance", "seed", "voxel_size")}
    return [
        {**common, "index": i, "samples": min(CHUNK_SAMPLES, total - start)}
        for i, start in enumerate(range(0, total, CHUNK_SAMPLES))
    ]


def _run_workspace(robot: Robot, payload: Payload, carry: ChunkResult | None) -> ChunkResult:
    found = sample_workspace(
        robot,
        target=payload["target"],
        samples=int(payload["samples"]),
        axis=payload.get("axis"),
        axis_tolerance=float(payload["axis_tolerance"]),
        seed=(int(payload["seed"]), int(payload["index"])),
    )
    grid = VoxelGrid.for_robot(robot, voxel_size=float(payload["voxel_size"]))
    tally = VoxelTally.of_points(grid, found.positions, found.dexterity)
    return {
        "samples": found.samples,
        "candidates": found.candidates,
        "reachable": len(found.positions),
        "axis": None if found.axis is None else found.axis.tolist(),
        "flat": tally.flat.tolist(),
        "count": tally.count.tolist(),
        "dexterity": np.round(tally.dexterity, 6).tolist(),
    }


def _combine_workspace(
    robot: Robot, params: dict[str, Any], chunks: list[ChunkResult]
) -> dict[str, Any]:
    grid = VoxelGrid.for_robot(robot, voxel_size=float(params["voxel_size"]))
    tallies = [
        VoxelTally(
            grid=grid,
            flat=np.asarray(c["flat"], dtype=np.int64),
            count=np.asarray(c["count"], dtype=np.int64),
            dexterity=np.asarray(c["dexterity"], dtype=float),
        )
        for c in chunks
    ]
    merged = VoxelTally.merged(grid, tallies)
    result = voxel_result(
        merged.voxels(),
        target=params["target"],
        axis=chunks[0]["axis"] if chunks else None,
        samples=sum(c["samples"] for c in chunks),
        candidates=sum(c["candidates"] for c in chunks),
        reachable=sum(c["reachable"] for c in chunks),
    )
    if params.get("path") is not None:
        placed = path_placements(grid, merged.flat, params["path"])
        result["path_placements"] = np.round(placed.translations, 6).tolist()
    return result


def _workspace_csv(result: dict[str, Any]) -> str:
    rows = [
        [*p, d, n, int(s)]
        for p, d, n, s in zip(
            result["points"], result["dexterity"], result["count"], result["shell"], strict=True
        )
    ]
    return csv_text(["x", "y", "z", "dexterity", "count", "shell"], rows)


WORKSPACE = JsonJobKind(
    name="workspace",
    description="The reachable workspace for a target kind ('position' or 'axis') from many "
    "samples, as voxels with their best dexterity; with a 'path', also the translations of "
    "it that keep all of it in reachable voxels; NPZ, PLY and a PNG projection at "
    "/result?format=npz|ply|png.",
    params_model=WorkspaceJobParams,
    result_model=WorkspaceJobResult,
    plan=_plan_workspace,
    run_chunk=_run_workspace,
    combine=_combine_workspace,
    to_csv=_workspace_csv,
    render_png=workspace_png,
    exports={
        "npz": (NPZ_MEDIA_TYPE, workspace_npz),
        "ply": ("application/octet-stream", workspace_ply),
    },
)
