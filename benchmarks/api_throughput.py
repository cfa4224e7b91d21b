"""ik_batch throughput (poses/s) and POST /api/v1/ik latency over loopback, each next to a
same-run baseline: a one-at-a-time in-process ``core.solve_ik`` loop.

Run: ``.venv/bin/python benchmarks/api_throughput.py [--poses 20000] [--requests 1000]
[--rounds 5]``.
Goals: ik_batch >= 200,000 poses/s for position+axis targets from a warm start on a
2-core machine; /ik p50 <= 2 ms with a concurrent client.
"""

from __future__ import annotations

import argparse
import gc
import json
import multiprocessing
import os
import pickle
import statistics
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from app.http import create_api
from app.http.local_server import serve_in_thread
from app.jobs.array_result import arrays_of_npz
from app.jobs.kind import CHUNK_TARGETS
from app.jobs.kinds import IK_BATCH, IkBatchParams
from app.jobs.results import result_file, result_json
from app.jobs.runner import JobRunner
from app.jobs.store import JobRecord, JobStore
from app.jobs.worker import execute_chunk
from app.schemas.base import MAX_TARGETS
from app.schemas.ik_results import target_from_dict
from core import Robot, pick_and_place_targets, robot_to_dict, solve_ik


def _targets(robot: Robot, count: int) -> list[dict[str, Any]]:
    """``count`` position+axis targets along the paper's pick-and-place motion."""
    return [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(robot, steps=count)
    ]


def _baseline_loop(robot: Robot, targets: list[dict[str, Any]], initial: Any) -> float:
    """Poses/s of one-at-a-time solve_ik calls in this process (same warm start)."""
    core_targets = [target_from_dict(t) for t in targets]
    t0 = time.perf_counter()
    for target in core_targets:
        solve_ik(robot, target, method="cost3", initial=initial)
    return len(core_targets) / (time.perf_counter() - t0)


def _wait(store: JobStore, job_id: str) -> JobRecord:
    while (record := store.get(job_id)) is not None and record.status not in (
        "done",
        "failed",
        "cancelled",
    ):
        time.sleep(0.005)
    assert record is not None and record.status == "done", record
    return record


def bench_ik_batch(robot: Robot, poses: int, rounds: int) -> None:
    targets = _targets(robot, poses)
    initial = solve_ik(robot, target_from_dict(targets[0])).tendons
    solve_ik(robot, target_from_dict(targets[1]), initial=initial)  # JIT warm-up
    baseline = _baseline_loop(robot, targets[: min(poses, 2000)], initial)
    size = min(poses, MAX_TARGETS)  # one job holds at most 10,000 targets
    jobs = [
        IkBatchParams.model_validate(
            {"targets": targets[i : i + size], "initial_tendons": initial.tolist()}
        ).model_dump(mode="json")
        for i in range(0, poses, size)
    ]
    elapsed: list[float] = []
    records: list[JobRecord] = []
    with tempfile.TemporaryDirectory() as tmp:
        store = JobStore(Path(tmp) / "bench.db")
        with JobRunner(store, robot=robot) as runner:
            warm = store.submit(
                "ik_batch", {**jobs[0], "targets": targets[:2000]}, robot_to_dict(robot)
            )
            runner.wake()
            _wait(store, warm)  # workers spawned, kernels compiled
            gc.freeze()  # as `serve` freezes its start-up heap: no full collection walks it
            for _ in range(rounds):
                t0 = time.perf_counter()
                ids = [store.submit("ik_batch", p, robot_to_dict(robot)) for p in jobs]
                runner.wake()
                records = [_wait(store, job_id) for job_id in ids]
                elapsed.append(time.perf_counter() - t0)
            t1 = time.perf_counter()
            npz = [arrays_of_npz(result_file(store, r, "npz")[1]) for r in records]
            npz_read = time.perf_counter() - t1
            t1 = time.perf_counter()
            result = [x for r in records for x in json.loads(result_json(store, r))["results"]]
            json_made = time.perf_counter() - t1
    assert sum(len(a["status"]) for a in npz) == poses
    converged = sum(r["status"] == "converged" for r in result)
    median = statistics.median(elapsed)
    rate = poses / median
    print(
        f"ik_batch, {poses} position+axis targets in {len(jobs)} job(s), warm start, "
        f"{runner.max_workers} workers, {rounds} rounds:"
    )
    print(f"  baseline solve_ik loop (1 process) : {baseline:10.0f} poses/s")
    print(
        f"  ik_batch job, submit -> stored     : {rate:10.0f} poses/s  "
        f"(median {median:.3f} s, best {min(elapsed):.3f} s = {poses / min(elapsed):.0f}/s, "
        f"x{rate / baseline:.1f} vs baseline, {converged}/{poses} converged)"
    )
    print(
        f"  then reading the result            : NPZ arrays {1e3 * npz_read:.1f} ms, "
        f"JSON (one /ik body per target, parsed) {1e3 * json_made:.1f} ms"
    )


