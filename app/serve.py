"""``python -m app serve``: the viser studio and the REST API in one process, on one port.

uvicorn runs the FastAPI app with one worker and no reload; it is the only public port (the
front door: Host, Origin, token and content type are checked there, see
:mod:`app.http.front_door`) and proxies the studio at ``/studio/``. The port is bound once the
command line checks out (a busy one is refused then) and answers as soon as the API's routes
exist. viser runs in its own thread on an internal port of 127.0.0.1 that only answers the proxy
(:mod:`app.studio.proxy_gate`); it is built while the API already answers, and the device's
control loop starts once it is up (:mod:`app.studio.launch`); both stop with the API.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import io
import ipaddress
import logging
import os
import socket
import sys
import threading
from collections.abc import AsyncIterator, Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from contextlib import asynccontextmanager
from pathlib import Path
from typing import TYPE_CHECKING

from fastapi import FastAPI

from app.devices.base import Device
from app.process.interrupt import leave_interrupted
from app.resources import default_job_database
from app.scenes.robots import DEFAULT_ROBOT_FILE, load_robot
from app.scenes.scene import Scene, load_scene
from core.errors import SceneNotFound
from core.kernel_cache import CACHE_ENV
from core.robot import Robot

log = logging.getLogger(__name__)

TOKEN_ENV = "ORIGAMI_API_TOKEN"

STUDIO_HOST = "127.0.0.1"
"""viser's bind address: always loopback, whatever ``--host`` is (the proxy is the way in)."""


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app serve",
        description="Serve the Origami Studio (viser) and its REST API on this machine.",
    )
    parser.add_argument(
        "--host",
        default="127.0.0.1",
        help="bind address (default 127.0.0.1; other addresses need --api-token)",
    )
    parser.add_argument(
        "--port",
        "--api-port",
        dest="port",
        type=int,
        default=8000,
        help="the one public port: studio, pages and REST API (default 8000; 0: any free port, "
        "printed with the URLs)",
    )
    parser.add_argument(
        "--viser-port",
        type=int,
        default=0,
        help="internal port of the viser studio on 127.0.0.1, answering only this server's "
        "proxy (default: any free port)",
    )
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT_FILE, help="robot file (JSON)")
    parser.add_argument("--scene", default="default", help="scene name (default 'default')")
    parser.add_argument(
        "--device",
        default="sim",
        help="'sim' (default), 'physics' (the MuJoCo twin: gravity, payload, contact) or "
        "'serial:PORT' (the module-board bridge, e.g. serial:/dev/ttyACM0; PORT may be a "
        "pyserial URL such as socket://127.0.0.1:5000, the emulator's --listen)",
    )
    parser.add_argument(
        "--payload",
        type=float,
        default=0.0,
        metavar="GRAMS",
        help="tip payload of --device physics (g, default 0)",
    )
    parser.add_argument(
        "--db",
        type=Path,
        default=None,
        metavar="PATH",
        help="job database (default: studio.db in $XDG_DATA_HOME/origami-studio, else "
        "~/.local/share/origami-studio); the studio keeps its work beside it (studio.work.json)",
    )
    parser.add_argument("--dask-scheduler", default=None, help="Dask scheduler URL for jobs")
    parser.add_argument(
        "--api-token",
        default=None,
        help=f"require this token: browsers log in at /login, raw clients send "
        f"'Authorization: Bearer <token>' (or set {TOKEN_ENV}; a command line is visible to "
        "every user in 'ps', so prefer --api-token-file or the variable)",
    )
    parser.add_argument(
        "--api-token-file",
        type=Path,
        default=None,
        metavar="PATH",
        help="read the API token from this file once at start (one line; the newline is "
        "stripped); keeps the token out of 'ps'",
    )
    parser.add_argument(
        "--kernel-cache",
        metavar="DIR",
        default=None,
        help=f"compiled-kernel cache directory, or 'off' (sets {CACHE_ENV}; default per user)",
    )
    return parser


