"""Two viewers of an LED drawing: a second tab's time to its panel, the first tab's frame rate,
the gizmo drag loop, and what the studio sends per second, against bare viser.

Runs, in this process, the real studio on the simulator (control loop running, the "WPI" LED
drawing planned) and a bare viser server with a similar scene: the studio's arm body (the same
skinned mesh), the ground grid, a transform gizmo where the studio's is, one GUI button named
as the studio's Teleop button and the studio's camera. While "playing", the bare arm is posed at
the control loop's rate (30 Hz) from the drawing's tendons; its gizmo poses the arm as it is
dragged. One headless Chromium (the browser tests' flags) opens both, alternately.

Figures (medians over ``--rounds``):

- **sent**: messages and KiB per second the studio queues for every browser during the
  drawing (counted on viser's broadcast buffer), and the scene messages a new tab is replayed
  after 1 s and after ``--sent-seconds`` of drawing (it must not grow with the drawing).
- **panel**: seconds from navigation to the Teleop panel ("Snap target to tip" shown) of a
  fresh tab on the idle studio, and of a second tab opened while the first one watches the
  drawing (started again whenever it ends); ratio second / fresh (target <= 2). The same for
  bare viser, animated.
- **frame rate**: animation frames per second of the first tab (what it can draw), idle and
  during the drawing; bare viser idle and animated.
- **drag**: seconds per gizmo drag event (a mouse move dispatched and handled by the page),
  studio / bare (target <= 1.3).

    .venv/bin/python benchmarks/studio_viewers.py [--rounds 1] [--moves 20] [--sent-seconds 10]

Software WebGL on a shared 2-core machine is slow and noisy: the load average is printed with
every figure, and only ratios within one run mean anything.
"""

from __future__ import annotations

import argparse
import collections
import os
import statistics
import sys
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's app, not another

from _harness import chromium_args, free_port

from app.devices.simulator import SimulatorDevice
from app.live.controller import StudioController
from app.scenes.robots import load_robot
from app.studio.arm_drawing import set_bone_poses, wxyz_from_matrices
from app.studio.origami_mesh import bone_transforms, origami_arm_mesh
from app.studio.studio import ACTUAL_COLOUR, Studio

CHROMIUM = Path("/usr/bin/chromium")
VIEWPORT = {"width": 1300, "height": 800}
PANEL_BUTTON = "Snap target to tip"
SECOND_TAB_TARGET = 2.0
DRAG_TARGET = 1.3
LOOP_RATE_HZ = 30.0

_FRAME_RATE = """(ms) => new Promise((done) => {
  let frames = 0;
  const t0 = performance.now();
  const tick = () => {
    frames++;
    if (performance.now() - t0 < ms) requestAnimationFrame(tick);
    else done((1000 * frames) / (performance.now() - t0));
  };
  requestAnimationFrame(tick);
})"""
"""Animation frames per second of the page over ``ms`` (what viser's stats panel shows)."""


def _load() -> str:
    return "load {:.1f}/{:.1f}/{:.1f}".format(*os.getloadavg())


