"""Studio first paint in headless Chromium vs a bare viser scene with the same camera.

Both servers run in this process on free ports; one headless Chromium (SwiftShader WebGL, the
flags of ``tests/browser/conftest.py``) opens each in a fresh page, alternately, ``--rounds``
times. First paint is the time from navigation until the 3D view shows the arm's blue-grey
colour (the studio's arm; in the bare scene one box of the same colour where the arm stands).
Baseline, same run: the bare scene, measured the same way.

``--measure screenshot`` (default) polls screenshots: each makes Chromium render a frame for
it, and under software WebGL on a loaded machine one takes several seconds, so the figure is a
count of screenshots as much as a paint time. ``--measure framebuffer`` has the page read its
own WebGL drawing buffer (kept after each frame for that) every 250 ms instead: no extra frames.

    .venv/bin/python benchmarks/studio_first_paint.py [--rounds 3] [--measure framebuffer]
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's app, not another

from _harness import chromium_args, free_port

from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.scenes.robots import load_robot
from app.studio.studio import ACTUAL_COLOUR, Studio

CHROMIUM = Path("/usr/bin/chromium")
VIEWPORT = {"width": 1200, "height": 760}
TARGET_RATIO = 1.2


def arm_pixels(png: bytes) -> int:
    """Pixels of the arm's blue-grey colour in the central crop of the 3D view."""
    from PIL import Image

    image = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w, _ = image.shape
    crop = image[h // 5 : 4 * h // 5, w // 4 : w // 2 + w // 8]  # left of the GUI panel
    r, b = crop[..., 0], crop[..., 2]
    return int(np.count_nonzero((b - r > 25) & (b > 120)))


def bare_scene(studio: Studio) -> Any:
    """A viser server with only the studio's camera and one arm-coloured box where the arm is."""
    import viser

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    server.scene.set_up_direction("+z")
    reach = studio.robot.max_reach
    centre = studio.T_world_base @ np.array([0.0, 0.0, 0.5 * reach, 1.0])
    server.scene.add_box(
        "/arm",
        color=ACTUAL_COLOUR,
        dimensions=(0.05, 0.05, reach),
        position=tuple(centre[:3]),
    )
    server.initial_camera.look_at = studio.server.initial_camera.look_at
    server.initial_camera.position = studio.server.initial_camera.position
    return server


_KEEP_DRAWING_BUFFER = """
(() => {
  const getContext = HTMLCanvasElement.prototype.getContext;
  window.__paintContexts = [];
  HTMLCanvasElement.prototype.getContext = function (type, attributes) {
    const webgl = type === "webgl2" || type === "webgl";
    if (webgl) attributes = Object.assign({}, attributes, { preserveDrawingBuffer: true });
    const context = getContext.call(this, type, attributes);
    if (webgl && context) window.__paintContexts.push(context);
    return context;
  };
})();
"""
"""Before any page script: WebGL canvases keep their last frame, so the page can read it."""

_ARM_PAINTED = """
(threshold) => {
  let best = null;  // the 3D view: the largest WebGL canvas on screen
  let bestArea = 0;
  for (const gl of window.__paintContexts || []) {
    const area = gl.canvas.clientWidth * gl.canvas.clientHeight;  // 0: off screen (a probe)
    if (area > bestArea && !gl.isContextLost()) [best, bestArea] = [gl, area];
  }
  if (!best) return false;
  const w = best.drawingBufferWidth, h = best.drawingBufferHeight;
  // The central crop left of the GUI panel: rows h/5 .. 4h/5, columns w/4 .. w/2 + w/8.
  const x0 = Math.floor(w / 4), x1 = Math.floor(w / 2 + w / 8);
  const y0 = Math.floor(h / 5), y1 = Math.floor((4 * h) / 5);
  const pixels = new Uint8Array((x1 - x0) * (y1 - y0) * 4);
  best.readPixels(x0, h - y1, x1 - x0, y1 - y0, best.RGBA, best.UNSIGNED_BYTE, pixels);
  let n = 0;
  for (let i = 0; i < pixels.length; i += 4) {
    if (pixels[i + 2] - pixels[i] > 25 && pixels[i + 2] > 120) n++;
  }
  // viser lowers the canvas resolution while frames are slow: count in CSS pixels, as a
  // screenshot would.
  return (n * bestArea) / (w * h) > threshold ? performance.now() / 1000 : false;
}
"""
"""Seconds since navigation once the 3D view's last frame shows more than ``threshold`` (CSS)
pixels of the arm colour, else false."""


def first_paint_screenshot(browser: Any, url: str, *, timeout: float = 180.0) -> float:
    """Seconds from navigation to the first screenshot showing the arm colour."""
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    try:
        t0 = time.perf_counter()
        page.goto(url)
        while time.perf_counter() - t0 < timeout:
            if arm_pixels(page.screenshot(timeout=120_000)) > 1500:
                return time.perf_counter() - t0
        raise TimeoutError(f"{url}: nothing painted in {timeout} s")
    finally:
        context.close()


def first_paint_framebuffer(browser: Any, url: str, *, timeout: float = 180.0) -> float:
    """Seconds from navigation to the first rendered frame showing the arm colour."""
    context = browser.new_context(viewport=VIEWPORT)
    context.add_init_script(_KEEP_DRAWING_BUFFER)
    page = context.new_page()
    try:
        page.goto(url)
        painted = page.wait_for_function(
            _ARM_PAINTED, arg=1500, polling=250, timeout=1000 * timeout
        )
        return float(painted.json_value())
    finally:
        context.close()


MEASURES = {"screenshot": first_paint_screenshot, "framebuffer": first_paint_framebuffer}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--measure", choices=tuple(MEASURES), default="screenshot")
    args = parser.parse_args()
    first_paint = MEASURES[args.measure]
    from playwright.sync_api import sync_playwright

    load_before = os.getloadavg()

    robot = load_robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    studio = Studio(controller, port=free_port())
    controller.start()
    bare = bare_scene(studio)
    bare_url = f"http://127.0.0.1:{bare.get_port()}/"
    times: dict[str, list[float]] = {"bare viser scene": [], "studio": []}
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=chromium_args())
            first_paint(browser, bare_url)  # unmeasured: Chromium's own first start
            for _ in range(args.rounds):
                times["bare viser scene"].append(first_paint(browser, bare_url))
                times["studio"].append(first_paint(browser, studio.url))
            browser.close()
    finally:
        bare.stop()
        controller.close()
        studio.stop()
    load = ", ".join(
        f"{a:.2f} -> {b:.2f}" for a, b in zip(load_before, os.getloadavg(), strict=True)
    )
    print(
        f"First paint in headless Chromium (SwiftShader), {args.rounds} rounds, alternating, "
        f"measured by {args.measure}:"
    )
    print(f"  load average (1, 5, 15 min) before -> after: {load}")
    for name, samples in times.items():
        print(
            f"  {name:<18} median {statistics.median(samples):6.2f} s   "
            f"({', '.join(f'{s:.2f}' for s in samples)})"
        )
    ratio = statistics.median(times["studio"]) / statistics.median(times["bare viser scene"])
    verdict = "met" if ratio <= TARGET_RATIO else "NOT met"
    print(f"  studio / bare scene: {ratio:.2f}x (target <= {TARGET_RATIO}x: {verdict})")


if __name__ == "__main__":
    main()
