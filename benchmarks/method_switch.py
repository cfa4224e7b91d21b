"""Longest control-loop frame while the studio's IK method is switched during a gizmo drag.

Runs the real studio (a viser server on a free port, no browser) on the simulator with its
control loop at the studio's rate, in a fresh process, while a driver moves the target like a
drag. Once the studio's background preload of every method's kernels is done (its time is
printed), it switches the method cost3 -> dls -> cost2 -> cost1 -> dls_fixed -> cost3 through the
controller, as the studio's dropdown does, and prints the longest frame (the interval between
two loop iterations) around each switch. Baseline, same run: the longest frame of a drag of the
same length with no switch. Each process is run with the kernel cache off (every switch
compiles) and with a cache that a first, unmeasured run filled.

    .venv/bin/python benchmarks/method_switch.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _harness import checkout_env

ROOT = Path(__file__).resolve().parent.parent
METHODS = ("dls", "cost2", "cost1", "dls_fixed", "cost3")
FRAME_BUDGET = 0.050
"""Longest acceptable control-loop frame (s)."""

_SCENARIO = """
import json, socket, threading, time
import numpy as np
from app.devices.motion_refused import MotionRefused
from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.scenes.robots import load_robot
from app.studio.studio import Studio
from core import Target

robot = load_robot()
controller = StudioController(robot, SimulatorDevice(robot))
with socket.socket() as s:
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
studio = Studio(controller, port=port)
times = []
methods = []
controller.add_frame_listener(lambda f: (times.append(f.time), methods.append(f.method)))
controller.start()
centre = controller.loop.target.position.copy()
stop = threading.Event()

refusals = []

def drag():
    a = 0.0
    while not stop.wait(1 / 60):
        a += 0.05
        p = centre + 0.03 * np.array([np.cos(a) - 1.0, np.sin(a), 0.0])
        try:
            controller.set_target(Target(position=p, axis=[0, 0, 1]), source="bench")
        except MotionRefused as exc:  # e.g. the e-stop: the drag goes on, as a user's would
            refusals.append(exc.reason)

driver = threading.Thread(target=drag, daemon=True)
driver.start()
deadline = time.monotonic() + 300.0
while len(times) < 45 and time.monotonic() < deadline:  # the studio's first frames (the first
    time.sleep(0.05)  # cost3 solve, compiled when the cache is off; the first scene push)

ready_at = time.monotonic()
while not studio.kernels_ready and time.monotonic() < deadline:  # the background preload
    time.sleep(0.05)
preload = time.monotonic() - ready_at

def longest(t0, t1):
    t = np.array([x for x in times if t0 <= x <= t1])
    return float(np.diff(t).max()) if t.size > 1 else float("nan")

t0 = time.monotonic()
time.sleep(2.0)
baseline = longest(t0, time.monotonic())
switches = []
for method in {methods!r}:
    t0 = time.monotonic()
    controller.set_method(method)
    while controller.loop.method != method or not methods or methods[-1] != method:
        if time.monotonic() - t0 > 120.0:
            raise SystemExit(f"switch to {{method}}: no frame with it after 120 s")
        time.sleep(0.005)
    applied = time.monotonic() - t0
    time.sleep(0.5)
    switches.append({{"method": method, "longest": longest(t0, time.monotonic()),
                      "applied": applied}})
stop.set()
driver.join()
controller.close()
studio.stop()
print("RESULT " + json.dumps({{"baseline": baseline, "switches": switches, "preload": preload,
                              "frames": len(times), "refusals": len(refusals)}}))
"""


def measure(cache: str) -> dict:
    """One fresh process with ``ORIGAMI_KERNEL_CACHE=cache``: baseline and per-switch frames."""
    done = subprocess.run(
        [sys.executable, "-c", _SCENARIO.format(methods=METHODS)],
        cwd=ROOT,
        env=checkout_env(ORIGAMI_KERNEL_CACHE=cache),
        capture_output=True,
        text=True,
        check=False,
    )
    line = next((s for s in done.stdout.splitlines() if s.startswith("RESULT ")), None)
    if done.returncode != 0 or line is None:
        raise RuntimeError(f"exit {done.returncode}: {done.stderr[-3000:]}")
    return json.loads(line.removeprefix("RESULT "))


def main() -> None:
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="method-switch-") as tmp:
        cache = str(Path(tmp) / "kernels")
        off = measure("off")
        measure(cache)  # fills the cache (unmeasured)
        cached = measure(cache)
    load = ", ".join(
        f"{a:.2f} -> {b:.2f}" for a, b in zip(load_before, os.getloadavg(), strict=True)
    )
    print("Longest control-loop frame around an IK method switch (studio on the simulator):")
    print(f"load average (1, 5, 15 min) before -> after: {load}")
    header = f"{'switch to':<12} {'cache off':>18} {'cached':>18}   (switch applied after)"
    print(header)
    print("-" * len(header))
    for a, b in zip(off["switches"], cached["switches"], strict=True):
        print(
            f"{a['method']:<12} {1e3 * a['longest']:15.1f} ms {1e3 * b['longest']:15.1f} ms"
            f"   ({a['applied']:.2f} s off, {b['applied']:.2f} s cached)"
        )
    print(f"{'no switch':<12} {1e3 * off['baseline']:15.1f} ms {1e3 * cached['baseline']:15.1f} ms")
    print(
        f"background preload of every method after start: {off['preload']:.1f} s cache off, "
        f"{cached['preload']:.1f} s cached (switches are measured after it)"
    )
    for name, run in (("cache off", off), ("cached", cached)):
        worst = max(s["longest"] for s in run["switches"])
        print(
            f"{name}: worst switch frame {1e3 * worst:.1f} ms = {worst / run['baseline']:.2f}x "
            f"the no-switch baseline; budget {1e3 * FRAME_BUDGET:.0f} ms: "
            f"{'met' if worst <= FRAME_BUDGET else 'NOT met'}"
        )


if __name__ == "__main__":
    main()