class BareArm:
    """Bare viser with the studio's arm, grid, gizmo, camera and one GUI button.

    Args:
        studio: The studio whose arm, gizmo pose and camera it copies.
        tendons: Tendon samples (K, N, 3) (m) the arm plays while :attr:`playing` is set.
    """

    def __init__(self, studio: Studio, tendons: np.ndarray) -> None:
        import viser

        self.robot = studio.robot
        self.tendons = tendons
        self.server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
        scene = self.server.scene
        scene.set_up_direction("+z")
        scene.add_grid("/ground", width=1.6, height=1.6, cell_size=0.05, section_size=0.25)
        T = studio.T_world_base
        scene.add_frame(
            "/robot", show_axes=False, wxyz=wxyz_from_matrices(T[:3, :3]), position=T[:3, 3]
        )
        self.mesh = origami_arm_mesh(self.robot)
        self.body = scene.add_mesh_skinned(
            "/robot/body",
            self.mesh.vertices,
            self.mesh.faces,
            bone_wxyzs=np.tile([1.0, 0.0, 0.0, 0.0], (self.mesh.n_bones, 1)),
            bone_positions=self.mesh.bind_positions,
            skin_weights=self.mesh.skin_weights,
            color=ACTUAL_COLOUR,
            flat_shading=True,
        )
        self.gizmo = scene.add_transform_controls(
            "/target",
            scale=0.12,
            line_width=3.0,
            depth_test=False,
            wxyz=studio.gizmo.wxyz,
            position=studio.gizmo.position,
        )
        self.start = np.asarray(studio.gizmo.position, dtype=float)
        self.gizmo_events = 0
        self.gizmo.on_update(self._on_gizmo)
        self.server.gui.add_button(PANEL_BUTTON)
        self.server.initial_camera.look_at = studio.server.initial_camera.look_at
        self.server.initial_camera.position = studio.server.initial_camera.position
        self.playing = threading.Event()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._play, daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.get_port()}/"

    def pose(self, tendons: np.ndarray) -> None:
        """Pose the arm for ``tendons`` (N, 3) (m): every bone, as a naive app would."""
        T = bone_transforms(self.robot, tendons, self.mesh)
        with self.server.atomic():
            bones = np.arange(self.mesh.n_bones)
            set_bone_poses(self.body, bones, wxyz_from_matrices(T[:, :3, :3]), T[:, :3, 3])

    def _on_gizmo(self, event: Any) -> None:
        del event
        self.gizmo_events += 1
        shift = float(np.linalg.norm(np.asarray(self.gizmo.position) - self.start))
        k = int(min(shift / 0.1, 1.0) * (len(self.tendons) - 1))
        self.pose(self.tendons[k])

    def _play(self) -> None:
        k = 0
        while not self._stop.wait(1.0 / LOOP_RATE_HZ):
            if self.playing.is_set():
                self.pose(self.tendons[k % len(self.tendons)])
                k += 1

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self.server.stop()


class SentCounter:
    """Messages and bytes queued on viser's broadcast buffer (what every browser is sent)."""

    def __init__(self, server: Any) -> None:
        import msgspec

        self._encode = msgspec.msgpack.encode
        self.buffer = server._websock_server._broadcast_buffer
        self.counts: collections.Counter[str] = collections.Counter()
        self.bytes: collections.Counter[str] = collections.Counter()
        self._lock = threading.Lock()
        self._push = self.buffer.push
        self.buffer.push = self._counted

    def _counted(self, message: Any) -> None:
        binary: list[memoryview] = []
        size = len(self._encode(message.as_serializable_dict(binary))) + sum(
            b.nbytes for b in binary
        )
        name = getattr(message, "name", None)
        key = type(message).__name__ + (f" {'/'.join(name.split('/')[:3])}" if name else "")
        with self._lock:
            self.counts[key] += 1
            self.bytes[key] += size
        self._push(message)

    def reset(self) -> None:
        with self._lock:
            self.counts.clear()
            self.bytes.clear()

    def held(self) -> int:
        """Messages viser holds to replay to a new tab."""
        with self.buffer.buffer_lock:
            return len(self.buffer.message_from_id)


def _project(client: Any, point: np.ndarray) -> np.ndarray:
    """Screen pixel (x, y) of a world point, from ``client``'s camera (OpenCV frame)."""
    import viser.transforms as vtf

    camera = client.camera
    R = vtf.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = R.T @ (np.asarray(point) - camera.position)
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return np.array(
        [f * p[0] / p[2] + 0.5 * camera.image_width, f * p[1] / p[2] + 0.5 * camera.image_height]
    )


