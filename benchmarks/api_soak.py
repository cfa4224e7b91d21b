"""Soak test of ``python -m app serve`` under mixed load, with faults: many clients on /ik, /fk,
/grow, /paths/* and /robot, batch jobs submitted and cancelled, one SIGKILL of the server and a
restart on the same database, one restart of the Dask scheduler its jobs run on.

Run: ``.venv/bin/python benchmarks/api_soak.py [--minutes 10] [--clients 100]``.
Goals: 0 errors, 0 lost, 0 duplicated, p99 of /robot <= 50 ms throughout, RSS flat within 10%.

What each figure measures:

- ``/robot`` latency is what one user feels: a probe process of its own, one keep-alive
  connection, ``GET /api/v1/robot`` at a fixed rate (``--probe-rate``, default 20/s). A request
  is timed from when it was due, so an answer that is late delays the next ones' clocks too (no
  hidden queueing). Its p99 is printed overall, per 15 s window and per minute, each next to the
  same probe's p99 against the idle server measured first in the same run.
- The load comes from ``--load-processes`` processes (default 4) sharing ``--clients`` async
  clients; their per-route latencies include their own event loops' queueing (a loaded client
  process is slow to notice an answer), so they show throughput more than latency. They and the
  Dask scheduler and worker stand in for other machines, so they run at ``--load-nice``
  (default 10) below the server and the probe: on a 2-core machine, clients at the server's
  priority take the CPU the server needs to answer, which remote clients never do. Give
  ``--load-nice 0`` to see the server compete with them.
- Before the soak, ``/ik`` requests/s of closed-loop clients are measured with the compute
  workers re-niced to +5 and to +0 (the server's), in alternating phases
  (``--nice-phase-seconds``, 0 to skip; lowering a niceness needs root), with the probe's p99
  in each phase.

Errors are 5xx answers, unexpected 4xx and failed connections while the server is up. Requests
that overlap the window from the SIGKILL until the restarted server answers are counted apart,
never as latency or errors. 503 "busy" answers of the compute pool are counted as shed load.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from multiprocessing.queues import Queue
from multiprocessing.synchronize import Event as EventType
from pathlib import Path
from typing import Any

import httpx
from _harness import free_port

from app.http.compute_worker import NICENESS
from core import Robot, pick_and_place_targets

REPO = Path(__file__).resolve().parents[1]
DASK = str(Path(sys.executable).with_name("dask"))
ROBOT = Robot()
SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 40 20">'
    '<path d="M2 18 L10 2 L18 18 M24 2 C40 2 40 18 24 18"/></svg>'
)
PROBE = "GET /robot (probe)"
WINDOW = 15.0
"""Seconds per window of the probe's p99 over time."""
RSS_WARM_UP = 30.0
"""Seconds after a server process's first RSS sample before its RSS counts as settled (its
workers are up and their first requests have loaded what they need)."""

Record = tuple[str, float, float, int, str]
"""One request: route, due or sent and answered (``time.monotonic``, s, the same clock in every
process), HTTP status (-1: no answer), error text."""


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


def _error_text(response: httpx.Response) -> str:
    return "" if response.status_code < 400 else response.text[:300]


# --- the probe and the load, each in processes of their own ----------------------------------


def _probe(
    url: str, rate: float, ready: EventType, stop: EventType, results: Queue[list[Record]]
) -> None:
    """GET /robot at ``rate`` per second from when it sets ``ready`` until ``stop`` is set;
    each timed from when it was due."""
    period = 1.0 / rate
    records: list[Record] = []
    with httpx.Client(base_url=url, timeout=30) as client:
        ready.set()
        due = time.monotonic()
        while not stop.is_set():
            delay = due - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            try:
                response = client.get("/api/v1/robot")
                status, error = response.status_code, _error_text(response)
            except httpx.HTTPError as exc:
                status, error = -1, f"{type(exc).__name__} {exc}"
            records.append((PROBE, due, time.monotonic(), status, error))
            due += period
            if time.monotonic() - due > 1.0:  # far behind (e.g. a refused restart): resync
                due = time.monotonic()
    results.put(records)


