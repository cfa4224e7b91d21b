"""Soak of the hardware path: ``python -m app serve --device serial:PORT`` against
``python -m app emulator`` (its own process, as the bridge is another computer) under load.

The emulator's wire (``--transport``): ``socket`` (default) serves the link protocol over TCP
on 127.0.0.1 (``--device serial:socket://127.0.0.1:PORT``), which takes the link's bytes at
once; ``pty`` serves it on a pseudo-terminal, which a loaded machine was measured delivering up
to 230 ms late, so a watchdog trip there may be the emulator's wire rather than the link (the
pty baseline below measures that lateness in the same run).

The load, all at once: a fresh kernel cache (the server and its job workers compile kernels at
start-up, REST IK with several methods compiles more), REST clients on /ik, /fk, /grow,
/paths/svg and /paths/plan (LED plans), the studio target moved over REST (so the control loop
streams SET_TARGETS), an ``ik_batch`` job every few seconds, and websocket clients on the
studio through the front door (``/studio/``; the studio streams its scene to each like a
browser tab).

The emulator records the time between consecutive valid frames (what the bridge watchdog
measures, 150 ms); reported: gap p50/p99/max and watchdog trips, at start-up (until the server
answers) and over the whole run. Goal: 0 trips, max gap <= 100 ms.

    .venv/bin/python benchmarks/serial_soak.py [--seconds 600] [--clients 8] [--tabs 3] \
        [--transport socket|pty] [--warm-kernels] [--json]
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
from _harness import free_port

from core import Robot, pick_and_place_targets

REPO = Path(__file__).resolve().parents[1]
ROBOT = Robot()
TARGETS = [
    {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
    for t in pick_and_place_targets(ROBOT, steps=40)
]
SVG = (
    '<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 40 20">'
    '<path d="M2 18 L10 2 L18 18 M24 2 C40 2 40 18 24 18"/></svg>'
)
METHODS = ("cost3", "cost1", "cost2", "cost3")
PROBE = """
import json, os, sys, time
sys.path.insert(0, os.getcwd())
from app.process.realtime import request_realtime
request_realtime()
late, end = [], time.monotonic() + float(sys.argv[1])
while time.monotonic() < end:
    t = time.monotonic()
    time.sleep(0.01)
    late.append(time.monotonic() - t - 0.01)