def drag_seconds_per_event(page: Any, server: Any, gizmo: Any, *, moves: int) -> float:
    """Drag ``gizmo`` by its x arrow in ``page``: seconds per mouse move, each awaited."""
    import viser.transforms as vtf

    client = max(server.get_clients().values(), key=lambda c: c.client_id)  # this page's
    centre = np.asarray(gizmo.position)
    R = vtf.SO3(np.asarray(gizmo.wxyz)).as_matrix()
    origin = _project(client, centre)
    handle = _project(client, centre + 0.8 * 0.12 * R[:, 0])
    direction = (handle - origin) / np.linalg.norm(handle - origin)
    page.mouse.move(*handle)
    page.mouse.down()
    t0 = time.perf_counter()
    for k in range(1, moves + 1):
        page.mouse.move(*(handle + direction * 4.0 * k))
    elapsed = time.perf_counter() - t0
    page.mouse.up()
    return elapsed / moves


def open_tab(browser: Any, url: str, *, timeout: float) -> tuple[Any, float]:
    """A new page on ``url`` and the seconds until its Teleop panel shows (``timeout`` if it
    has not by then: the figure is a lower bound)."""
    from playwright.sync_api import TimeoutError as PlaywrightTimeout

    page = browser.new_page(viewport=VIEWPORT)
    t0 = time.perf_counter()
    page.goto(url, timeout=1000 * timeout)
    try:
        page.get_by_role("button", name=PANEL_BUTTON).wait_for(timeout=1000 * timeout)
    except PlaywrightTimeout:
        print(f"  (no panel after {timeout:.0f} s: the figure is a lower bound)")
        return page, timeout
    return page, time.perf_counter() - t0


def settle(page: Any, *, least: float = 20.0, timeout: float = 120.0) -> float:
    """Wait until the page draws at least ``least`` frames per second (its first frames and
    shader compiles done); returns the last rate measured."""
    deadline = time.monotonic() + timeout
    rate = 0.0
    while time.monotonic() < deadline:
        rate = float(page.evaluate(_FRAME_RATE, 2000))
        if rate >= least:
            break
    return rate


def keep_drawing(studio: Studio) -> None:
    """Play the planned LED drawing if it is not playing (again from the start when done)."""
    panel = studio.paths_panel
    handle = panel.handle
    if handle is None or handle.phase != "playing":
        panel.trail.clear()
        assert panel.play(), "the LED drawing did not start"


class Drawing:
    """While in use, the studio draws the LED drawing without a pause: started again as soon
    as it ends (a second tab may take longer to open than the drawing lasts)."""

    def __init__(self, studio: Studio) -> None:
        self.studio = studio
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(0.1):
            keep_drawing(self.studio)

    def __enter__(self) -> Drawing:
        keep_drawing(self.studio)
        self._thread.start()
        time.sleep(1.0)
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        stop_drawing(self.studio)


