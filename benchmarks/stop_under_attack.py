"""The operator's e-stop against a server under attack, and a copied session cookie replayed.

Run: ``.venv/bin/python benchmarks/stop_under_attack.py [--stops 20]``

A real ``python -m app serve`` (simulator, an API token, loopback) is started as a subprocess;
the attacks come from other processes, the operator's requests from this one, each
``POST /api/v1/device/stop`` on a connection of its own with ``Authorization: Bearer <token>``
(as ``curl`` sends it) and timed from before connecting to its answer. Goal: every stop answered
200 within 100 ms.

1. Start-up: ``POST /api/v1/device/stop`` every 10 ms from the launch of the server, until the
   studio is up: when the first stop is answered, how long each took while the studio was
   still being built (``/api/v1/studio/state`` answered 503 "starting" right after it), and
   that once the studio is up the device is still stopped and a target is refused (409).
2. Baseline: the same stops against the idle server.
3. Idle connections: another process holds ``--idle`` (default 1,000) TCP connections open,
   sending nothing, and opens a new one for every one the server closes.
4. Lockout: another process sends wrong bearer tokens as fast as it can, so that this address
   must wait (429) for any other request that presents a token.
5. A copied cookie: a session cookie replayed (``Cookie`` and ``Origin`` headers, as curl
   would) after ``POST /logout``, and after a restart of the server with the same token.

Each attack's figures are printed next to the baseline's (ratio of medians).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import secrets
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import httpx
from _harness import checkout_env, free_port

ROOT = Path(__file__).resolve().parents[1]
GOAL = 0.100
"""Seconds within which every stop must be answered."""

_IDLE_HOLDER = """
import selectors, socket, sys
port, count = int(sys.argv[1]), int(sys.argv[2])
selector = selectors.DefaultSelector()
selector.register(sys.stdin, selectors.EVENT_READ)
def open_one():
    sock = socket.create_connection(("127.0.0.1", port))
    sock.setblocking(False)
    selector.register(sock, selectors.EVENT_READ)
for _ in range(count):
    open_one()
print("ready", flush=True)
reopened = 0
while True:
    for key, _ in selector.select():
        if key.fileobj is sys.stdin:
            print(reopened, flush=True)
            raise SystemExit(0)
        sock = key.fileobj
        try:
            data = sock.recv(1)
        except OSError:
            data = b""
        if not data:
            selector.unregister(sock)
            sock.close()
            open_one()
            reopened += 1
"""
"""Holds ``count`` idle connections to ``port``, reopening each the server closes; prints how
many it reopened when its stdin closes."""

_GUESSER = """
import sys, httpx
port = int(sys.argv[1])
url = f"http://127.0.0.1:{port}/api/v1/robot"
statuses = {}
with httpx.Client() as client:
    print("ready", flush=True)
    import selectors
    selector = selectors.DefaultSelector()
    selector.register(sys.stdin, selectors.EVENT_READ)
    n = 0
    while not selector.select(timeout=0):
        r = client.get(url, headers={"authorization": f"Bearer wrong-guess-{n:012d}"})
        statuses[r.status_code] = statuses.get(r.status_code, 0) + 1
        n += 1
print(statuses, flush=True)
"""
"""Sends wrong bearer tokens to ``port`` until its stdin closes; prints the answers' counts."""


class Server:
    """``python -m app serve`` in a session of its own, until :meth:`stop`."""

    def __init__(self, *, port: int, token_file: Path, db: Path, log: Path) -> None:
        command = [sys.executable, "-m", "app", "serve", "--port", str(port)]
        command += ["--viser-port", str(free_port()), "--db", str(db)]
        command += ["--api-token-file", str(token_file)]
        self.base = f"http://127.0.0.1:{port}"
        self._log = log.open("a")
        self.launched = time.perf_counter()
        self.process = subprocess.Popen(
            command,
            cwd=ROOT,
            env=checkout_env(),
            stdout=self._log,
            stderr=self._log,
            start_new_session=True,
        )

    def stop(self) -> None:
        self.process.send_signal(signal.SIGINT)
        try:
            self.process.wait(timeout=60)
        except subprocess.TimeoutExpired:
            self.process.kill()
        with contextlib.suppress(ProcessLookupError):
            os.killpg(self.process.pid, signal.SIGKILL)  # its workers too
        self._log.close()


