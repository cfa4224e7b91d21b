"""The serial link in a process of its own, so its heartbeats never wait on the server.

The server's interpreter is busy with the studio build, the control loop, request handling and
kernel loads, all sharing one GIL; a heartbeat thread in it waited up to 750 ms, beyond the
bridge's 150 ms watchdog. :class:`LinkProcessDevice` instead spawns a link process that owns the
port (a :class:`~app.devices.serial_link.SerialLinkDevice`, opened exclusively) and heartbeats
on its own clock, at real-time priority where the system grants it (:mod:`app.process.realtime`), so
neither the GIL nor a loaded CPU delays it; this side forwards commands and reads state over a
pipe.

The link process dies with the server (the kernel kills it, parent-death signal), which closes
the port: the bridge watchdog then stops the arm. If the server is alive but says nothing for
``server_silence`` seconds (hung), the link process stops the arm and stops heartbeating itself
(latched as ``server_silent``); when the server talks again the link reconnects, still stopped.
The other way round, a link process that stops answering the server (stopped by a signal, hung)
or exits is killed, reaped and replaced, and the arm stays stopped (``link_lost``) until reset.
"""

from __future__ import annotations

import contextlib
import gc
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np
import serial
from numpy.typing import NDArray

from app.devices.base import Device, DeviceState
from app.devices.serial_link import LinkError, SerialLinkDevice, is_port_url, open_port
from app.devices.stop_reason import PERSISTENT_CODES, StopReason
from app.process.parent_death import die_with_parent
from app.process.realtime import request_realtime
from app.process.threads import PeriodicThread
from core.robot import Robot, robot_from_dict, robot_to_dict

SERVER_SILENCE = 10.0
"""Default: the link process stops the arm when the server said nothing for this long (s).
A busy server's interpreter was measured silent for over 3 s on a loaded 2-core machine (a
kernel compile holding the GIL); meanwhile the arm holds its last target, heartbeats go on."""

KEEPALIVE_PERIOD = 0.25
"""The server side says something at least this often (s)."""

CALL_TIMEOUT = 2.0
"""Longest wait for the link process to answer one call (s), after which it is killed and
replaced. A call takes < 0.7 s: a reset or a homing is two requests of up to 3 attempts each,
behind one already in flight; link-process stalls of up to 0.7 s were measured on a loaded
2-core machine."""

RESPAWN_PERIOD = 1.0
"""Shortest time between two starts of a replacement link process (s)."""

REAP_WAIT = 5.0
"""How long a killed link process may take to exit before its replacement starts anyway (s;
it holds the port until then, which the replacement keeps trying)."""

URL_PROBE_WAIT = 0.2
"""How long :func:`probe_port` watches a URL port for being closed by a busy far end (s)."""

START_TIMEOUT = 60.0
"""Longest wait for the link process to start and handshake (s; a loaded machine is slow)."""


def probe_port(port: str) -> None:
    """Check that ``port`` exists and nobody else holds it, without sending a byte (the
    bridge's watchdog arms at the first frame, so the link connects only when the server is
    ready). A pyserial URL (``socket://HOST:PORT``) is connected to and watched for
    ``URL_PROBE_WAIT``: its end closes the connection at once when another host holds it.

    Raises:
        LinkError: the port cannot be opened, or another process holds it.
    """
    busy = LinkError(
        f"cannot open {port}: another process has it open (is a second server running on this "
        "port?)"
    )
    try:
        handle = open_port(port, timeout=0.0, exclusive=True)
    except (serial.SerialException, OSError, ValueError) as exc:
        if "exclusively lock" in str(exc):
            raise busy from None
        raise LinkError(f"cannot open {port}: {exc}") from None
    try:
        if is_port_url(port):
            deadline = time.monotonic() + URL_PROBE_WAIT
            while time.monotonic() < deadline:
                if handle.in_waiting:
                    handle.read(4096)  # raises once the other end has closed
                time.sleep(0.01)
    except (serial.SerialException, OSError):
        raise busy from None
    finally:
        handle.close()


