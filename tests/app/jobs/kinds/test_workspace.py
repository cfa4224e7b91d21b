"""Job kind ``workspace`` end to end: submitted to a real SQLite store, run in chunks by the real
runner (worker processes, and a real Dask cluster), exported as NPZ, PLY and PNG, and from the
CLI."""

from __future__ import annotations

import io
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from dask_processes import local_dask_cluster

from app.jobs.cli import main
from app.jobs.kinds.workspace import WORKSPACE
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from app.schemas.base import validated
from app.schemas.workspace import CHUNK_SAMPLES, WorkspaceJobParams
from core import Robot, robot_to_dict
from core.workspace import VoxelGrid

pytestmark = pytest.mark.processes

ROBOT = Robot()
SAMPLES = CHUNK_SAMPLES + 20_000
"""Two chunks, the second a partial one."""


def _params(**extra: Any) -> dict[str, Any]:
    raw = {"samples": SAMPLES, "voxel_size": 0.02, **extra}
    return validated(WorkspaceJobParams, raw).model_dump(mode="json")


def _run(store: JobStore, runner: JobRunner, params: dict[str, Any]) -> str:
    job_id = store.submit("workspace", params, robot_to_dict(ROBOT))
    with runner:
        runner.wake()
        deadline = time.monotonic() + 240
        while (record := store.get(job_id)) is not None and record.status not in (
            "done",
            "failed",
            "cancelled",
        ):
            assert time.monotonic() < deadline, "the workspace job did not finish"
            time.sleep(0.05)
    assert record is not None and record.status == "done", record
    return job_id


def test_a_chunked_position_job_gives_voxels_and_its_files(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    assert len(WORKSPACE.plan(ROBOT, _params())) == 2
    job_id = _run(store, JobRunner(store, robot=ROBOT, max_workers=2), _params())
    result = json.loads(store.result_json(job_id) or "null")
    assert result["samples"] == result["reachable"] == SAMPLES
    assert sum(result["count"]) == SAMPLES  # every sample in exactly one voxel
    points = np.asarray(result["points"])
    assert len(points) == len(result["dexterity"]) == len(result["shell"]) > 100
    assert 0 < sum(result["shell"]) < len(points)  # a shell around an inside
    assert result["volume"] == pytest.approx(len(points) * 0.02**3)

    npz = store.artifact(job_id, "npz")
    assert npz is not None
    with np.load(io.BytesIO(npz[1])) as data:
        assert np.allclose(data["points"], points)
        assert int(data["count"].sum()) == SAMPLES
    ply = store.artifact(job_id, "ply")
    assert ply is not None
    header, _, body = ply[1].partition(b"end_header\n")
    assert f"element vertex {len(points)}".encode() in header
    assert len(body) == len(points) * (3 * 4 + 3 + 4 + 4)
    png = store.artifact(job_id, "png")
    assert png is not None and png[1][:4] == b"\x89PNG"


def test_an_axis_job_on_dask_equals_the_local_pool(tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    store = JobStore(tmp_path / "jobs.db")
    params = _params(target="axis")
    local_id = _run(store, JobRunner(store, robot=ROBOT, max_workers=1), params)
    with local_dask_cluster() as cluster:
        dask_id = _run(
            store, JobRunner(store, robot=ROBOT, dask_scheduler=cluster.scheduler_address), params
        )
        prefix = cluster.scheduler.task_prefixes["run_interruptible"]  # the chunks ran on Dask
        assert sum(prefix.state_counts.values()) >= 2
    local = json.loads(store.result_json(local_id) or "null")
    on_dask = json.loads(store.result_json(dask_id) or "null")
    assert local == on_dask
    assert local["axis"] == [0.0, 0.0, 1.0]
    assert 0 < local["reachable"] <= local["candidates"] < SAMPLES


def test_a_job_with_a_path_gives_its_placements_in_the_job_voxels(tmp_path: Path) -> None:
    store = JobStore(tmp_path / "jobs.db")
    path = [[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.05, 0.0, 0.05]]
    params = _params(samples=60_000, voxel_size=0.03, path=path)
    job_id = _run(store, JobRunner(store, robot=ROBOT, max_workers=1), params)
    result = json.loads(store.result_json(job_id) or "null")
    grid = VoxelGrid.for_robot(ROBOT, voxel_size=0.03)
    reachable = set(grid.flat(grid.ijk(np.asarray(result["points"]))).tolist())
    placements = np.asarray(result["path_placements"])
    assert 0 < len(placements) < len(reachable)
    for t in placements:
        assert set(grid.flat(grid.ijk(np.asarray(path) + t)).tolist()) <= reachable
    without = _params(samples=60_000, voxel_size=0.03)
    assert "path_placements" not in json.loads(
        store.result_json(_run(store, JobRunner(store, robot=ROBOT, max_workers=1), without))
        or "null"
    )


def test_the_cli_writes_a_ply(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    job_file = tmp_path / "workspace.json"
    job_file.write_text(json.dumps({"kind": "workspace", "params": {"samples": 5000}}))
    out = tmp_path / "workspace.ply"
    assert main([str(job_file), "--db", str(tmp_path / "jobs.db"), "--out", str(out)]) == 0
    assert out.read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
    assert "result written" in capsys.readouterr().err


def test_bad_params_name_the_field(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    job_file = tmp_path / "bad.json"
    job_file.write_text(
        json.dumps({"kind": "workspace", "params": {"target": "axis", "axis": [0, 0, 0]}})
    )
    assert main([str(job_file), "--db", str(tmp_path / "jobs.db")]) == 2
    assert "params.axis" in capsys.readouterr().err