async def _client(url: str, until: float, records: list[Record]) -> None:
    """One client: its own keep-alive connection, random routes with think time."""
    names, weights = zip(*ROUTES, strict=True)
    async with httpx.AsyncClient(base_url=url, timeout=60) as client:
        while time.monotonic() < until:
            route = random.choices(names, weights)[0]
            started = time.monotonic()
            try:
                response = await _request(client, route)
                status, error = response.status_code, _error_text(response)
            except httpx.HTTPError as exc:
                status, error = -1, f"{type(exc).__name__} {exc}"
            records.append((route, started, time.monotonic(), status, error))
            await asyncio.sleep(0.2 if status == -1 else random.uniform(0.05, 0.25))


async def _clients(url: str, clients: int, until: float) -> list[Record]:
    records: list[Record] = []
    await asyncio.gather(*(_client(url, until, records) for _ in range(clients)))
    return records


def _load(
    url: str, clients: int, until: float, seed: int, nice: int, results: Queue[list[Record]]
) -> None:
    """``clients`` async clients in this process, ``nice`` below the server, until ``until``."""
    os.nice(nice)
    random.seed(seed)
    results.put(asyncio.run(_clients(url, clients, until)))


# --- the server, the cluster and the faults --------------------------------------------------


@dataclass
class Soak:
    """What the main process records: faults, jobs, RSS and load."""

    start: float = field(default_factory=time.monotonic)
    down: list[tuple[float, float]] = field(default_factory=list)
    """Windows (monotonic s) from a SIGKILL until the restarted server answered."""
    server_down: bool = False
    rss: list[tuple[float, int, float]] = field(default_factory=list)
    """(s since the start, server process id, MiB of the server and its workers)."""
    load: list[float] = field(default_factory=list)
    main_thread_first: dict[int, tuple[int, int]] = field(default_factory=dict)
    """Per server process: its main thread's first (on a CPU, waiting for a CPU) reading (ns,
    /proc schedstat)."""
    main_thread: dict[int, tuple[int, int]] = field(default_factory=dict)
    """Per server process: its main thread's last such reading."""
    submitted: list[str] = field(default_factory=list)
    cancelled: set[str] = field(default_factory=set)
    job_errors: int = 0
    events: list[tuple[float, str]] = field(default_factory=list)

    def now(self) -> float:
        return time.monotonic() - self.start

    def is_down(self, started: float, ended: float) -> bool:
        """Whether a request from ``started`` to ``ended`` overlaps a down window."""
        return any(started <= end and ended >= begin for begin, end in self.down)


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
                    soak.job_errors += 1
            except httpx.HTTPError:
                if not soak.server_down:
                    soak.job_errors += 1
            await asyncio.sleep(1.0)


def _children(pid: int) -> dict[int, list[int]]:
    children: dict[int, list[int]] = defaultdict(list)
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError):
                continue
            children[ppid].append(int(entry.name))
    return children


def _tree_rss_mb(pid: int) -> float:
    """RSS of ``pid`` and its descendants (MiB), from /proc."""
    children = _children(pid)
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

    def __init__(self, *, nice: int) -> None:
        self.nice = nice
        self.port = free_port()
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.processes: list[subprocess.Popen[bytes]] = []
        self.start()

    def start(self) -> None:
        env = {**os.environ, "PYTHONPATH": str(REPO)}  # the workers run this checkout's code
        quiet = {
            "stdout": subprocess.DEVNULL,
            "stderr": subprocess.DEVNULL,
            "env": env,
            "preexec_fn": lambda: os.nice(self.nice),
        }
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
        self.api_port, self.viser_port = free_port(), free_port()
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

    def wait_for_compute_workers(self, timeout: float = 180.0) -> None:
        """Until the compute pool's workers (as many as cores, at least 2) are up."""
        deadline = time.monotonic() + timeout
        while len(self.compute_workers()) < max(2, os.cpu_count() or 1):
            if time.monotonic() > deadline:
                return
            time.sleep(0.5)
        time.sleep(2.0)  # the last one warms up

    def compute_workers(self) -> set[int]:
        """The compute pool's worker processes: the server's spawned children (its jobs run on
        Dask here, so it has no job worker processes of its own)."""
        assert self.process is not None
        found = set()
        for pid in _children(os.getpid()).get(self.process.pid, []):
            try:
                if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes():
                    found.add(pid)
            except OSError:
                continue
        return found


