"""Long-exposure trail accuracy in the live studio (simulator): "WPI" planned, played at several
drawing speeds; prints the measured-tip (FK of reported tendons, LED on) deviation from the
strokes. Run: ``.venv/bin/python benchmarks/led_trail_deviation.py`` (about a minute)."""

from __future__ import annotations

import socket
import time

import numpy as np

from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.studio.studio import Studio
from core import Robot


def main() -> None:
    robot = Robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    studio = Studio(controller, port=port)
    controller.start()
    panel = studio.paths_panel
    panel.height.value = 20.0  # mm
    panel.tip_speed.value = 20.0  # mm/s
    try:
        t = time.perf_counter()
        panel.set_text("WPI")
        print(f"text -> strokes (cold: samples the region) {time.perf_counter() - t:.2f} s")
        for speed in (1.0, 4.0, 8.0):
            t = time.perf_counter()
            plan = panel.plan()
            assert plan is not None
            print(f"plan {time.perf_counter() - t:.2f} s, duration {plan.duration:.1f} s")
            panel.trail.clear()
            panel.speed.value = speed
            panel.play()
            playback = controller.loop.playback
            assert playback is not None
            while not playback.status().finished:
                time.sleep(0.1)
            time.sleep(0.3)
            d = panel.trail_deviation()
            print(
                f"speed {speed:g}x: {len(d)} trail points, deviation RMS "
                f"{np.sqrt(np.mean(d**2)) * 1e3:.3f} mm, max {d.max() * 1e3:.3f} mm"
            )
            controller.snap_target_to_tip()
            time.sleep(0.5)
    finally:
        studio.feedback_panel.close()
        controller.close()
        studio.stop()


if __name__ == "__main__":
    main()