class LinkProcessDevice(Device):
    """The arm behind the bridge, driven through a link process that owns the serial port.

    A link process that stops answering for ``CALL_TIMEOUT`` (stopped, hung) or exits (killed)
    is written off: the arm counts as stopped (``link_lost``, latched; the bridge watchdog has
    stopped it already, as its heartbeats stopped), the process is killed if still alive, so
    that it releases the port, and reaped, and a new one is started within ``RESPAWN_PERIOD``.
    The new one takes over the latched stops, the counters and the fault log; it sends STOP
    when it connects, and an explicit reset re-arms once the bridge answers again.

    Args:
        robot: The robot (module count, bounds, encoder resolution).
        port: Serial port path, e.g. ``/dev/ttyACM0`` or the emulator's pty, or a pyserial URL
            (``socket://127.0.0.1:PORT``, the emulator's TCP wire).
        server_silence: The link process stops the arm when this side said nothing for this
            long (s).
        link_options: Keyword options of :class:`~app.devices.serial_link.SerialLinkDevice`
            (``reply_timeout``, ``retries``, ``heartbeat_period``, ``link_timeout``,
            ``reconnect_period``, ``baudrate``).
    """

    kind = "serial"

    def __init__(
        self,
        robot: Robot,
        *,
        port: str,
        server_silence: float = SERVER_SILENCE,
        **link_options: Any,
    ) -> None:
        if not port:
            raise ValueError("serial link: port must be a non-empty path")
        if not 0.5 <= server_silence <= 60.0:
            raise ValueError(
                f"serial link: server_silence must be in [0.5, 60] s, got {server_silence}"
            )
        SerialLinkDevice(robot, port=port, **link_options)  # options checked here, not later
        self.robot = robot
        self.port = port
        self.server_silence = float(server_silence)
        self._options = dict(link_options)
        self._call_lock = threading.Lock()  # also guards the fields below
        self._conn: Connection | None = None
        self._process: subprocess.Popen[bytes] | None = None
        self._last_call = 0.0
        self._down_since = 0.0
        self._down_cause = "The link process is not running"
        self._next_start = 0.0
        self._orphans: list[subprocess.Popen[bytes]] = []  # killed, not yet reaped
        self._stopped_meanwhile = False  # the e-stop was pressed while no link process ran
        self._closing = threading.Event()
        # Replacement link processes are started by this thread and die with it (parent-death
        # signal): no failure of one supervision step may end it.
        self._supervisor = PeriodicThread(
            self._supervise,
            period=KEEPALIVE_PERIOD,
            name="serial-link-supervisor",
            skip=(Exception,),
        )
        zero = robot.straight_tendons()
        self._last_state = DeviceState(
            measured_tendons=zero,
            commanded_tendons=zero.copy(),
            timestamp=time.monotonic(),
            connected=False,
            estopped=True,
            why=(StopReason("disconnected", f"The serial link to {port} is not started."),),
        )
        self._extras: dict[str, Any] = {"port": port}

    @property
    def pid(self) -> int | None:
        """The running link process's id (None before :meth:`connect` or while it is being
        replaced)."""
        process = self._process
        return None if process is None else process.pid

    # -- Device interface ------------------------------------------------------------------

    def connect(self) -> None:
        """Start the link process; it opens the port and handshakes.

        Raises:
            LinkError: the port cannot be opened or the bridge is incompatible (the process
                has exited).
        """
        if self._process is not None or self._supervisor.running:
            return
        self._closing.clear()
        process, conn = self._start(handover=None)
        with self._call_lock:
            self._conn, self._process = conn, process
            self._last_call = time.monotonic()
        self._supervisor.start()

    def send_tendon_targets(self, tendons: NDArray[np.float64]) -> None:
        """Send targets (N, 3) (m); dropped (and recorded) while stopped or disconnected.

        Raises:
            ValueError: wrong shape, non-finite or out-of-bound targets; nothing is sent.
        """
        checked = self.robot.check_tendons(tendons, name="tendon targets")
        self._call("targets", checked)

    def read_state(self) -> DeviceState:
        """The link's latest state (the bridge's latest report)."""
        self._call("state")
        return self._last_state

    def extra_state(self) -> dict[str, Any]:
        """Port, firmware, module addresses, link counters (as of the last state read) and the
        link process's id (``link_pid``, None while it is being replaced)."""
        return {**self._extras, "link_pid": self.pid}

    def set_led(self, on: bool) -> None:
        """Switch the tip LED."""
        self._call("led", bool(on))

    def stop(self) -> None:
        """E-stop: the bridge holds every module; refuses targets until :meth:`reset_stop`."""
        self._call("stop")

    def reset_stop(self) -> None:
        """Clear every latched stop if the link is up and the bridge agrees."""
        self._call("reset")

    def zero(self, *, modules: tuple[int, ...] | None = None) -> None:
        """Home ``modules`` (all): the current position becomes count 0."""
        self._call("zero", modules)

    def home(self) -> str:
        """Confirm the home pose (:meth:`~app.devices.serial_link.SerialLinkDevice.home`);
        returns "" once homed, else why not."""
        refusal = self._call("home")
        return "no link process is running" if refusal is None else str(refusal)

    def close(self) -> None:
        """Stop the arm, end the link process and release the port."""
        started = self._supervisor.running
        self._closing.set()
        self._supervisor.stop()
        process = self._process
        if process is not None:
            with contextlib.suppress(LinkError):
                self._call("close")
            _end(process)
        with self._call_lock:
            if self._conn is not None:
                self._conn.close()
            self._conn, self._process = None, None
            for orphan in self._orphans:
                _end(orphan, grace=0.0)
            self._orphans.clear()
            if started:
                self._last_state = self._without_link("The link process was closed.")

    # -- the pipe ----------------------------------------------------------------------------

    def _call(self, op: str, *args: Any) -> Any:
        """One call to the link process; refreshes the cached state. A link process that does
        not answer is written off (:meth:`_lose`) and reported in the state, not raised (except
        from ``close``)."""
        with self._call_lock:
            conn = self._conn
            if conn is None:
                if op == "stop":  # the replacement takes it over
                    self._stopped_meanwhile = True
                    self._last_state = self._without_link(self._down_text())
                if op == "close":
                    raise LinkError("link process not running")
                return None
            try:
                conn.send((op, args))
                if not conn.poll(CALL_TIMEOUT):
                    raise TimeoutError(f"no answer to {op!r} in {CALL_TIMEOUT:g} s")
                error, result, state, extras = conn.recv()
            except (EOFError, OSError, TimeoutError) as exc:
                self._lose(str(exc) or type(exc).__name__)
                return None
            self._last_call = time.monotonic()
            self._last_state, self._extras = state, extras
        if error:
            raise ValueError(error)
        return result

    # -- supervision: a link process that stalls or dies is replaced -------------------------

    def _supervise(self) -> None:
        """Every ``KEEPALIVE_PERIOD``: reap killed link processes, notice one that exited,
        start a replacement when none runs, and otherwise keep the link process's server
        silence from expiring."""
        with self._call_lock:
            self._orphans = [p for p in self._orphans if p.poll() is None]  # poll() reaps
            process, orphans = self._process, bool(self._orphans)
            if process is not None and process.poll() is not None:
                self._lose("it exited")
                return
        if self._closing.is_set():
            return
        now = time.monotonic()
        if process is None:
            if now >= self._next_start and (not orphans or now > self._down_since + REAP_WAIT):
                self._replace()
        elif now - self._last_call >= KEEPALIVE_PERIOD:
            self._call("state")

    def _lose(self, cause: str) -> None:
        """Write off the link process (holding ``_call_lock``): kill it if it still runs (a
        stopped or hung process keeps the port until it dies), keep it to be reaped, latch
        ``link_lost`` and have a replacement started."""
        process, conn = self._process, self._conn
        self._process, self._conn = None, None
        if conn is not None:
            conn.close()
        if process is None:
            return
        code = process.poll()
        if code is None:
            with contextlib.suppress(OSError):
                process.kill()
        self._orphans.append(process)
        what = (
            f"exited (code {code})"
            if code is not None
            else f"stopped answering ({cause}) and was killed"
        )
        self._down_since = time.monotonic()
        self._next_start = self._down_since
        self._down_cause = f"The link process {process.pid} {what}"
        link = {**(self._extras.get("link") or {})}
        link["link_losses"] = link.get("link_losses", 0) + 1
        link["process_restarts"] = link.get("process_restarts", 0) + 1
        self._extras = {**self._extras, "link": link}
        self._last_state = self._without_link(
            self._down_text(),
            fault=f"link process {process.pid} {what}; starting a new one",
            lost=StopReason(
                "link_lost",
                f"{self._down_cause}, so the link to the bridge on {self.port} was lost; the "
                "arm stays stopped until the e-stop is reset.",
            ),
        )

    def _down_text(self) -> str:
        """Why no link process answers now, for ``link_process`` (holding ``_call_lock``)."""
        return f"{self._down_cause}: nothing reaches the bridge until a new one runs."

    def _replace(self) -> None:
        """Start a link process that takes over from the lost one (supervisor thread)."""
        with self._call_lock:
            state = self._last_state
            handover = {
                "stops": tuple(
                    r for r in state.why if r.code not in PERSISTENT_CODES | {"bridge_stopped"}
                ),
                "stats": dict(self._extras.get("link") or {}),
                "faults": state.faults,
            }
        self._next_start = time.monotonic() + RESPAWN_PERIOD
        try:
            process, conn = self._start(handover=handover)
        except LinkError as exc:
            with self._call_lock:
                self._last_state = self._without_link(
                    f"{self._down_text()} Starting a new one failed ({exc}); trying again "
                    f"every {RESPAWN_PERIOD:g} s."
                )
            return
        with self._call_lock:
            if self._closing.is_set():  # close() ends the orphans once this thread is done
                conn.close()
                process.kill()
                self._orphans.append(process)
                return
            self._conn, self._process = conn, process
            self._last_call = time.monotonic()
            stop, self._stopped_meanwhile = self._stopped_meanwhile, False
        if stop:
            self._call("stop")
        self._call("state")

    def _start(
        self, *, handover: dict[str, Any] | None
    ) -> tuple[subprocess.Popen[bytes], Connection]:
        """Start a link process and wait for it to be up (its first message).

        Raises:
            LinkError: it did not start (its reason), or :meth:`close` was called meanwhile.
        """
        process, conn = start_link_process(
            robot=self.robot,
            port=self.port,
            options=self._options,
            server_silence=self.server_silence,
            handover=handover,
        )
        deadline = time.monotonic() + START_TIMEOUT
        ready: tuple[str, Any] = ("error", f"no answer in {START_TIMEOUT:g} s")
        try:
            while not self._closing.is_set() and time.monotonic() < deadline:
                if conn.poll(0.1):
                    ready = conn.recv()
                    break
            else:
                if self._closing.is_set():
                    ready = ("error", "the link was closed while its process started")
        except (EOFError, OSError):
            ready = ("error", f"the link process exited (code {process.poll()})")
        if ready[0] != "ok":
            conn.close()
            _end(process, grace=0.0 if self._closing.is_set() else 5.0)
            raise LinkError(str(ready[1]))
        return process, conn

    def _without_link(
        self, text: str, *, fault: str = "", lost: StopReason | None = None
    ) -> DeviceState:
        """The last state, with no link process running: stopped for ``text`` (``link_process``),
        and for ``lost`` (``link_lost``) and a pending e-stop (holding ``_call_lock``)."""
        state = self._last_state
        why = [r for r in state.why if r.code not in {"link_process", "disconnected"}]
        if lost is not None and not any(r.code == "link_lost" for r in why):
            why.append(lost)
        if self._stopped_meanwhile and not any(r.code == "estop" for r in why):
            why.insert(0, StopReason("estop", "E-stop pressed; reset the e-stop to move again."))
        why.append(StopReason("link_process", text))
        return DeviceState(
            measured_tendons=state.measured_tendons,
            commanded_tendons=state.commanded_tendons,
            timestamp=state.timestamp,
            connected=False,
            estopped=True,
            led=state.led,
            faults=(*state.faults, fault)[-50:] if fault else state.faults,
            why=tuple(why),
            needs_homing=state.needs_homing,
        )