late.sort()
json.dump({"p50": late[len(late) // 2], "p99": late[int(len(late) * 0.99)], "max": late[-1]},
          open(sys.argv[2], "w"))
"""
"""The baseline, measured in the same run: how late a real-time process's 10 ms sleeps wake
on this machine under this load (the floor under any heartbeat gap)."""
PTY_PROBE = """
import json, os, select, sys, time, tty
sys.path.insert(0, os.getcwd())
from app.process.realtime import request_realtime
request_realtime()
master, slave = os.openpty()
tty.setraw(slave)
if os.fork() == 0:  # the writer, a process of its own like the link process: 25 lines a second
    end = time.monotonic() + float(sys.argv[1])
    while time.monotonic() < end:
        os.write(slave, f"{time.monotonic():.6f}\\n".encode())
        time.sleep(0.04)
    os._exit(0)
late, end, rest = [], time.monotonic() + float(sys.argv[1]) + 0.5, b""
while time.monotonic() < end:
    if select.select([master], [], [], 0.1)[0]:
        now = time.monotonic()
        *lines, rest = (rest + os.read(master, 4096)).split(b"\\n")
        late += [now - float(line) for line in lines if line]
late.sort()
json.dump({"p50": late[len(late) // 2], "p99": late[int(len(late) * 0.99)], "max": late[-1]},
          open(sys.argv[2], "w"))
"""
"""The second baseline, same run: how late a pty delivers a real-time process's line to another
(the emulator's wire; a real bridge's UART takes the host's bytes at once)."""


async def _rest_client(client: httpx.AsyncClient, until: float, counts: dict[str, int]) -> None:
    while time.monotonic() < until:
        route = random.choice(("ik", "ik", "fk", "grow", "svg", "plan"))
        try:
            if route == "ik":
                body = {"target": random.choice(TARGETS), "method": random.choice(METHODS)}
                r = await client.post("/api/v1/ik", json=body)
            elif route == "fk":
                tendons = [[random.uniform(0, 0.05) for _ in range(3)] for _ in range(3)]
                r = await client.post("/api/v1/fk", json={"tendons": tendons})
            elif route == "grow":
                path = [{"length": 0.25, "curvature": random.uniform(0.5, 4.0), "direction": 0.3}]
                r = await client.post("/api/v1/grow", json={"path": path, "steps": 10})
            elif route == "svg":
                r = await client.post(
                    "/api/v1/paths/svg", content=SVG, headers={"content-type": "image/svg+xml"}
                )
            else:
                r = await client.post("/api/v1/paths/text", json={"text": "OS"})
                if r.status_code == 200:
                    strokes = r.json()["strokes"]
                    r = await client.post("/api/v1/paths/plan", json={"strokes": strokes})
            counts[f"{route} {r.status_code}"] = counts.get(f"{route} {r.status_code}", 0) + 1
        except httpx.HTTPError as exc:
            counts[f"{route} {type(exc).__name__}"] = counts.get(route, 0) + 1
        await asyncio.sleep(random.uniform(0.0, 0.1))


async def _teleop(client: httpx.AsyncClient, until: float, counts: dict[str, int]) -> None:
    """Move the studio target along the pick-and-place path (the loop drives the arm)."""
    k = 0
    while time.monotonic() < until:
        with contextlib.suppress(httpx.HTTPError):
            r = await client.post("/api/v1/studio/target", json=TARGETS[k % len(TARGETS)])
            counts[f"target {r.status_code}"] = counts.get(f"target {r.status_code}", 0) + 1
        k += 1
        await asyncio.sleep(0.2)


async def _jobs(client: httpx.AsyncClient, until: float, counts: dict[str, int]) -> None:
    while time.monotonic() < until:
        params = {"targets": random.sample(TARGETS, 20), "method": random.choice(METHODS)}
        with contextlib.suppress(httpx.HTTPError):
            r = await client.post("/api/v1/jobs", json={"kind": "ik_batch", "params": params})
            counts[f"job {r.status_code}"] = counts.get(f"job {r.status_code}", 0) + 1
        await asyncio.sleep(3.0)


async def _tab(url: str, until: float, counts: dict[str, int]) -> None:
    """A websocket client on the studio, reading everything it is sent (like a browser tab)."""
    import viser
    import websockets

    protocol = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
    while time.monotonic() < until:
        try:
            async with websockets.connect(url, max_size=None, subprotocols=protocol) as ws:
                while time.monotonic() < until:
                    with contextlib.suppress(TimeoutError):
                        await asyncio.wait_for(ws.recv(), timeout=1.0)
                        counts["tab messages"] = counts.get("tab messages", 0) + 1
        except (OSError, websockets.WebSocketException) as exc:
            counts[f"tab {type(exc).__name__}"] = counts.get(f"tab {type(exc).__name__}", 0) + 1
            await asyncio.sleep(1.0)


async def _load(api: str, viser: str, *, seconds: float, clients: int, tabs: int) -> dict:
    until = time.monotonic() + seconds
    counts: dict[str, int] = {}
    async with httpx.AsyncClient(base_url=api, timeout=60) as client:
        tasks = [_rest_client(client, until, counts) for _ in range(clients)]
        tasks += [_teleop(client, until, counts), _jobs(client, until, counts)]
        tasks += [_tab(viser, until, counts) for _ in range(tabs)]
        await asyncio.gather(*tasks)
    return counts


def _read_stats(path: Path) -> dict[str, Any]:
    for _ in range(50):
        with contextlib.suppress(FileNotFoundError, json.JSONDecodeError):
            return json.loads(path.read_text())
        time.sleep(0.1)
    return {}


TRANSPORTS = ("socket", "pty")
"""The emulator's wires: TCP on 127.0.0.1, or a pseudo-terminal."""


def soak(
    *,
    seconds: float,
    clients: int,
    tabs: int,
    transport: str = "socket",
    fresh_kernels: bool = True,
    log: Any = print,
) -> dict[str, Any]:
    """Run the emulator, the server and the load; returns the emulator's view.

    Args:
        seconds: Load duration (s).
        clients: Concurrent REST clients.
        tabs: Websocket clients on the studio.
        transport: The emulator's wire, ``socket`` or ``pty``.
        fresh_kernels: Start with an empty kernel cache (compiles at start-up and under
            load); False uses the user's cache.
        log: Prints a line.
    """
    if transport not in TRANSPORTS:
        raise ValueError(f"transport: expected one of {TRANSPORTS}, got {transport!r}")
    tmp = Path(tempfile.mkdtemp(prefix="serial-soak-"))
    stats_file = tmp / "emulator.json"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    wire = ["--listen", "127.0.0.1:0"] if transport == "socket" else []
    emulator = subprocess.Popen(
        [sys.executable, "-m", "app", "emulator", "--realtime", "--stats", str(stats_file), *wire],
        cwd=REPO,
        env=env,
        stdout=subprocess.PIPE,
        text=True,
    )
    server: subprocess.Popen[str] | None = None
    try:
        assert emulator.stdout is not None
        port = emulator.stdout.readline().strip()
        api_port, viser_port = free_port(), free_port()
        command = [
            sys.executable, "-m", "app", "serve", "--device", f"serial:{port}",
            "--api-port", str(api_port), "--viser-port", str(viser_port),
            "--db", str(tmp / "studio.db"),
        ]  # fmt: skip
        if fresh_kernels:
            command += ["--kernel-cache", str(tmp / "kernels")]
        t0 = time.monotonic()
        server_log = (tmp / "server.log").open("w")  # never a pipe nobody reads
        server = subprocess.Popen(
            command, cwd=REPO, env=env, stdout=server_log, stderr=subprocess.STDOUT, text=True
        )
        api = f"http://127.0.0.1:{api_port}"
        while True:
            if server.poll() is not None:
                log_text = (tmp / "server.log").read_text()[-2000:]
                raise RuntimeError(f"server exited with {server.returncode}:\n{log_text}")
            with contextlib.suppress(httpx.HTTPError):
                if httpx.get(f"{api}/api/v1/studio/state", timeout=2).status_code == 200:
                    break
            time.sleep(0.2)
        time.sleep(1.5)  # the emulator writes its statistics every second
        startup = _read_stats(stats_file)
        ready = time.monotonic() - t0
        log(
            f"{transport} wire {port}; server ready after {ready:.1f} s; start-up: {_line(startup)}"
        )
        probe_file = tmp / "probe.json"
        probe = subprocess.Popen(
            [sys.executable, "-c", PROBE, str(seconds), str(probe_file)], cwd=REPO, env=env
        )
        pty_file = tmp / "pty.json"
        pty_probe = subprocess.Popen(
            [sys.executable, "-c", PTY_PROBE, str(seconds), str(pty_file)], cwd=REPO, env=env
        )
        counts = asyncio.run(
            _load(
                api,
                f"ws://127.0.0.1:{api_port}/studio/",
                seconds=seconds,
                clients=clients,
                tabs=tabs,
            )
        )
        time.sleep(1.5)
        total = _read_stats(stats_file)
        device = httpx.get(f"{api}/api/v1/studio/state", timeout=10).json()["device"]
        log(f"after {seconds:.0f} s of load: {_line(total)}")
        probe.wait(timeout=60)
        floor = json.loads(probe_file.read_text())
        log(
            f"baseline, same run: a real-time 10 ms sleeper woke late by p50 "
            f"{floor['p50'] * 1e3:.1f} ms, p99 {floor['p99'] * 1e3:.1f} ms, max "
            f"{floor['max'] * 1e3:.1f} ms; link max gap / (40 ms + sleeper max): "
            f"{total.get('max', 0.0) / (0.04 + floor['max']):.2f}"
        )
        pty_probe.wait(timeout=60)
        pty = json.loads(pty_file.read_text())
        log(
            f"baseline, same run: a pty delivered a real-time writer's lines late by p50 "
            f"{pty['p50'] * 1e3:.1f} ms, p99 {pty['p99'] * 1e3:.1f} ms, max "
            f"{pty['max'] * 1e3:.1f} ms (the emulator's wire)"
        )
        log("load average (1, 5, 15 min): " + ", ".join(f"{x:.2f}" for x in os.getloadavg()))
        log("requests: " + ", ".join(f"{k}: {v}" for k, v in sorted(counts.items())))
        log(
            f"device: connected={device.get('connected')} estopped={device.get('estopped')} "
            f"why={[r['code'] for r in device.get('why', [])]} link={device.get('link')}"
        )
        log("device log: " + " | ".join(device.get("faults", [])[-6:]))
        return {
            "transport": transport,
            "load_average": os.getloadavg(),
            "startup": startup,
            "total": total,
            "device": device,
            "requests": counts,
            "platform_lateness": floor,
            "pty_delivery": pty,
        }
    finally:
        if server is not None:
            server.send_signal(signal.SIGINT)
            try:
                server.wait(timeout=20)
            except subprocess.TimeoutExpired:
                server.kill()
        emulator.terminate()
        emulator.wait(timeout=10)


def _line(stats: dict[str, Any]) -> str:
    if not stats.get("n"):
        return f"no frames yet, {stats.get('watchdog_trips', 0)} watchdog trips"
    return (
        f"{stats['watchdog_trips']} watchdog trips, {stats.get('over_watchdog', 0)} gaps over "
        f"the watchdog; frame gaps p50 {stats['p50'] * 1e3:.1f} ms, "
        f"p99 {stats['p99'] * 1e3:.1f} ms, max {stats['max'] * 1e3:.1f} ms (n={stats['n']})"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=600.0, help="load duration (s)")
    parser.add_argument("--clients", type=int, default=8, help="concurrent REST clients")
    parser.add_argument("--tabs", type=int, default=3, help="websocket clients on the studio")
    parser.add_argument("--json", action="store_true", help="print the result as JSON last")
    parser.add_argument(
        "--transport",
        choices=TRANSPORTS,
        default="socket",
        help="the emulator's wire: TCP on 127.0.0.1 (default) or a pty",
    )
    parser.add_argument(
        "--warm-kernels", action="store_true", help="use the user's kernel cache (no compiles)"
    )
    args = parser.parse_args()
    result = soak(
        seconds=args.seconds,
        clients=args.clients,
        tabs=args.tabs,
        transport=args.transport,
        fresh_kernels=not args.warm_kernels,
    )
    total = result["total"]
    ok = total.get("watchdog_trips", 1) == 0 and total.get("max", 1.0) <= 0.1
    print(f"goal (0 trips, max gap <= 100 ms): {'met' if ok else 'NOT met'}")
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
