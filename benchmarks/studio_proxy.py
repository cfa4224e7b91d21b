"""The studio's websocket through the front door's proxy against viser's own port.

Run: ``.venv/bin/python benchmarks/studio_proxy.py [--seconds 10]``

One studio on the simulator with its control loop running and its target going round a
circle (as a dragged gizmo moves it), served as ``python -m app serve``
serves it (viser gated to the proxy, the API with a token on another port). Two clients read
the studio's stream for the same seconds at once: one straight from viser's port (with the
proxy's secret, as the proxy itself does), one through the public port. Prints messages and
MiB per second of each, the ratio proxy / direct (1.0: the proxy keeps up), and the time
from connecting to the first message (the scene's replay) of each.
"""

from __future__ import annotations

import argparse
import asyncio
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import viser
import websockets
from websockets.asyncio.client import connect

TOKEN = "benchmark-token-of-the-proxy"
PROTOCOL = [websockets.Subprotocol(f"viser-v{viser.__version__}")]


async def _read(uri: str, headers: dict[str, str], seconds: float) -> tuple[int, int, float]:
    """(messages, bytes, seconds to the first message) read from ``uri`` for ``seconds``."""
    t0 = time.perf_counter()
    first = float("nan")
    count = size = 0
    async with connect(uri, subprotocols=PROTOCOL, additional_headers=headers, max_size=None) as ws:
        end = time.perf_counter() + seconds
        while (left := end - time.perf_counter()) > 0:
            try:
                message = await asyncio.wait_for(ws.recv(), left)
            except TimeoutError:
                break
            if count == 0:
                first = time.perf_counter() - t0
            count += 1
            size += len(message)
    return count, size, first


async def _both(
    direct: str, secret: dict[str, str], proxied: str, seconds: float
) -> tuple[tuple[int, int, float], tuple[int, int, float]]:
    return await asyncio.gather(
        _read(direct, secret, seconds),
        _read(proxied, {"authorization": f"Bearer {TOKEN}"}, seconds),
    )


def _circle(controller: Any, stop: threading.Event) -> None:
    """Move the target round a 3 cm circle at 30 Hz, as a dragged gizmo does."""
    import numpy as np

    from core import Target

    t0 = time.perf_counter()
    while not stop.wait(1 / 30):
        a = 2.0 * np.pi * 0.25 * (time.perf_counter() - t0)
        position = [0.03 * np.cos(a), 0.03 * np.sin(a), 0.38]
        controller.set_target(Target(position=position, axis=[0.0, 0.0, 1.0]))


def main() -> None:
    root = Path(__file__).resolve().parents[1]
    sys.path[:0] = [str(root), str(root / "tests")]  # this checkout's app and test helpers
    from origami_testing import front_door

    from app.devices.simulator import SimulatorDevice
    from app.live import StudioController
    from app.studio.proxy_gate import PROXY_SECRET_HEADER, new_proxy_secret
    from app.studio.studio import Studio
    from core import Robot

    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    studio = Studio(controller, port=0)
    controller.start()
    stop_moving = threading.Event()
    threading.Thread(target=_circle, args=(controller, stop_moving), daemon=True).start()
    internal = studio.port
    secret = new_proxy_secret()
    try:
        with (
            tempfile.TemporaryDirectory() as tmp,
            front_door(studio, db_path=Path(tmp) / "j.db", token=TOKEN, secret=secret) as url,
        ):
            results = asyncio.run(
                _both(
                    f"ws://127.0.0.1:{internal}/",
                    {PROXY_SECRET_HEADER: secret},
                    url.replace("http://", "ws://") + "/studio",
                    args.seconds,
                )
            )
    finally:
        stop_moving.set()
        controller.close()
        studio.stop()
    (dc, ds, df), (pc, ps, pf) = results
    s = args.seconds
    print(f"direct: {dc / s:8.1f} msg/s {ds / s / 2**20:7.3f} MiB/s  first message {df:.3f} s")
    print(f"proxy:  {pc / s:8.1f} msg/s {ps / s / 2**20:7.3f} MiB/s  first message {pf:.3f} s")
    print(f"ratio proxy/direct: messages {pc / max(dc, 1):.3f}, bytes {ps / max(ds, 1):.3f}")


if __name__ == "__main__":
    main()