def _serve(db_path: str, port_file: str) -> None:
    """Server process: the API on a free loopback port, written to ``port_file``."""
    app = create_api(robot=Robot(), db_path=Path(db_path))
    with serve_in_thread(app, lifespan=False) as url:
        Path(port_file).write_text(url + "\n")
        threading.Event().wait()


def bench_chunk_rate(robot: Robot) -> None:
    """Poses/s of one worker's ik_batch chunk in this process (one core's share): the planned
    payload as a worker receives it (pickled), the solve and the NPZ encoding."""
    targets = _targets(robot, CHUNK_TARGETS)
    initial = solve_ik(robot, target_from_dict(targets[0])).tendons.tolist()
    params = {"targets": targets, "initial_tendons": initial, "method": "cost3"}
    (payload,) = IK_BATCH.plan(robot, params)
    shipped = pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
    robot_json = json.dumps(robot_to_dict(robot))
    execute_chunk("ik_batch", robot_json, pickle.loads(shipped), None)
    t0 = time.perf_counter()
    for _ in range(5):
        execute_chunk("ik_batch", robot_json, pickle.loads(shipped), None)
    rate = 5 * CHUNK_TARGETS / (time.perf_counter() - t0)
    print(
        f"  one chunk in-process (1 core)      : {rate:10.0f} poses/s  "
        "(unpickle the payload, solve, NPZ encode)"
    )


def bench_ik_latency(robot: Robot, requests: int, clients: int) -> None:
    target = _targets(robot, 50)[20]
    initial = solve_ik(robot, target_from_dict(_targets(robot, 50)[19])).tendons
    body = {"target": target, "initial_tendons": initial.tolist(), "method": "cost3"}
    core_target = target_from_dict(target)
    solve_ik(robot, core_target, initial=initial)
    t0 = time.perf_counter()
    for _ in range(200):
        solve_ik(robot, core_target, initial=initial)
    in_process = (time.perf_counter() - t0) / 200
    with tempfile.TemporaryDirectory() as tmp:
        # The server runs in its own process, as in production: clients do not share its GIL.
        # Not a daemon: it starts compute workers of its own (they die with it).
        port_file = Path(tmp) / "port"
        server = multiprocessing.get_context("spawn").Process(
            target=_serve, args=(str(Path(tmp) / "bench.db"), str(port_file))
        )
        server.start()
        while not port_file.exists() or not port_file.read_text().endswith("\n"):
            time.sleep(0.05)
        url = port_file.read_text().strip()
        try:
            latencies: list[list[float]] = [[] for _ in range(clients)]

            def client_loop(k: int) -> None:
                with httpx.Client(base_url=url, timeout=120) as client:
                    for _ in range(20):  # warm-up: connection, JIT, caches
                        client.post("/api/v1/ik", json=body)
                    for _ in range(requests):
                        t = time.perf_counter()
                        response = client.post("/api/v1/ik", json=body)
                        latencies[k].append(time.perf_counter() - t)
                        assert response.status_code == 200

            threads = [threading.Thread(target=client_loop, args=(k,)) for k in range(clients)]
            t0 = time.perf_counter()
            for thread in threads:
                thread.start()
            for thread in threads:
                thread.join()
            wall = time.perf_counter() - t0
        finally:
            server.terminate()
            server.join(timeout=10)
    every = np.array([x for xs in latencies for x in xs])
    p50, p95 = np.percentile(every, 50), np.percentile(every, 95)
    print(f"POST /api/v1/ik over loopback, {clients} concurrent clients x {requests} requests:")
    print(f"  baseline in-process solve_ik call  : {1e3 * in_process:7.3f} ms")
    print(
        f"  HTTP latency p50 / p95             : {1e3 * p50:7.3f} / {1e3 * p95:.3f} ms  "
        f"(p50 x{p50 / in_process:.1f} vs baseline; {len(every) / wall:.0f} requests/s; "
        f"mean {1e3 * statistics.fmean(every):.3f} ms)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--poses", type=int, default=20_000)
    parser.add_argument("--requests", type=int, default=1000)
    parser.add_argument("--clients", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=5, help="ik_batch jobs timed (median)")
    args = parser.parse_args()
    robot = Robot()
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.1f} at start")
    bench_ik_batch(robot, args.poses, args.rounds)
    bench_chunk_rate(robot)
    for clients in sorted({1, args.clients}):
        bench_ik_latency(robot, args.requests, clients)


if __name__ == "__main__":
    main()