def start_link_process(
    *,
    robot: Robot,
    port: str,
    options: dict[str, Any],
    server_silence: float,
    handover: dict[str, Any] | None = None,
) -> tuple[subprocess.Popen[bytes], Connection]:
    """Start a link process (``python -m app.devices.link_process``) for ``port``; returns it
    and this side's end of its pipe, whose first message is ``("ok", None)`` once the link is
    up or ``("error", text)``. With ``handover`` (the keyword arguments of
    :meth:`~app.devices.serial_link.SerialLinkDevice.take_over`) it replaces a lost link
    process: it is up at once and keeps reconnecting until the bridge answers.

    A fresh interpreter, not a fork (the server's threads and locks stay behind) and not a
    ``multiprocessing`` spawn (which would re-run the caller's main script). Its own session,
    so a Ctrl-C in the terminal reaches only the server, which closes it.
    """
    mine, theirs = socket.socketpair()
    root = str(Path(__file__).resolve().parents[2])  # the directory holding ``app``
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])),
    }
    process = subprocess.Popen(
        [sys.executable, "-m", "app.devices.link_process", str(theirs.fileno()), str(os.getpid())],
        pass_fds=(theirs.fileno(),),
        env=env,
        stdin=subprocess.DEVNULL,
        start_new_session=True,
    )
    theirs.close()
    conn = Connection(mine.detach())
    conn.send(
        {
            "robot_json": json.dumps(robot_to_dict(robot)),
            "port": port,
            "options": options,
            "server_silence": server_silence,
            "handover": handover,
        }
    )
    return process, conn


