"""Ctrl-C at any moment of ``python -m app serve``: how long until the process has exited.

Run: ``.venv/bin/python benchmarks/ctrl_c.py [--delays 20] [--busy-loops 2]``

Each row is one fresh server on the simulator (kernels cached, a fresh job database), sent
SIGINT to its whole process group (what a terminal's Ctrl-C does) ``delay`` seconds after
launch, the delays spread evenly over the first ``--last`` seconds (imports, building the
studio, spawning workers). A last row sends it to a server that is up, with a browser's
websocket open on ``/studio/`` and an idle keep-alive connection. The figure is SIGINT to the
exit of the server process, with its exit code (130 is "interrupted"). The baseline, in the same
run: a bare ``python -c`` process sleeping, sent the same signal. ``--busy-loops`` keeps that
many processes spinning meanwhile (a loaded machine).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import viser
import websockets
from _harness import free_port
from websockets.sync.client import connect

ROOT = Path(__file__).resolve().parent.parent
SPIN = "while True: pass"


def _launch(command: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        command,
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
        # A terminal's foreground job: SIGINT handled (a background job inherits it ignored).
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _interrupt(process: subprocess.Popen[str]) -> tuple[float, int | None, str]:
    """(seconds from SIGINT to exit, exit code, last line of stderr); killed after 60 s."""
    t0 = time.perf_counter()
    os.killpg(process.pid, signal.SIGINT)
    try:
        _, err = process.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        _, err = process.communicate()
        return float("inf"), None, "still running after 60 s"
    lines = err.strip().splitlines()
    return time.perf_counter() - t0, process.returncode, lines[-1] if lines else ""


def _server(tmp: Path) -> subprocess.Popen[str]:
    port = str(free_port())
    db = tempfile.mkdtemp(dir=tmp) + "/jobs.db"
    return _launch([sys.executable, "-m", "app", "serve", "--port", port, "--db", db])


def _at_delay(tmp: Path, delay: float) -> tuple[float, int | None, str]:
    launched = time.perf_counter()
    server = _server(tmp)
    time.sleep(max(0.0, delay - (time.perf_counter() - launched)))
    return _interrupt(server)


def _while_serving(tmp: Path) -> tuple[float, int | None, str]:
    server = _server(tmp)
    assert server.stdout is not None
    while not (line := server.stdout.readline()).startswith("Origami Studio:"):
        if not line:
            return float("nan"), server.wait(), "stopped before the studio was up"
    studio_url = line.split(maxsplit=2)[-1].strip()
    base = studio_url.removesuffix("studio/")
    origin = base.rstrip("/")
    protocol = [websockets.Subprotocol(f"viser-v{viser.__version__}")]
    with (
        httpx.Client(base_url=base) as keep_alive,
        connect(
            studio_url.replace("http://", "ws://"),
            subprotocols=protocol,
            additional_headers={"Origin": origin},
            max_size=None,
        ) as ws,
    ):
        ws.recv(timeout=30)  # the scene's replay is streaming
        keep_alive.get("/api/v1/robot").raise_for_status()
        return _interrupt(server)


def _baseline() -> float:
    sleeper = _launch([sys.executable, "-c", "import time; print(1, flush=True); time.sleep(60)"])
    assert sleeper.stdout is not None
    sleeper.stdout.readline()
    return _interrupt(sleeper)[0]


def main() -> None:
    parser = argparse.ArgumentParser(description="SIGINT to exit of python -m app serve")
    parser.add_argument("--delays", type=int, default=20, help="fresh servers (default 20)")
    parser.add_argument("--last", type=float, default=3.0, help="latest delay, s (default 3)")
    parser.add_argument("--busy-loops", type=int, default=0, help="spinning processes")
    args = parser.parse_args()
    spinners = [subprocess.Popen([sys.executable, "-c", SPIN]) for _ in range(args.busy_loops)]
    try:
        baseline = _baseline()
        print(f"load: {args.busy_loops} busy loops; load average {os.getloadavg()[0]:.1f}")
        print(f"baseline: a bare python process exits {baseline * 1000:.0f} ms after SIGINT")
        print(f"{'sent at':>10}  {'exit after':>10}  code  last line of stderr")
        times: list[float] = []
        codes: list[int | None] = []
        with tempfile.TemporaryDirectory() as tmp:
            step = args.last / max(args.delays - 1, 1)
            rows = [(f"{0.05 + i * step:.2f} s", 0.05 + i * step) for i in range(args.delays)]
            for label, delay in [*rows, ("serving", None)]:
                if delay is None:
                    took, code, last = _while_serving(Path(tmp))
                else:
                    took, code, last = _at_delay(Path(tmp), delay)
                times.append(took)
                codes.append(code)
                print(f"{label:>10}  {took * 1000:>7.0f} ms  {code!s:>4}  {last}", flush=True)
        worst = max(times)
        print(
            f"worst: {worst:.2f} s ({worst / baseline:.0f}x the bare process); "
            f"{sum(c == 130 for c in codes)} of {len(codes)} exited 130"
        )
    finally:
        for spinner in spinners:
            spinner.kill()
            spinner.wait()


if __name__ == "__main__":
    main()
