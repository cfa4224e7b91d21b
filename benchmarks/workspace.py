"""The reachable workspace: a 1-million-sample ``workspace`` job of the default robot on 2 worker
processes (cold: a fresh runner and pool; warm: the next job on it), next to same-run baselines
(per-configuration ``core.forward_kinematics`` + ``core.jacobian``; one ``core.solve_ik`` per
axis candidate), and the synchronous ``POST /workspace`` route; the placements of a drawing in
the voxels (against checking every anchor voxel one by one) and the reach past each wall of a
planned growth (against fcl's body check of one configuration at a time).

Run: ``.venv/bin/python benchmarks/workspace.py [--samples 1000000] [--workers 2] [--no-jobs]``.
Goal: 1,000,000 samples on 2 cores in <= 30 s.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.grow.plan import plan_from_result
from app.grow.service import run_plan, scene_collider
from app.grow.wall_reach import REGION_SAMPLES, wall_regions
from app.http import create_api
from app.http.compute import ComputePool
from app.http.local_server import serve_in_thread
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from app.schemas.base import validated
from app.schemas.grow import InsertionPlanRequest
from app.schemas.workspace import MAX_REQUEST_SAMPLES, WorkspaceJobParams
from core import Robot, Target, forward_kinematics, jacobian, robot_to_dict, solve_ik
from core.ik import IKOptions
from core.kinematics import backbone_points
from core.workspace import (
    VoxelGrid,
    VoxelTally,
    path_placements,
    sample_tendons,
    sample_workspace,
    tip_batch,
)


def _baseline_fk_per_second(robot: Robot, count: int) -> float:
    """Configurations/s of one-at-a-time FK + Jacobian + SVD (what a plain loop would do)."""
    tendons = sample_tendons(robot, count=count, seed=99)
    t0 = time.perf_counter()
    for q in tendons:
        forward_kinematics(robot, q)
        Jv = jacobian(robot, q)[:3]
        np.linalg.svd(Jv, compute_uv=False)
    return count / (time.perf_counter() - t0)


def _baseline_axis_per_second(robot: Robot, count: int) -> float:
    """Axis candidates/s verified one at a time with ``solve_ik`` (same start and options)."""
    found = sample_workspace(robot, target="position", samples=20 * count, seed=98)
    axes = _tip_axes(robot, found.tendons)
    rows = np.flatnonzero(axes[:, 2] >= np.cos(np.radians(10.0)))[:count]
    options = IKOptions(max_iterations=40, restarts=0)
    t0 = time.perf_counter()
    for i in rows:
        target = Target(position=found.positions[i], axis=[0.0, 0.0, 1.0])
        solve_ik(robot, target, method="cost3", initial=found.tendons[i], options=options)
    return len(rows) / (time.perf_counter() - t0)


def _tip_axes(robot: Robot, tendons: np.ndarray) -> np.ndarray:
    return tip_batch(robot, tendons).axes


def _run_job(store: JobStore, runner: JobRunner, params: dict[str, Any], robot: Robot) -> float:
    t0 = time.perf_counter()
    job_id = store.submit("workspace", params, robot_to_dict(robot))
    runner.wake()
    while (record := store.get(job_id)) is not None and record.status not in (
        "done",
        "failed",
        "cancelled",
    ):
        time.sleep(0.01)
    elapsed = time.perf_counter() - t0
    assert record is not None and record.status == "done", record
    result = json.loads(store.result_json(job_id) or "null")
    print(
        f"    {result['reachable']:>9,} reachable of {result['samples']:,}; "
        f"{len(result['points']):,} voxels ({sum(result['shell']):,} on the shell), "
        f"{result['volume'] * 1e3:.2f} litres"
    )
    return elapsed


def _placements(robot: Robot) -> None:
    """A 10 cm circle of 400 points placed in the 1 cm voxels of 300,000 samples."""
    found = sample_workspace(robot, samples=300_000, seed=5)
    grid = VoxelGrid.for_robot(robot, voxel_size=0.01)
    reachable = VoxelTally.of_points(grid, found.positions, found.dexterity).flat
    angle = np.linspace(0.0, 2.0 * np.pi, 400)
    circle = 0.05 * np.stack([np.cos(angle), np.sin(angle), np.zeros_like(angle)], axis=1)
    t0 = time.perf_counter()
    placed = path_placements(grid, reachable, circle)
    dt = time.perf_counter() - t0
    anchors = grid.centres(grid.unflat(reachable[:: max(1, len(reachable) // 1000)]))
    known = set(reachable.tolist())
    t0 = time.perf_counter()
    for a in anchors:  # the baseline: every anchor voxel checked on its own, a set lookup
        all(f in known for f in grid.flat(grid.ijk(circle - circle[0] + a)).tolist())
    per_anchor = (time.perf_counter() - t0) / len(anchors)
    print(
        f"Placements of a 400-point circle in {len(reachable):,} voxels (1 cm): "
        f"{1e3 * dt:.0f} ms, {len(placed.translations):,} placements "
        f"({per_anchor * len(reachable) / dt:.0f}x checking each of the "
        f"{len(reachable):,} anchors on its own, {1e6 * per_anchor:.0f} us each)"
    )


def _wall_reach(robot: Robot) -> None:
    """The reach past both walls of wall_two_holes after the heuristic plan."""
    result = run_plan(
        robot, InsertionPlanRequest(scene="wall_two_holes", method="heuristic", steps=30)
    )
    plan = plan_from_result(
        result, scene="wall_two_holes", method="heuristic", status=result["status"]
    )
    collider = scene_collider("wall_two_holes")
    scene = collider.scene
    t0 = time.perf_counter()
    regions = wall_regions(robot, scene, plan)
    dt = time.perf_counter() - t0
    q = sample_tendons(robot, count=200, seed=6)
    t0 = time.perf_counter()
    for tendons in q:  # the baseline: fcl's tube check of one configuration at a time
        body = backbone_points(robot, tendons, points_per_module=10)
        collider.check_body_base(body, float(robot.radii.max()))
    fcl_rate = len(q) / (time.perf_counter() - t0)
    sampled = REGION_SAMPLES * len(regions)
    counts = ", ".join(f"{r.wall} {len(r.positions):,}" for r in regions)
    print(
        f"Reach past each wall (wall_two_holes, {REGION_SAMPLES:,} samples per wall): "
        f"{dt:.2f} s for {len(regions)} walls ({counts} tips); {sampled / dt:,.0f} "
        f"configurations/s, {sampled / dt / fcl_rate:.0f}x fcl's body check "
        f"({fcl_rate:,.0f}/s, every sample checked)"
    )


def main() -> None:
    """Print the figures."""
    parser = argparse.ArgumentParser()
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-jobs", action="store_true", help="skip the jobs and the route")
    args = parser.parse_args()
    robot = Robot()
    sample_workspace(robot, target="axis", samples=2000)  # kernels into this process

    print("Baselines (this process, one configuration per call):")
    fk_rate = _baseline_fk_per_second(robot, 2000)
    axis_rate = _baseline_axis_per_second(robot, 300)
    print(f"  FK + Jacobian + SVD loop     {fk_rate:>12,.0f} configurations/s")
    print(f"  solve_ik per axis candidate  {axis_rate:>12,.0f} candidates/s")

    print("In-process core.workspace.sample_workspace (one thread), 200,000 samples:")
    for target in ("position", "axis"):
        t0 = time.perf_counter()
        found = sample_workspace(robot, target=target, samples=200_000)  # type: ignore[arg-type]
        dt = time.perf_counter() - t0
        rate = 200_000 / dt
        extra = f", {found.candidates:,} candidates" if target == "axis" else ""
        print(
            f"  {target:<8} {dt:6.2f} s  {rate:>10,.0f} samples/s "
            f"({rate / fk_rate:5.0f}x the FK loop){extra}, {len(found.positions):,} points"
        )
    _placements(robot)
    _wall_reach(robot)
    if args.no_jobs:
        return

    with tempfile.TemporaryDirectory() as tmp:
        store = JobStore(Path(tmp) / "jobs.db")
        for target in ("position", "axis"):
            params = validated(
                WorkspaceJobParams, {"samples": args.samples, "target": target}
            ).model_dump(mode="json")
            runner = JobRunner(store, robot=robot, max_workers=args.workers)
            t0 = time.perf_counter()
            runner.start()
            start = time.perf_counter() - t0
            with runner:
                print(f"Job, target {target}, {args.samples:,} samples, {args.workers} workers:")
                cold = start + _run_job(store, runner, params, robot)
                warm = _run_job(store, runner, params, robot)
            goal = "meets" if max(cold, warm) <= 30.0 else "misses"
            print(
                f"  cold {cold:6.2f} s (pool start {start:.2f} s), warm {warm:6.2f} s "
                f"-> {args.samples / warm:,.0f} samples/s warm; {goal} the 30 s goal; "
                f"the FK loop would take {args.samples / fk_rate:,.0f} s on one core"
            )

        compute = ComputePool()
        app = create_api(robot=robot, db_path=Path(tmp) / "api.db", compute=compute)
        # Over loopback, as a client meets it; no lifespan: no job pool competing for the cores.
        try:
            with (
                serve_in_thread(app, lifespan=False) as url,
                httpx.Client(base_url=url, timeout=60) as client,
            ):
                _time_requests(client)
        finally:
            compute.shutdown()


def _time_requests(client: httpx.Client) -> None:
    """Median time of POST /workspace at the largest synchronous request, per target kind."""
    for target in ("position", "axis"):
        body = {"target": target, "samples": MAX_REQUEST_SAMPLES}
        client.post("/api/v1/workspace", json=body)
        times = []
        points = 0
        for seed in range(5):
            t0 = time.perf_counter()
            r = client.post("/api/v1/workspace", json={**body, "seed": seed})
            times.append(time.perf_counter() - t0)
            assert r.status_code == 200, r.text
            points = len(r.json()["points"])
        print(
            f"POST /workspace {target:<8} {MAX_REQUEST_SAMPLES:,} samples: median "
            f"{1e3 * float(np.median(times)):.0f} ms, {points:,} points"
        )


if __name__ == "__main__":
    multiprocessing.set_start_method("spawn", force=True)
    main()
