"""Soak test of ``python -m app serve`` under mixed load, with faults: many clients on /robot,
/ik, /fk, /grow and /paths/*, batch jobs submitted and cancelled, one SIGKILL of the server and
a restart on the same database, one restart of the Dask scheduler its jobs run on.

Run: ``.venv/bin/python benchmarks/api_soak.py [--minutes 10] [--clients 100]``.
Reports p50/p99 latency per route (and the p99 of /robot per minute, next to the idle server's
p99 measured first in the same run), errors, the RSS of the server with its workers over time,
and jobs lost or duplicated. Goals: 0 errors, 0 lost, 0 duplicated, p99 of /robot <= 50 ms
throughout, RSS flat within 10%.

Errors are 5xx answers and failed connections while the server is up; requests refused in the
seconds the server is down after its SIGKILL are counted apart. 503 "busy" answers of the
compute pool are counted as shed load (the server protecting its latency), not errors.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from core import Robot, pick_and_place_targets

REPO = Path(__file__).resolve().parents[1]
DASK = str(Path(sys.executable).with_name("dask"))
ROBOT = Robot()
SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 40 20">'
    '<path d="M2 18 L10 2 L18 18 M24 2 C40 2 40 18 24 18"/></svg>'
)


def _targets(steps: int) -> list[dict[str, Any]]:
    return [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(ROBOT, steps=steps)
    ]


TARGETS = _targets(50)
ROUTES: list[tuple[str, float]] = [
    ("GET /robot", 0.30),
    ("POST /ik", 0.30),
    ("POST /fk", 0.15),
    ("POST /grow", 0.05),
    ("POST /paths/text", 0.10),
    ("POST /paths/svg", 0.10),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


async def _request(client: httpx.AsyncClient, route: str) -> httpx.Response:
    if route == "GET /robot":
        return await client.get("/api/v1/robot")
    if route == "POST /ik":
        target = random.choice(TARGETS)
        return await client.post("/api/v1/ik", json={"target": target, "method": "cost3"})
    if route == "POST /fk":
        tendons = [[random.uniform(0, 0.05) for _ in range(3)] for _ in range(3)]
        return await client.post("/api/v1/fk", json={"tendons": tendons})
    if route == "POST /grow":
        path = [{"length": 0.25, "curvature": random.uniform(0.5, 4.0), "direction": 0.3}]
        return await client.post("/api/v1/grow", json={"path": path, "steps": 10})
    if route == "POST /paths/text":
        return await client.post("/api/v1/paths/text", json={"text": random.choice("WPIOAS")})
    return await client.post(
        "/api/v1/paths/svg", content=SVG, headers={"content-type": "image/svg+xml"}
    )


@dataclass
class Soak:
    """What the load and the fault injection record."""

    start: float = field(default_factory=time.monotonic)
    latencies: dict[str, list[tuple[float, float]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    errors: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    error_samples: list[str] = field(default_factory=list)
    shed: int = 0
    refused_while_down: int = 0
    server_down: bool = False
    rss: list[tuple[float, float]] = field(default_factory=list)
    load: list[float] = field(default_factory=list)
    submitted: list[str] = field(default_factory=list)
    cancelled: set[str] = field(default_factory=set)
    events: list[tuple[float, str]] = field(default_factory=list)

    def now(self) -> float:
        return time.monotonic() - self.start


async def _client(url: str, soak: Soak, until: float) -> None:
    names, weights = zip(*ROUTES, strict=True)
    async with httpx.AsyncClient(base_url=url, timeout=60) as client:
        while time.monotonic() < until:
            route = random.choices(names, weights)[0]
            started = time.perf_counter()
            try:
                response = await _request(client, route)
            except httpx.HTTPError as exc:
                if soak.server_down:
                    soak.refused_while_down += 1
                else:
                    soak.errors[route] += 1
                    if len(soak.error_samples) < 10:
                        soak.error_samples.append(f"{route}: {type(exc).__name__} {exc}")
                await asyncio.sleep(0.2)
                continue
            elapsed = time.perf_counter() - started
            if response.status_code == 503 and "busy" in response.text:
                soak.shed += 1
            elif response.status_code >= 400:
                soak.errors[route] += 1
                if len(soak.error_samples) < 10:
                    soak.error_samples.append(f"{route}: {response.status_code} {response.text}")
            else:
                soak.latencies[route].append((soak.now(), elapsed))
            await asyncio.sleep(random.uniform(0.05, 0.25))  # think time


async def _jobs(url: str, soak: Soak, until: float) -> None:
    async with httpx.AsyncClient(base_url=url, timeout=60) as client:
        while time.monotonic() < until:
            params = {"targets": random.sample(TARGETS, 20), "method": "cost3"}
            try:
                r = await client.post("/api/v1/jobs", json={"kind": "ik_batch", "params": params})
                if r.status_code == 202:
                    job_id = r.json()["id"]
                    soak.submitted.append(job_id)
                    if len(soak.submitted) % 3 == 0:
                        d = await client.delete(f"/api/v1/jobs/{job_id}")
                        if d.status_code == 200:
                            soak.cancelled.add(job_id)
                elif r.status_code >= 500:
                    soak.errors["POST /jobs"] += 1
            except httpx.HTTPError:
                if not soak.server_down:
                    soak.errors["POST /jobs"] += 1
            await asyncio.sleep(1.0)


def _tree_rss_mb(pid: int) -> float:
    """RSS of ``pid`` and its descendants (MiB), from /proc."""
    children: dict[int, list[int]] = defaultdict(list)
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError):
                continue
            children[ppid].append(int(entry.name))
    total, stack = 0.0, [pid]
    while stack:
        p = stack.pop()
        stack.extend(children.get(p, []))
        try:
            for line in Path(f"/proc/{p}/status").read_text().splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1]) / 1024
        except OSError:
            continue
    return total


class Cluster:
    """A Dask scheduler and one worker, as processes."""

    def __init__(self) -> None:
        self.port = _free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.processes: list[subprocess.Popen[bytes]] = []
        self.start()

    def start(self) -> None:
        env = {**os.environ, "PYTHONPATH": str(REPO)}  # the workers run this checkout's code
        quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL, "env": env}
        scheduler = [DASK, "scheduler", "--host", "127.0.0.1", "--port", str(self.port)]
        self.processes = [subprocess.Popen([*scheduler, "--no-dashboard"], **quiet)]  # type: ignore[call-overload]
        worker = [DASK, "worker", self.address, "--nworkers", "1", "--nthreads", "1"]
        self.processes.append(
            subprocess.Popen([*worker, "--no-dashboard", "--host", "127.0.0.1"], **quiet)  # type: ignore[call-overload]
        )

    def kill(self) -> None:
        for p in self.processes:
            p.kill()
            p.wait(timeout=30)


class Server:
    """``python -m app serve`` as a process."""

    def __init__(self, db: Path, dask: str) -> None:
        self.api_port, self.viser_port = _free_port(), _free_port()
        self.db, self.dask = db, dask
        self.url = f"http://127.0.0.1:{self.api_port}"
        self.process: subprocess.Popen[str] | None = None
        self.log = db.with_name("server.log")

    def _options(self) -> list[str]:
        ports = ["--api-port", str(self.api_port), "--viser-port", str(self.viser_port)]
        return [*ports, "--db", str(self.db), "--dask-scheduler", self.dask]

    def start(self) -> None:
        self.process = subprocess.Popen(
            [sys.executable, "-m", "app", "serve", *self._options()],
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=self.log.open("a"),
            text=True,
        )
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline:
            try:
                if httpx.get(f"{self.url}/api/v1/robot", timeout=2).status_code == 200:
                    return
            except httpx.HTTPError:
                time.sleep(0.3)
        raise RuntimeError(f"the server did not start: {self.log.read_text()[-2000:]}")

    def kill(self) -> None:
        assert self.process is not None
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=30)

    def stop(self) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=60)
            except subprocess.TimeoutExpired:
                self.process.kill()


async def _faults(server: Server, cluster: Cluster, soak: Soak, duration: float) -> None:
    await asyncio.sleep(0.4 * duration)
    soak.events.append((soak.now(), "SIGKILL server"))
    soak.server_down = True
    server.kill()
    await asyncio.to_thread(server.start)
    soak.server_down = False
    soak.events.append((soak.now(), "server restarted"))
    await asyncio.sleep(0.3 * duration)
    soak.events.append((soak.now(), "Dask scheduler killed"))
    cluster.kill()
    await asyncio.sleep(3.0)
    cluster.start()
    soak.events.append((soak.now(), "Dask scheduler restarted"))


async def _rss(server: Server, soak: Soak, until: float) -> None:
    while time.monotonic() < until:
        if server.process is not None and not soak.server_down:
            soak.rss.append((soak.now(), _tree_rss_mb(server.process.pid)))
        soak.load.append(os.getloadavg()[0])
        await asyncio.sleep(5.0)


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


async def _idle_baseline(url: str) -> float:
    async with httpx.AsyncClient(base_url=url, timeout=10) as client:
        latencies = []
        for _ in range(200):
            started = time.perf_counter()
            await client.get("/api/v1/robot")
            latencies.append(time.perf_counter() - started)
    return _percentile(latencies, 0.99)


async def _soak(minutes: float, clients: int, workdir: Path) -> dict[str, Any]:
    cluster = Cluster()
    server = Server(workdir / "studio.db", cluster.address)
    server.start()
    try:
        idle_p99 = await _idle_baseline(server.url)
        duration = minutes * 60
        soak = Soak()
        until = time.monotonic() + duration
        await asyncio.gather(
            *(_client(server.url, soak, until) for _ in range(clients)),
            _jobs(server.url, soak, until),
            _faults(server, cluster, soak, duration),
            _rss(server, soak, until),
        )
        jobs = await asyncio.to_thread(_settle_jobs, server.url, soak)
    finally:
        server.stop()
        cluster.kill()
    return {"idle_p99": idle_p99, "soak": soak, "jobs": jobs}


def _settle_jobs(url: str, soak: Soak) -> dict[str, int]:
    """Wait for the submitted jobs to end; count lost (failed or missing) and duplicated."""
    deadline = time.monotonic() + 300
    with httpx.Client(base_url=url, timeout=30) as client:
        while True:
            listed = client.get("/api/v1/jobs", params={"limit": 1000}).json()["jobs"]
            by_id: dict[str, list[dict[str, Any]]] = defaultdict(list)
            for info in listed:
                by_id[info["id"]].append(info)
            pending = [
                i
                for i in soak.submitted
                if i in by_id and by_id[i][0]["status"] in ("queued", "running")
            ]
            if not pending or time.monotonic() > deadline:
                break
            time.sleep(1.0)
    missing = [i for i in soak.submitted if i not in by_id]
    failed = [i for i in soak.submitted if i in by_id and by_id[i][0]["status"] == "failed"]
    done = [i for i in soak.submitted if i in by_id and by_id[i][0]["status"] == "done"]
    return {
        "submitted": len(soak.submitted),
        "cancelled": len(soak.cancelled),
        "done": len(done),
        "lost": len(missing) + len(failed) + len(pending),
        "duplicated": sum(len(v) > 1 for v in by_id.values()),
        "run_again_after_restart": sum(by_id[i][0]["attempts"] > 1 for i in done),
    }


def _report(result: dict[str, Any], minutes: float, clients: int) -> None:
    soak: Soak = result["soak"]
    print(f"api_soak: {minutes:g} min, {clients} clients, python -m app serve + Dask")
    for at, event in soak.events:
        print(f"  t={at:6.1f} s  {event}")
    print(f"{'route':<18} {'requests':>9} {'p50 ms':>8} {'p99 ms':>8} {'errors':>7}")
    for route, _ in ROUTES:
        values = [v for _, v in soak.latencies[route]]
        print(
            f"{route:<18} {len(values):>9} {1e3 * _percentile(values, 0.5):>8.1f} "
            f"{1e3 * _percentile(values, 0.99):>8.1f} {soak.errors.get(route, 0):>7}"
        )
    print(f"POST /jobs errors: {soak.errors.get('POST /jobs', 0)}")
    idle = result["idle_p99"]
    print(f"/robot p99 idle server (baseline): {1e3 * idle:.1f} ms")
    robot = soak.latencies["GET /robot"]
    for minute in range(int(minutes + 0.999)):
        window = [v for t, v in robot if minute * 60 <= t < (minute + 1) * 60]
        if window:
            p99 = _percentile(window, 0.99)
            print(
                f"  minute {minute + 1}: /robot p99 {1e3 * p99:6.1f} ms "
                f"({p99 / idle:5.1f} x idle), {len(window)} requests"
            )
    print(f"errors: {sum(soak.errors.values())} (samples: {soak.error_samples[:3]})")
    print(
        f"shed with 503 busy: {soak.shed}; refused while the server was down: "
        f"{soak.refused_while_down}"
    )
    if soak.rss:
        values = [r for _, r in soak.rss]
        settled = values[len(values) // 4 :] or values
        print(
            f"RSS server+workers: first {values[0]:.0f} MiB, last {values[-1]:.0f} MiB, "
            f"after warm-up min {min(settled):.0f} / max {max(settled):.0f} MiB "
            f"({100 * (max(settled) / min(settled) - 1):.1f}% spread)"
        )
        print("  samples: " + ", ".join(f"{t:.0f}s:{r:.0f}" for t, r in soak.rss[::4]))
    if soak.load:
        print(
            f"machine load average (1 min) during the soak: min {min(soak.load):.1f}, "
            f"mean {sum(soak.load) / len(soak.load):.1f}, max {max(soak.load):.1f} "
            f"on {os.cpu_count()} cores"
        )
    print("jobs: " + json.dumps(result["jobs"]))


def main() -> None:
    parser = argparse.ArgumentParser(description="Soak test of python -m app serve.")
    parser.add_argument("--minutes", type=float, default=10.0, help="soak length (default 10)")
    parser.add_argument("--clients", type=int, default=100, help="concurrent clients")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="api-soak-") as workdir:
        result = asyncio.run(_soak(args.minutes, args.clients, Path(workdir)))
    _report(result, args.minutes, args.clients)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