def stop_drawing(studio: Studio) -> None:
    panel = studio.paths_panel
    if panel.handle is not None and panel.handle.phase == "playing":
        panel.stop()
    studio.controller.snap_target_to_tip()
    time.sleep(1.0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--rounds", type=int, default=1)
    parser.add_argument("--moves", type=int, default=20)
    parser.add_argument("--sent-seconds", type=float, default=10.0)
    parser.add_argument("--tab-timeout", type=float, default=600.0, help="s per tab at most")
    args = parser.parse_args()
    from playwright.sync_api import sync_playwright

    robot = load_robot()
    controller = StudioController(robot, SimulatorDevice(robot))
    studio = Studio(controller, port=free_port())
    controller.start()
    panel = studio.paths_panel
    panel.height.value = 40.0  # mm
    panel.tip_speed.value = 4.0  # mm/s: a drawing of about two minutes, longer than a round
    assert panel.set_text("WPI")
    plan = panel.plan()
    assert plan is not None and plan.reachable
    counter = SentCounter(studio.server)
    bare = BareArm(studio, plan.tendons)
    figures: dict[str, list[float]] = collections.defaultdict(list)
    try:
        # What the studio sends while it draws (no browser needed).
        print(f"LED drawing: {plan.duration:.0f} s; {_load()}")
        keep_drawing(studio)
        time.sleep(1.0)
        counter.reset()
        t0 = time.perf_counter()
        time.sleep(1.0)
        held_1s = counter.held()
        time.sleep(max(args.sent_seconds - 1.0, 0.0))
        held_late = counter.held()
        elapsed = time.perf_counter() - t0
        total = sum(counter.counts.values())
        print(
            f"sent during the drawing: {total / elapsed:.0f} msg/s, "
            f"{sum(counter.bytes.values()) / elapsed / 1024:.0f} KiB/s; replayed to a new tab: "
            f"{held_1s} messages after 1 s, {held_late} after {elapsed:.0f} s"
        )
        for key, count in counter.counts.most_common(8):
            rate, kib = count / elapsed, counter.bytes[key] / elapsed / 1024
            print(f"    {rate:7.1f} msg/s {kib:7.1f} KiB/s  {key}")
        stop_drawing(studio)

        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=str(CHROMIUM), args=chromium_args())
            # Unmeasured: Chromium's own first start.
            warm, _ = open_tab(browser, bare.url, timeout=args.tab_timeout)
            warm.close()
            for _ in range(args.rounds):
                # Bare viser.
                first, seconds = open_tab(browser, bare.url, timeout=args.tab_timeout)
                figures["bare fresh tab (s)"].append(seconds)
                settle(first)
                figures["bare idle (fps)"].append(first.evaluate(_FRAME_RATE, 4000))
                bare.playing.set()
                time.sleep(1.0)
                figures["bare animated (fps)"].append(first.evaluate(_FRAME_RATE, 4000))
                second, seconds = open_tab(browser, bare.url, timeout=args.tab_timeout)
                figures["bare second tab (s)"].append(seconds)
                second.close()
                bare.playing.clear()
                settle(first)
                figures["bare drag (s/event)"].append(
                    drag_seconds_per_event(first, bare.server, bare.gizmo, moves=args.moves)
                )
                first.close()
                print(f"  bare viser round done; {_load()}", flush=True)

                # The studio.
                first, seconds = open_tab(browser, studio.url, timeout=args.tab_timeout)
                figures["studio fresh tab (s)"].append(seconds)
                settle(first)
                figures["studio idle (fps)"].append(first.evaluate(_FRAME_RATE, 4000))
                with Drawing(studio):
                    figures["studio drawing (fps)"].append(first.evaluate(_FRAME_RATE, 4000))
                    second, seconds = open_tab(browser, studio.url, timeout=args.tab_timeout)
                    figures["studio second tab (s)"].append(seconds)
                second.close()
                settle(first)
                figures["studio drag (s/event)"].append(
                    drag_seconds_per_event(first, studio.server, studio.gizmo, moves=args.moves)
                )
                first.close()
                print(f"  studio round done; {_load()}", flush=True)
            browser.close()
    finally:
        bare.stop()
        studio.feedback_panel.close()
        controller.close()
        studio.stop()

    median = {k: statistics.median(v) for k, v in figures.items()}
    print(f"Two viewers of an LED drawing, {args.rounds} round(s); {_load()}")
    for key, samples in figures.items():
        print(f"  {key:<24} median {median[key]:7.2f}   ({', '.join(f'{s:.2f}' for s in samples)})")
    second = median["studio second tab (s)"] / median["studio fresh tab (s)"]
    bare_second = median["bare second tab (s)"] / median["bare fresh tab (s)"]
    drag = median["studio drag (s/event)"] / median["bare drag (s/event)"]
    print(
        f"  second tab / fresh tab: studio {second:.2f}x, bare viser {bare_second:.2f}x "
        f"(target <= {SECOND_TAB_TARGET}x: {'met' if second <= SECOND_TAB_TARGET else 'NOT met'})"
    )
    print(
        f"  drag, studio / bare viser: {drag:.2f}x "
        f"(target <= {DRAG_TARGET}x: {'met' if drag <= DRAG_TARGET else 'NOT met'})"
    )


if __name__ == "__main__":
    main()