_OPERATOR = httpx.Client(timeout=30)
"""The operator's client: every stop on a connection of its own (``Connection: close``), as
curl makes one, without building a new client (and its TLS context) each time."""


def _stop(base: str, token: str) -> tuple[int, float]:
    """One operator's stop on a fresh connection: (status, seconds)."""
    headers = {"authorization": f"Bearer {token}", "connection": "close"}
    t0 = time.perf_counter()
    r = _OPERATOR.post(f"{base}/api/v1/device/stop", headers=headers)
    return r.status_code, time.perf_counter() - t0


def _stops(base: str, token: str, count: int) -> list[tuple[int, float]]:
    results = []
    for _ in range(count):
        results.append(_stop(base, token))
        time.sleep(0.05)
    return results


def _line(label: str, results: list[tuple[int, float]], baseline: float | None) -> float:
    times = [t for _, t in results]
    codes = sorted({code for code, _ in results})
    median = statistics.median(times)
    within = sum(1 for code, t in results if code == 200 and t <= GOAL)
    ratio = f"  x{median / baseline:.2f} baseline" if baseline else ""
    print(
        f"  {label:<34} {len(results):3d} stops, status {codes}, median {median * 1e3:6.1f} ms,"
        f" max {max(times) * 1e3:6.1f} ms, {within}/{len(results)} 200 within"
        f" {GOAL * 1e3:.0f} ms{ratio}",
        flush=True,
    )
    return median


def _attacker(code: str, port: int, *args: str) -> subprocess.Popen[str]:
    process = subprocess.Popen(
        [sys.executable, "-c", code, str(port), *args],
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env=checkout_env(),
    )
    assert process.stdout is not None
    if process.stdout.readline().strip() != "ready":
        raise RuntimeError("the attacking process did not start")
    return process


def _end(process: subprocess.Popen[str]) -> str:
    assert process.stdin is not None and process.stdout is not None
    process.stdin.close()
    report = process.stdout.read().strip()
    process.wait(timeout=60)
    return report


def _start_up(server: Server, token: str) -> None:
    """Stops from the launch until the studio is up (figure 1)."""
    bearer = {"authorization": f"Bearer {token}"}
    answered: list[tuple[float, int, float]] = []  # (sent after launch, status, seconds)
    refused = 0
    while True:
        sent = time.perf_counter() - server.launched
        try:
            code, took = _stop(server.base, token)
        except httpx.TransportError:
            refused += 1  # not listening yet: the command line is still being read
            if sent > 240:
                raise RuntimeError("the server did not start") from None
            time.sleep(0.01)
            continue
        answered.append((sent, code, took))
        if httpx.get(f"{server.base}/api/v1/studio/state", headers=bearer).status_code == 200:
            break  # this stop may have come after the studio was up: not counted below
        time.sleep(0.01)
    up = time.perf_counter() - server.launched
    sent, code, took = answered[0]
    print(f"  first stop answered {code}: sent {sent:.2f} s after launch ({refused} refused")
    print(f"    before), answered {took:.2f} s later, while the process still started")
    print(f"  launch -> studio up                {up:.2f} s")
    building = [(code, took) for _, code, took in answered[1:-1]]
    if building:
        _line("stops while the studio is built", building, None)
    device = httpx.get(f"{server.base}/api/v1/device", headers=bearer).json()
    target = {"position": [0.05, 0.0, 0.35], "axis": [0, 0, 1]}
    moved = httpx.post(f"{server.base}/api/v1/studio/target", json=target, headers=bearer)
    print(
        f"  once up: device estopped {device['estopped']}, a target answered"
        f" {moved.status_code} (409: refused, the arm stays stopped)"
    )


