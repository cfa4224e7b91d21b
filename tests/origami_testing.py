"""Helpers the tests share (importable as ``origami_testing``; fixtures live in conftest.py)."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, suppress
from pathlib import Path
from typing import TYPE_CHECKING, Any

import httpx

if TYPE_CHECKING:
    from app.studio.studio import Studio
    from core import Robot
    from core.targets import Target, TargetKind

RunningStudio = Callable[..., AbstractContextManager["Studio"]]
"""The type of the ``running_studio`` fixture (a context-manager factory)."""


HTTP_TIMEOUT = 60.0
"""Seconds a test's HTTP request may wait for its answer (httpx waits 5 s unless told): a
busy machine answers late, which is not what a test asserts. Tests of the server's own time
limits pass their own."""


PATIENT_WATCHDOG = 2.0
"""An emulated bridge's watchdog (s) for tests about what the studio or REST shows of the link:
an emulator starved of CPU on a busy machine answers late (the shipped 150 ms and 0.5 s hold in
the link's own tests)."""
PATIENT_LINK: dict[str, float] = {
    "reconnect_period": 0.05,
    "reply_timeout": 0.2,
    "link_timeout": 10.0,
}
"""Serial link options below :data:`PATIENT_WATCHDOG`'s patience, for the same tests."""


class _HttpWithTestTimeout:
    """httpx's request functions with :data:`HTTP_TIMEOUT` unless a ``timeout`` is given."""

    def __getattr__(self, method: str) -> Callable[..., Any]:
        send = getattr(httpx, method)

        def request(*args: Any, **kwargs: Any) -> Any:
            kwargs.setdefault("timeout", HTTP_TIMEOUT)
            return send(*args, **kwargs)

        return request


http: Any = _HttpWithTestTimeout()
"""``http.get(url, ...)``, ``http.post``, ``http.stream``...: httpx's, with :data:`HTTP_TIMEOUT`."""


@contextmanager
def api_client(app: Any) -> Iterator[httpx.Client]:
    """An HTTP client of ``app`` served by uvicorn on a loopback port (requests only, no
    lifespan) until the block ends; its requests wait up to :data:`HTTP_TIMEOUT`."""
    from app.http.local_server import serve_in_thread

    with (
        serve_in_thread(app, lifespan=False) as url,
        httpx.Client(base_url=url, timeout=HTTP_TIMEOUT) as client,
    ):
        yield client


class SteppedClock:
    """A monotonic clock (s) that moves only when a test sets or adds to ``now``: for code that
    takes a ``clock`` argument, so that waits are stepped instead of slept."""

    def __init__(self, now: float = 0.0) -> None:
        self.now = now

    def __call__(self) -> float:
        return self.now


def idle(studio: Studio) -> None:
    """No playback, no e-stop: whatever a test before left, the arm holds where it is."""
    controller = studio.controller
    if controller.estopped:
        controller.reset_estop()
    current = controller.current_playback
    if current is not None:
        controller.stop_playback(current)


def control_frames(studio: Studio, count: int, *, timeout: float = 60.0) -> list[Any]:
    """The next ``count`` frames of the studio's control loop, as they come (polled: on a busy
    machine some are skipped, and more are waited for). "The loop ran this many times" in place
    of a sleep that hopes it did.

    Raises:
        AssertionError: fewer than ``count`` new frames after ``timeout`` seconds.
    """
    loop = studio.controller.loop
    seen: list[Any] = []
    last = loop.latest
    deadline = time.monotonic() + timeout
    while len(seen) < count:
        frame = loop.latest
        if frame is not None and frame is not last:
            seen.append(frame)
            last = frame
        elif time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {count} control frames")
        else:
            time.sleep(0.005)
    return seen


def wait_for(
    condition: Callable[[], Any],
    *,
    timeout: float = 20.0,
    what: str = "the condition",
    poll: float = 0.02,
) -> Any:
    """Poll ``condition`` until it returns something truthy and return that.

    Raises:
        AssertionError: still falsy after ``timeout`` seconds (the message names ``what``).
    """
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(poll)


def fill_filesystem(directory: Path, *, leave_bytes: int = 0) -> Path:
    """Take the free space of ``directory``'s filesystem but ``leave_bytes`` with one file;
    returns that file (delete it to give the space back)."""
    ballast = directory / "ballast"
    free = os.statvfs(directory)
    size = free.f_bavail * free.f_frsize - leave_bytes
    fd = os.open(ballast, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
    try:
        os.posix_fallocate(fd, 0, size)
    finally:
        os.close(fd)
    return ballast


def project_to_page(studio: Studio, point: Any) -> Any:
    """Screen pixel (x, y) of a world point (3,), from the first browser's camera."""
    import numpy as np
    import viser.transforms as vtf

    camera = next(iter(studio.server.get_clients().values())).camera
    R_world_camera = vtf.SO3(np.asarray(camera.wxyz)).as_matrix()
    p = R_world_camera.T @ (np.asarray(point) - camera.position)
    f = 0.5 * camera.image_height / np.tan(0.5 * camera.fov)
    return np.array(
        [f * p[0] / p[2] + 0.5 * camera.image_width, f * p[1] / p[2] + 0.5 * camera.image_height]
    )


def drag_gizmo(
    page: Any, studio: Studio, *, arrow: int = 0, moves: int = 12, pixels: float = 6.0
) -> None:
    """Drag the teleop gizmo by one of its arrows (0 = x, 1 = y, 2 = z) in the browser."""
    import numpy as np
    import viser.transforms as vtf

    centre = np.asarray(studio.gizmo.position)
    R = vtf.SO3(np.asarray(studio.gizmo.wxyz)).as_matrix()
    origin_px = project_to_page(studio, centre)
    handle_px = project_to_page(studio, centre + 0.8 * 0.12 * R[:, arrow])
    direction = (handle_px - origin_px) / np.linalg.norm(handle_px - origin_px)
    page.mouse.move(*handle_px)
    page.mouse.down()
    for k in range(1, moves + 1):
        page.mouse.move(*(handle_px + direction * pixels * k))
        time.sleep(0.04)
    page.mouse.up()


def gui_input(page: Any, label: str) -> Any:
    """The input of the viser GUI field labelled ``label`` (its <p> label sits beside it)."""
    return page.locator(
        f"xpath=//p[normalize-space()='{label}']/ancestor::div"
        "[contains(@class,'mantine-Flex-root')][1]//input"
    )


def snap_target_to_tip(studio: Studio, page: Any) -> None:
    """Click "Snap target to tip" and wait until its callback has moved the target: the click
    only queues it, and one still pending would move the target of whatever comes next (a
    reset to straight, the next test's start)."""
    snapped = threading.Event()

    def on_target(target: Any, source: str) -> None:
        if source == "snap":
            snapped.set()

    studio.controller.add_target_listener(on_target)
    page.get_by_role("button", name="Snap target to tip").click()
    assert snapped.wait(60.0), "the snap's callback did not run"


def dismiss_webgl_notice(page: Any, *, timeout: float = 5_000) -> None:
    """Close viser's "Software WebGL rendering detected" notice (it would hide the view)."""
    from playwright.sync_api import Error

    close = page.locator(".mantine-Notification-root button")
    try:
        close.first.wait_for(timeout=timeout)
        close.first.click()
    except Error:
        pass  # no notice shown


@contextmanager
def serving(
    command: list[str],
    tmp_path: Path,
    *,
    cwd: Path | None = None,
    env: dict[str, str] | None = None,
    ready: str = "Origami Studio:",
) -> Iterator[tuple[subprocess.Popen[bytes], Path, Path]]:
    """Run ``command`` (a ``serve``, or ``make run``) in a session of its own with its output
    in files until the block ends, then Ctrl-C it as a terminal does (SIGINT to its process
    group); yields ``(process, stdout, stderr)`` once it printed ``ready`` (by default the
    studio's URL; ``"REST API:"`` as soon as the API serves)."""
    out, err = tmp_path / "stdout.txt", tmp_path / "stderr.txt"
    with out.open("w") as stdout, err.open("w") as stderr:
        server = subprocess.Popen(
            command, stdout=stdout, stderr=stderr, cwd=cwd, env=env, start_new_session=True
        )
    try:
        deadline = time.monotonic() + 240
        while ready not in out.read_text():
            assert server.poll() is None, err.read_text()
            assert time.monotonic() < deadline, "the server did not start"
            time.sleep(0.2)
        yield server, out, err
    finally:
        with suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGINT)
        try:
            server.wait(timeout=120)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait(timeout=30)


def served_url(stdout: Path) -> str:
    """The base URL (``http://host:port``) a started ``serve`` printed on ``stdout`` for its REST
    API: the port it bound, also when ``--port 0`` let it choose."""
    for line in stdout.read_text().splitlines():
        if line.startswith("REST API:"):
            return line.split()[2].removesuffix("/api/v1")
    raise AssertionError(f"no REST API line in what the server printed: {stdout.read_text()}")


@contextmanager
def studio_api(studio: Studio, *, db_path: Path) -> Iterator[httpx.Client]:
    """A client of the REST API driving ``studio`` as ``python -m app serve`` wires it (its
    controller, its LED paths panel taking /draw's strokes), without the front door."""
    from app.http import create_api

    app = create_api(robot=studio.robot, studio=studio.controller, db_path=db_path)
    app.state.context.drawing_desk = studio.paths_panel
    with api_client(app) as client:
        yield client


@contextmanager
def front_door(
    studio: Studio, *, db_path: Path, token: str | None, secret: str | None = None
) -> Iterator[str]:
    """Serve ``studio`` the way ``python -m app serve`` does: its viser port gated to the
    proxy (``secret``, default a fresh one), the API with the front door on a free port of
    127.0.0.1; yields the base URL (no slash). After this the studio's own port answers only
    the proxy."""
    from app.http import create_api
    from app.http.front_door import loopback_hosts
    from app.http.local_server import loopback_socket, serve_in_thread
    from app.http.studio_proxy import STUDIO_PATH, StudioUpstream
    from app.studio.proxy_gate import new_proxy_secret, require_proxy_secret

    sock = loopback_socket()
    secret = secret or new_proxy_secret()
    require_proxy_secret(studio.server, secret)
    app = create_api(
        robot=studio.robot,
        studio=studio.controller,
        db_path=db_path,
        api_token=token,
        trusted_hosts=loopback_hosts(sock.getsockname()[1]),
    )
    app.state.studio_upstream = StudioUpstream(port=studio.port, secret=secret)
    app.state.studio_url = STUDIO_PATH
    app.state.context.drawing_desk = studio.paths_panel
    with serve_in_thread(app, sock=sock, lifespan=False) as url:
        yield url.rstrip("/")


def reachable_random_targets(
    robot: Robot, count: int, *, seed: int, kind: TargetKind
) -> list[Target]:
    """Tips of random in-bound tendon vectors (reachable by construction), with the tip axis
    when ``kind`` is ``"position_axis"``."""
    import numpy as np

    from core import forward_kinematics
    from core.targets import Target

    rng = np.random.default_rng(seed)
    lower, upper = robot.tendon_lower.reshape(-1), robot.tendon_upper.reshape(-1)
    targets = []
    for _ in range(count):
        T = forward_kinematics(robot, rng.uniform(lower, upper))
        targets.append(Target(T[:3, 3], axis=T[:3, 2] if kind == "position_axis" else None))
    return targets