async def _faults(server: Server, cluster: Cluster, soak: Soak, duration: float) -> None:
    await asyncio.sleep(0.4 * duration)
    soak.events.append((soak.now(), "SIGKILL server"))
    soak.server_down = True
    went_down = time.monotonic()
    server.kill()
    await asyncio.to_thread(server.start)
    soak.down.append((went_down, time.monotonic()))
    soak.server_down = False
    soak.events.append((soak.now(), "server restarted (answers /robot)"))
    await asyncio.sleep(0.3 * duration)
    soak.events.append((soak.now(), "Dask scheduler killed"))
    cluster.kill()
    await asyncio.sleep(3.0)
    cluster.start()
    soak.events.append((soak.now(), "Dask scheduler restarted"))


async def _rss(server: Server, soak: Soak, until: float) -> None:
    while time.monotonic() < until:
        if server.process is not None and not soak.server_down:
            pid = server.process.pid
            soak.rss.append((soak.now(), pid, _tree_rss_mb(pid)))
            try:
                ran, waited = Path(f"/proc/{pid}/task/{pid}/schedstat").read_text().split()[:2]
            except (OSError, ValueError):
                pass
            else:
                soak.main_thread_first.setdefault(pid, (int(ran), int(waited)))
                soak.main_thread[pid] = (int(ran), int(waited))
        soak.load.append(os.getloadavg()[0])
        await asyncio.sleep(5.0)


# --- /ik throughput at two CPU priorities of the compute workers -----------------------------


async def _ik_closed_loop(url: str, clients: int, seconds: float) -> int:
    """/ik answers (200) that ``clients`` back-to-back clients get in ``seconds``."""
    until = time.monotonic() + seconds
    done = 0

    async def one(client: httpx.AsyncClient) -> None:
        nonlocal done
        while time.monotonic() < until:
            body = {"target": random.choice(TARGETS), "method": "cost3"}
            if (await client.post("/api/v1/ik", json=body)).status_code == 200:
                done += 1

    async with httpx.AsyncClient(base_url=url, timeout=60) as client:
        await asyncio.gather(*(one(client) for _ in range(clients)))
    return done


async def _nice_phases(server: Server, seconds: float) -> list[dict[str, Any]]:
    """Alternating phases: workers at +5 below the server, then at the server's priority."""
    assert server.process is not None
    mine = os.getpriority(os.PRIO_PROCESS, server.process.pid)
    phases = []
    for nice in (mine + 5, mine, mine + 5, mine):
        workers = server.compute_workers()
        try:
            for pid in workers:
                os.setpriority(os.PRIO_PROCESS, pid, nice)
        except PermissionError:
            return [{"skipped": "lowering a niceness is not permitted (needs root)"}]
        started = time.monotonic()
        done = await _ik_closed_loop(server.url, 2 * max(1, len(workers)), seconds)
        ended = time.monotonic()
        phases.append(
            {
                "nice": nice - mine,
                "workers": len(workers),
                "from": started,
                "to": ended,
                "ik_per_s": done / (ended - started),
            }
        )
    for pid in server.compute_workers():  # back to what the pool set
        os.setpriority(os.PRIO_PROCESS, pid, mine + NICENESS)
    return phases


# --- the run ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Options:
    """The command line."""

    minutes: float
    clients: int
    load_processes: int
    probe_rate: float
    idle_seconds: float
    nice_phase_seconds: float
    load_nice: int