def _end(process: subprocess.Popen[bytes], *, grace: float = 5.0) -> None:
    """Wait up to ``grace`` (s) for a link process to exit, then kill it and reap it."""
    try:
        process.wait(timeout=grace)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=5.0)


def main(argv: list[str] | None = None) -> int:
    """The link process's entry point: ``python -m app.devices.link_process FD PARENT_PID``."""
    args = sys.argv[1:] if argv is None else argv
    fd, parent_pid = int(args[0]), int(args[1])
    die_with_parent(parent_pid)
    conn = Connection(fd)
    try:
        config = conn.recv()
    except (EOFError, OSError):
        return 1
    serve_link(conn=conn, **config)
    return 0


def serve_link(
    *,
    conn: Connection,
    robot_json: str,
    port: str,
    options: dict[str, Any],
    server_silence: float,
    handover: dict[str, Any] | None = None,
) -> None:
    """The link process: own the port, heartbeat, and answer the server's calls until it
    closes the pipe or dies (then the port is released and the bridge watchdog trips). With
    ``handover`` it replaces a lost link process (:func:`start_link_process`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the server, which stops us
    priority = request_realtime()  # before the link thread starts: it inherits the policy
    robot = robot_from_dict(json.loads(robot_json))
    device = SerialLinkDevice(robot, port=port, **options)
    if handover is not None:
        device.take_over(**handover)
        device.note(f"link process {os.getpid()} took over {port}")
    if priority:
        device.note(f"timing: {priority}")
    try:
        device.connect(keep_trying=handover is not None)
    except LinkError as exc:
        conn.send(("error", str(exc)))
        return
    # Start-up left ~32 000 tracked objects (numpy, pyserial, the robot); every full
    # collection walked them all, holding the GIL for 25-30 ms (measured every ~2.5 min under
    # load) while the link thread waited to send its heartbeat. Frozen, they are never walked.
    gc.freeze()
    conn.send(("ok", None))
    try:
        _answer_calls(conn, device, server_silence)
    finally:
        device.close()


def _answer_calls(conn: Connection, device: SerialLinkDevice, server_silence: float) -> None:
    while True:
        if not conn.poll(server_silence):
            device.suspend(
                f"The server did not talk to its link process for {server_silence:g} s; the "
                "link stopped the arm and let the bridge watchdog trip."
            )
            try:
                conn.poll(None)  # wait for the server (EOF when it is gone)
            except (EOFError, OSError):
                return
            device.resume()
        try:
            op, args = conn.recv()
        except (EOFError, OSError):
            return
        error, result = "", None
        try:
            result = _dispatch(device, op, args)
        except ValueError as exc:
            error = str(exc)
        try:
            conn.send((error, result, device.read_state(), device.extra_state()))
        except (OSError, BrokenPipeError):
            return
        if op == "close":
            return


def _dispatch(device: SerialLinkDevice, op: str, args: tuple[Any, ...]) -> Any:
    if op == "targets":
        device.send_tendon_targets(args[0])
    elif op == "led":
        device.set_led(args[0])
    elif op == "stop":
        device.stop()
    elif op == "reset":
        device.reset_stop()
    elif op == "zero":
        device.zero(modules=args[0])
    elif op == "home":
        return device.home()
    elif op == "close":
        device.close()
    elif op != "state":
        raise ValueError(f"link process: unknown call {op!r}")
    return None


if __name__ == "__main__":
    raise SystemExit(main())