def is_loopback(host: str) -> bool:
    """Whether ``host`` names only this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def make_device(
    spec: str, robot: Robot, *, scene: Scene | None = None, payload: float = 0.0
) -> Device:
    """The device named by ``--device``.

    Args:
        spec: "sim", "physics" or "serial:PORT".
        robot: The robot file.
        scene: The scene (the physics twin collides with its obstacles, gravity along its base).
        payload: Tip payload of the physics twin (g).

    Raises:
        ValueError: an unknown device, bad physics parameters (the field named), or a serial
            port that cannot be opened or whose bridge does not answer the handshake.
    """
    if spec == "sim":
        from app.devices.simulator import SimulatorDevice

        return SimulatorDevice(robot)
    if spec == "physics":
        from app.devices.physics import PhysicsDevice, twin_options

        options = twin_options(robot, scene, payload_grams=payload)
        start = robot.straight_tendons(extension=min(0.05, float(robot.tendon_upper.min())))
        return PhysicsDevice(robot, options=options, initial=start)
    if spec.startswith("serial:") and len(spec) > len("serial:"):
        from app.devices.link_process import LinkProcessDevice, probe_port
        from app.devices.serial_link import LinkError

        port = spec.removeprefix("serial:")
        try:
            probe_port(port)  # a missing or busy port fails here; the link connects when ready
        except LinkError as exc:
            raise ValueError(f"--device {spec}: {exc}") from exc
        return LinkProcessDevice(robot, port=port)
    raise ValueError(f"--device {spec!r}: expected 'sim', 'physics' or 'serial:PORT'")


def port_free(host: str, port: int) -> bool:
    """Whether the API server could listen on ``host``:``port`` now.

    Binds the way uvicorn does (SO_REUSEADDR), so the TIME-WAIT sockets a stopped server
    leaves for a minute do not count as "in use"; a live listener does.
    """
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def listening_socket(host: str, port: int) -> socket.socket | None:
    """A socket listening on ``host``:``port`` for the API server, or None if it is in use.

    Bound as :func:`port_free` checks (SO_REUSEADDR) and listening at once: from here on the
    port is this server's, and a client that connects while the server still starts waits in
    the backlog instead of being refused.
    """
    sock = socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)  # accepted sockets inherit it
    try:
        sock.bind((host, port))
        sock.listen(2048)
    except OSError:
        sock.close()
        return None
    return sock


def main(argv: Sequence[str] | None = None) -> int:
    """Run the server until interrupted; returns the exit code (130 after Ctrl-C)."""
    args = _parser().parse_args(list(argv) if argv is not None else None)
    if args.db is None:
        args.db = default_job_database()
    try:
        return _serve(args)
    except KeyboardInterrupt:  # Ctrl-C while loading or warming up: no traceback
        leave_interrupted()


def _check_database(db_path: Path) -> str | None:
    """Why ``db_path`` cannot be this server's job database, or None."""
    from app.jobs.db_lock import DatabaseInUseError, check_database_free
    from app.jobs.store import JobStore, JobStoreError

    try:
        store = JobStore(db_path)
        store.close()
        check_database_free(db_path)
    except (JobStoreError, DatabaseInUseError) as exc:
        return str(exc)
    except OSError as exc:
        return f"cannot use the job database {db_path}: {exc}"
    return None


def read_token_file(path: Path) -> str:
    """The API token in ``path`` (read once; its trailing newline stripped).

    Raises:
        ValueError: the file cannot be read, is empty, or holds more than one line (the
            message names ``--api-token-file``, never the token).
    """
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ValueError(f"--api-token-file {path}: cannot read it ({reason})") from None
    token = text.removesuffix("\n").removesuffix("\r")
    if not token.strip():
        raise ValueError(f"--api-token-file {path}: the file is empty (write the token in it)")
    if "\n" in token or "\r" in token:
        raise ValueError(f"--api-token-file {path}: expected the token on one line")
    return token