async def _soak(options: Options, workdir: Path) -> dict[str, Any]:
    cluster = Cluster(nice=options.load_nice)
    server = Server(workdir / "studio.db", cluster.address)
    server.start()
    context = multiprocessing.get_context("spawn")
    results: Queue[list[Record]] = context.Queue()
    duration = options.minutes * 60
    probe_ready, stop_probe = context.Event(), context.Event()
    processes = []
    try:
        await asyncio.to_thread(server.wait_for_compute_workers)
        probe = context.Process(
            target=_probe, args=(server.url, options.probe_rate, probe_ready, stop_probe, results)
        )
        probe.start()
        processes.append(probe)
        await asyncio.to_thread(probe_ready.wait, 120)
        idle_from = time.monotonic()
        await asyncio.sleep(options.idle_seconds)
        idle = (idle_from, time.monotonic())
        phases = []
        if options.nice_phase_seconds > 0:
            phases = await _nice_phases(server, options.nice_phase_seconds)
        soak = Soak()
        until = time.monotonic() + duration
        share = [options.clients // options.load_processes] * options.load_processes
        for i in range(options.clients % options.load_processes):
            share[i] += 1
        for i, clients in enumerate(c for c in share if c):
            load = context.Process(
                target=_load, args=(server.url, clients, until, i, options.load_nice, results)
            )
            load.start()
            processes.append(load)
        await asyncio.gather(
            _jobs(server.url, soak, until),
            _faults(server, cluster, soak, duration),
            _rss(server, soak, until),
        )
        soak_window = (soak.start, time.monotonic())
        stop_probe.set()
        records: list[Record] = []
        for _ in processes:
            records.extend(await asyncio.to_thread(results.get, timeout=120))
        jobs = await asyncio.to_thread(_settle_jobs, server.url, soak)
    finally:
        for p in processes:
            if p.is_alive():
                p.terminate()
            p.join(timeout=10)
        server.stop()
        cluster.kill()
    return {
        "idle": idle,
        "phases": phases,
        "soak": soak,
        "window": soak_window,
        "records": records,
        "jobs": jobs,
    }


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


# --- the report ------------------------------------------------------------------------------


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def _latencies(records: Iterable[Record], begin: float, end: float) -> list[float]:
    """Latencies (s) of the 2xx answers due in [begin, end)."""
    return [e - s for _, s, e, status, _ in records if begin <= s < end and 200 <= status < 300]


@dataclass
class Tally:
    """Requests of the soak sorted by what happened to them."""

    latencies: dict[str, list[float]] = field(default_factory=lambda: defaultdict(list))
    errors: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    samples: list[str] = field(default_factory=list)
    shed: int = 0
    while_down: int = 0


def _tally(records: Iterable[Record], soak: Soak, window: tuple[float, float]) -> Tally:
    tally = Tally()
    for route, started, ended, status, error in records:
        if not window[0] <= started < window[1]:
            continue
        if soak.is_down(started, ended):
            tally.while_down += 1
        elif 200 <= status < 300:
            tally.latencies[route].append(ended - started)
        elif status == 503 and "busy" in error:
            tally.shed += 1
        else:
            tally.errors[route] += 1
            if len(tally.samples) < 5:
                tally.samples.append(f"{route}: {status} {error[:160]}")
    return tally


def _report(result: dict[str, Any], options: Options) -> None:
    soak: Soak = result["soak"]
    records: list[Record] = result["records"]
    probe = [r for r in records if r[0] == PROBE]
    idle = _percentile(_latencies(probe, *result["idle"]), 0.99)
    print(
        f"api_soak: {options.minutes:g} min, {options.clients} load clients in "
        f"{options.load_processes} processes at nice +{options.load_nice}, /robot probe at "
        f"{options.probe_rate:g}/s, python -m app serve + Dask"
    )
    idle_p50 = _percentile(_latencies(probe, *result["idle"]), 0.5)
    print(
        f"/robot probe, idle server (baseline): p50 {1e3 * idle_p50:.1f} ms, "
        f"p99 {1e3 * idle:.1f} ms"
    )
    for phase in result["phases"]:
        if "skipped" in phase:
            print(f"/ik throughput by worker niceness: skipped, {phase['skipped']}")
            break
        p99 = _percentile(_latencies(probe, phase["from"], phase["to"]), 0.99)
        print(
            f"  compute workers at nice +{phase['nice']} ({phase['workers']} workers, "
            f"{2 * phase['workers']} closed-loop /ik clients): {phase['ik_per_s']:.1f} /ik per s, "
            f"/robot probe p99 {1e3 * p99:.1f} ms"
        )
    for at, event in soak.events:
        print(f"  t={at:6.1f} s  {event}")
    tally = _tally(records, soak, result["window"])
    print(f"{'route':<20} {'answers':>8} {'p50 ms':>8} {'p99 ms':>8} {'errors':>7}")
    for route in [PROBE, *(name for name, _ in ROUTES)]:
        values = tally.latencies[route]
        print(
            f"{route:<20} {len(values):>8} {1e3 * _percentile(values, 0.5):>8.1f} "
            f"{1e3 * _percentile(values, 0.99):>8.1f} {tally.errors.get(route, 0):>7}"
        )
    print("(load routes: as their loaded client processes see them)")
    print(f"POST /jobs errors: {soak.job_errors}")
    begin, end = result["window"]
    up = [r for r in probe if not soak.is_down(r[1], r[2])]
    windows = []
    t = begin
    while t < end:
        values = _latencies(up, t, t + WINDOW)
        windows.append(f"{t - begin:.0f}s:{1e3 * _percentile(values, 0.99):.0f}")
        t += WINDOW
    print(f"/robot probe p99 per {WINDOW:g} s (ms, start of window): " + ", ".join(windows))
    for minute in range(int(options.minutes + 0.999)):
        values = _latencies(up, begin + 60 * minute, min(end, begin + 60 * (minute + 1)))
        if values:
            p99 = _percentile(values, 0.99)
            print(
                f"  minute {minute + 1}: /robot probe p99 {1e3 * p99:6.1f} ms "
                f"({p99 / idle:5.1f} x idle), {len(values)} answers"
            )
    print(f"errors: {sum(tally.errors.values()) + soak.job_errors} (samples: {tally.samples[:3]})")
    print(
        f"shed with 503 busy: {tally.shed}; requests while the server was down (SIGKILL until "
        f"it answered again, counted apart): {tally.while_down}"
    )
    if soak.rss:
        values = [r for _, _, r in soak.rss]
        print(f"RSS server+workers: first {values[0]:.0f} MiB, last {values[-1]:.0f} MiB")
        for pid in dict.fromkeys(p for _, p, _ in soak.rss):  # each server process in turn
            own = [(t, r) for t, p, r in soak.rss if p == pid]
            settled = [r for t, r in own if t >= own[0][0] + RSS_WARM_UP] or [own[-1][1]]
            print(
                f"  server {pid} ({own[0][0]:.0f}-{own[-1][0]:.0f} s): from {RSS_WARM_UP:.0f} s "
                f"after its first sample, first {settled[0]:.0f} / min {min(settled):.0f} / "
                f"max {max(settled):.0f} / last {settled[-1]:.0f} MiB "
                f"({100 * (max(settled) / min(settled) - 1):.1f}% spread)"
            )
        print("  samples: " + ", ".join(f"{t:.0f}s:{r:.0f}" for t, _, r in soak.rss[::4]))
    if soak.main_thread:
        ran = sum(soak.main_thread[p][0] - soak.main_thread_first[p][0] for p in soak.main_thread)
        waited = sum(
            soak.main_thread[p][1] - soak.main_thread_first[p][1] for p in soak.main_thread
        )
        print(
            f"server main thread (event loop) during the soak: on a CPU {ran / 1e9:.1f} s, "
            f"runnable but waiting for a CPU {waited / 1e9:.1f} s"
        )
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
    parser.add_argument("--clients", type=int, default=100, help="concurrent load clients")
    parser.add_argument(
        "--load-processes", type=int, default=4, help="processes the load clients share"
    )
    parser.add_argument(
        "--probe-rate", type=float, default=20.0, help="/robot probe requests per s"
    )
    parser.add_argument(
        "--idle-seconds", type=float, default=10.0, help="idle baseline of the probe (s)"
    )
    parser.add_argument(
        "--nice-phase-seconds",
        type=float,
        default=15.0,
        help="length of each /ik throughput phase by worker niceness (s); 0 skips them",
    )
    parser.add_argument(
        "--load-nice",
        type=int,
        default=10,
        help="niceness of the load processes and the Dask cluster (default 10; 0: the server's)",
    )
    args = parser.parse_args()
    options = Options(
        minutes=args.minutes,
        clients=args.clients,
        load_processes=max(1, args.load_processes),
        probe_rate=args.probe_rate,
        idle_seconds=args.idle_seconds,
        nice_phase_seconds=args.nice_phase_seconds,
        load_nice=max(0, args.load_nice),
    )
    with tempfile.TemporaryDirectory(prefix="api-soak-") as workdir:
        result = asyncio.run(_soak(options, Path(workdir)))
    _report(result, options)


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    main()