def _replay(base: str, port: int, session: str) -> int:
    """A copied session cookie sent as curl would: the status of a stop with it."""
    headers = {"cookie": f"origami_session_{port}={session}", "origin": base}
    return httpx.post(f"{base}/api/v1/studio/stop", headers=headers).status_code


def _login(base: str, token: str) -> str:
    r = httpx.post(f"{base}/login", json={"token": token})
    r.raise_for_status()
    return r.headers["set-cookie"].split("=", 1)[1].split(";", 1)[0]


def _wait_until(condition: Callable[[], bool], what: str) -> None:
    deadline = time.monotonic() + 240
    while not condition():
        if time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}")
        time.sleep(0.05)


def _answers(base: str, token: str) -> bool:
    try:
        r = httpx.get(f"{base}/api/v1/studio/state", headers={"authorization": f"Bearer {token}"})
    except httpx.TransportError:
        return False
    return r.status_code == 200


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--stops", type=int, default=20, help="stops per phase (default 20)")
    parser.add_argument("--idle", type=int, default=1000, help="idle connections (default 1000)")
    args = parser.parse_args()
    token = secrets.token_urlsafe(24)
    port = free_port()
    with tempfile.TemporaryDirectory(prefix="stop-under-attack-") as tmp:
        token_file = Path(tmp) / "token"
        token_file.write_text(token + "\n")
        log = Path(tmp) / "serve.log"

        def serve() -> Server:
            return Server(port=port, token_file=token_file, db=Path(tmp) / "jobs.db", log=log)

        print(f"load average before: {os.getloadavg()[0]:.2f}")
        print("1. start-up (stops from the launch):")
        server = serve()
        try:
            _start_up(server, token)
            print("2. baseline (idle server):")
            baseline = _line("stops", _stops(server.base, token, args.stops), None)

            print("5a. a copied session cookie, replayed:")
            session = _login(server.base, token)
            before = _replay(server.base, port, session)
            headers = {"cookie": f"origami_session_{port}={session}", "origin": server.base}
            httpx.post(f"{server.base}/logout", headers=headers)
            after = _replay(server.base, port, session)
            print(f"  before logout {before}, after logout {after}")
            kept = _login(server.base, token)

            print(f"3. {args.idle} idle connections held open by another process:")
            holder = _attacker(_IDLE_HOLDER, port, str(args.idle))
            try:
                results = _stops(server.base, token, args.stops)
                robot = httpx.get(
                    f"{server.base}/api/v1/robot", headers={"authorization": f"Bearer {token}"}
                ).status_code
            finally:
                reopened = _end(holder)
            _line("stops", results, baseline)
            print(f"  GET /robot meanwhile {robot}; the holder reopened {reopened} connections")

            print("4. lockout (another process sending wrong tokens):")
            guesser = _attacker(_GUESSER, port)
            try:
                bearer = {"authorization": f"Bearer {token}"}
                _wait_until(
                    lambda: (
                        httpx.get(f"{server.base}/api/v1/robot", headers=bearer).status_code == 429
                    ),
                    "the lockout",
                )
                results = _stops(server.base, token, args.stops)
                robot = httpx.get(f"{server.base}/api/v1/robot", headers=bearer).status_code
            finally:
                guessed = _end(guesser)
            _line("stops", results, baseline)
            print(f"  GET /robot with the right token meanwhile {robot}; guesses {guessed}")
        finally:
            server.stop()

        print("5b. the cookie of a session open at the restart, replayed after it:")
        server = serve()
        try:
            _wait_until(lambda: _answers(server.base, token), "the restarted server")
            print(f"  after restart {_replay(server.base, port, kept)}")
        finally:
            server.stop()
        print(f"load average after: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