def _token(args: argparse.Namespace) -> str | None:
    """The API token from ``--api-token``, ``--api-token-file`` or the environment.

    Raises:
        ValueError: it is given twice, its file cannot be read, or it is shorter than
            :data:`app.http.front_door.MIN_TOKEN_LENGTH` (the message names where it came
            from, never the token).
    """
    if args.api_token and args.api_token_file is not None:
        raise ValueError("--api-token-file: give the token once, not also as --api-token")
    if args.api_token_file is not None:
        token = read_token_file(args.api_token_file)
        option = f"--api-token-file {args.api_token_file}"
    elif args.api_token:
        token, option = args.api_token, "--api-token"
    else:
        token, option = os.environ.get(TOKEN_ENV) or None, TOKEN_ENV
    if token is not None:
        from app.http.front_door import check_token

        check_token(token, option=option)
    return token


def _serve(args: argparse.Namespace) -> int:
    if args.kernel_cache:
        os.environ[CACHE_ENV] = args.kernel_cache  # read by every kernel load and job worker
    try:
        token = _token(args)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if not is_loopback(args.host) and not token:
        print(
            f"error: refusing to bind {args.host}: the studio and API have no authentication. "
            f"Set --api-token-file, {TOKEN_ENV} or --api-token, or keep the default 127.0.0.1.",
            file=sys.stderr,
        )
        return 2
    if not 0 <= args.port <= 65535:
        print(f"error: --port must be in 0..65535, got {args.port}", file=sys.stderr)
        return 2
    if not 0 <= args.viser_port <= 65535:
        print(f"error: --viser-port must be in 0..65535, got {args.viser_port}", file=sys.stderr)
        return 2
    if args.port and args.port == args.viser_port:
        print("error: --port and --viser-port must differ", file=sys.stderr)
        return 2
    try:
        robot = load_robot(args.robot)
        scene = load_scene(args.scene)  # a typo or a broken scene stops here, not in the studio
        if args.payload and args.device != "physics":
            raise ValueError("--payload: only the physics twin (--device physics) carries one")
        device = make_device(args.device, robot, scene=scene, payload=args.payload)
    except SceneNotFound as exc:
        print(f"error: --scene: {exc}", file=sys.stderr)
        return 2
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    api_socket = listening_socket(args.host, args.port)
    if api_socket is None:
        print(f"error: --port {args.port} on {args.host} is in use", file=sys.stderr)
        return 2
    with api_socket:
        args.port = api_socket.getsockname()[1]  # the one bound, when --port 0 asked for any
        if args.viser_port and not port_free(STUDIO_HOST, args.viser_port):
            message = f"error: --viser-port {args.viser_port} on {STUDIO_HOST} is in use"
            print(message, file=sys.stderr)
            return 2
        # Creating a new database waits on the disk (fsyncs, up to tens of ms): a thread does
        # it while _run imports the server.
        check = ThreadPoolExecutor(1, thread_name_prefix="database-check")
        problem = check.submit(_check_database, args.db)
        check.shutdown(wait=False)  # its thread ends with the check
        return _run(
            args,
            robot=robot,
            device=device,
            token=token,
            api_socket=api_socket,
            database_problem=problem.result,
        )


def _run(
    args: argparse.Namespace,
    *,
    robot: Robot,
    device: Device,
    token: str | None,
    api_socket: socket.socket,
    database_problem: Callable[[], str | None],
) -> int:
    """Serve on ``api_socket`` until stopped; 1 if the studio failed to start, 2 if
    ``database_problem()`` names why ``--db`` cannot be used."""
    import anyio.to_thread
    import uvicorn

    from app.http import create_api
    from app.http.front_door import LOGIN_PATH, loopback_hosts
    from app.http.server_limits import raise_open_file_limit, uvicorn_limits
    from app.http.studio_proxy import STUDIO_PATH, StudioUpstream
    from app.live.controller import StudioController
    from app.process import startup
    from app.resources import work_file
    from app.studio.launch import StudioLaunch
    from app.studio.proxy_gate import new_proxy_secret, require_proxy_secret

    if TYPE_CHECKING:
        from app.studio.studio import Studio

    problem = database_problem()
    if problem is not None:
        print(f"error: --db: {problem}", file=sys.stderr)
        return 2
    controller = StudioController(robot, device)
    url_host = f"[{args.host}]" if ":" in args.host else args.host
    base_url = f"http://{url_host}:{args.port}/"
    server: uvicorn.Server | None = None
    studio_failed = threading.Event()
    # Worker processes importing and warming up at once take the cores the studio is being
    # built with (seconds longer, on two cores); the API solves in this process meanwhile.
    studio_up = threading.Event()

    def build_studio() -> Studio:
        from app.studio.studio import Studio

        # viser prints its own (internal) URL, which browsers must not use: swallow it.
        with contextlib.redirect_stdout(io.StringIO()):
            studio = Studio(
                controller,
                host=STUDIO_HOST,
                port=args.viser_port,
                scene_name=args.scene,
                work_file=work_file(args.db),  # the user's work comes back after a restart
            )
        try:
            secret = new_proxy_secret()
            require_proxy_secret(studio.server, secret)
            controller.start()  # a serial link connects now: the studio is ready to serve
        except BaseException:
            studio.stop()
            raise
        # The studio proxy's clients (page and websocket): imported here, off the event loop.
        import httpx  # noqa: F401
        import websockets.asyncio.client  # noqa: F401

        api.state.context.drawing_desk = studio.paths_panel  # /draw strokes and plans
        api.state.context.studio_work = studio.work
        api.state.studio_upstream = StudioUpstream(port=studio.port, secret=secret)
        api.state.context.studio_starting = False
        studio_up.set()  # the compute and job workers spawn now
        # Start-up leaves hundreds of thousands of tracked objects (FastAPI, viser, the scene,
        # the kernels); every full collection walked them all, holding the GIL and so the
        # event loop for 60-300 ms (measured under load). Frozen, they are never walked again.
        # No collection first: the API already serves, and that would be one more such pause.
        gc.freeze()
        print(f"Origami Studio: {base_url}{STUDIO_PATH.lstrip('/')}", flush=True)
        return studio

    def close_studio(studio: Studio) -> None:
        api.state.studio_upstream = None
        api.state.context.studio_work = None
        controller.close()
        studio.stop()

    def studio_did_not_start(exc: BaseException) -> None:
        from app.devices.serial_link import LinkError

        if isinstance(exc, LinkError):
            print(f"error: --device {args.device}: {exc}", file=sys.stderr, flush=True)
        else:
            log.error("the studio did not start", exc_info=exc)
        studio_failed.set()
        if server is not None:
            server.should_exit = True

    @asynccontextmanager
    async def studio_lifespan(app: FastAPI) -> AsyncIterator[None]:
        app.state.context.studio_starting = True  # /studio/ and /api/v1/studio say so
        app.state.studio_url = STUDIO_PATH  # linked from the index page
        launch = StudioLaunch(
            build=build_studio, close=close_studio, on_failure=studio_did_not_start
        )
        print(f"REST API:       {base_url}api/v1  (docs: {base_url}docs)", flush=True)
        if token:
            print(
                f"Log in:         {base_url}{LOGIN_PATH.lstrip('/')} with the API token "
                "(raw clients: 'Authorization: Bearer <token>')",
                flush=True,
            )
        launch.start()
        try:
            yield
        finally:
            await anyio.to_thread.run_sync(functools.partial(launch.stop, wait_for_build=False))

    api = create_api(
        robot=robot,
        studio=controller,
        db_path=args.db,
        dask_scheduler=args.dask_scheduler,
        api_token=token,
        trusted_hosts=loopback_hosts(args.port, address=args.host)
        if is_loopback(args.host)
        else None,
        lifespan=studio_lifespan,
        workers_after=studio_up,
    )
    raise_open_file_limit()  # room for the connection budget, not the shell's 1,024 files
    config = uvicorn.Config(api, log_level="warning", **uvicorn_limits())
    server = uvicorn.Server(config)
    startup.end()  # start-up's objects frozen, collections back on (see app.process.startup)
    # uvicorn handles SIGINT from here (a graceful stop, not waiting for a studio still being
    # built), then raises it again: "interrupted", exit 130 (app.process.interrupt.exit_on_ctrl_c).
    server.run(sockets=[api_socket])
    if studio_failed.is_set() or not server.started:
        return 1
    return 0
