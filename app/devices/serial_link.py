"""The hardware arm over USB serial: the link protocol of docs/protocol.md via pyserial.

One request is in flight at a time; each waits ``reply_timeout`` for the reply carrying its
sequence number and is retried ``retries`` times. When no valid reply has arrived for
``link_timeout`` (longer than the bridge watchdog, so the bridge has stopped the arm), or the
port errors (cable pulled), the link is dropped and a background thread reopens it every
``reconnect_period``; a request that merely lost its replies to line noise keeps the port open
(its attempts still feed the watchdog). The same thread sends a HEARTBEAT whenever the link has
been idle for ``heartbeat_period``, which also refreshes the measured state.

Every stop is latched with its reason (:class:`~app.devices.stop_reason.StopReason`): the
e-stop, the bridge watchdog, a module fault, and any link loss. After a reconnect the arm stays
stopped (the host sends STOP to the bridge, whatever the bridge remembers) until
:meth:`reset_stop`, which is refused while the link is down.

A bridge reports BOOTED from its boot until a host sends CLEAR_BOOT, and refuses targets
meanwhile. The first connection accepts the bridge's encoder zero (CLEAR_BOOT at once); BOOTED
seen later (the bridge restarted: a power blip, its reset, a reconnect that reset it) stops the
arm and latches ``link_lost`` and ``needs_homing``: the reset is refused until :meth:`home`
confirms that the arm stands at its home pose, makes that pose count 0 and clears BOOTED.

The port is opened exclusively (``flock``): a second process on the same port gets a
:class:`LinkError` naming it. The port may also be a pyserial URL (``socket://HOST:PORT``, e.g.
the emulator's TCP wire); that end serves one host at a time and closes any other connection,
which the handshake reports as the same :class:`LinkError`. In the server this class runs in a
link process of its own (:mod:`app.devices.link_process`), so its timing never waits on the
server's Python work.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import serial
from numpy.typing import NDArray

from app.devices.base import Device, DeviceState
from app.devices.stop_reason import StopCode, StopReason
from app.protocol.errors import ProtocolError
from app.protocol.messages import (
    PROTOCOL_VERSION,
    Ack,
    ClearBoot,
    Discover,
    ErrorCode,
    ErrorReply,
    Heartbeat,
    Hello,
    HelloReply,
    Led,
    Message,
    ModuleFault,
    Modules,
    Packet,
    ResetStop,
    SetTargets,
    State,
    StateFlag,
    Stop,
    Zero,
)
from app.protocol.stream import PacketReader, encode_packet
from core.control import counts_to_tendons, tendons_to_counts
from core.robot import Robot

REPLY_POLL = 0.001
"""Step of the wait for a reply (s): the input count is checked this often."""


class LinkError(RuntimeError):
    """The bridge did not answer, or the port failed."""


class _Unanswered(LinkError):
    """One request got no valid reply after every attempt (the port itself is fine)."""


@dataclass
class LinkStats:
    """Counters of what happened on the link.

    Attributes:
        requests: Requests sent (retries included).
        replies: Valid replies matched to a request.
        retries: Requests re-sent after a timeout.
        bad_frames: Received frames refused (CRC, COBS, length, validation).
        stale_replies: Valid replies with a stale sequence number (discarded).
        link_losses: Times the link was dropped.
        reconnects: Successful (re)connections.
        unanswered: Requests that got no valid reply after every attempt (link kept open).
        process_restarts: Link processes the server replaced (it stalled or exited).
    """

    requests: int = 0
    replies: int = 0
    retries: int = 0
    bad_frames: int = 0
    stale_replies: int = 0
    link_losses: int = 0
    reconnects: int = 0
    unanswered: int = 0
    process_restarts: int = 0


SerialFactory = Callable[..., serial.Serial]


def is_port_url(port: str) -> bool:
    """Whether ``port`` is a pyserial URL (``socket://HOST:PORT``) rather than a device path."""
    return "://" in port


def _closed_by_far_end(exc: Exception) -> bool:
    """Whether ``exc`` says the far end of a TCP port closed or reset the connection."""
    return any(s in str(exc) for s in ("socket disconnected", "Connection reset", "Broken pipe"))


def open_port(port: str, **options: Any) -> serial.Serial:
    """Open a device path or a pyserial URL (``serial.serial_for_url``) with ``options``; a TCP
    connection sends each request at once (no Nagle delay).

    Raises:
        serial.SerialException: the port cannot be opened.
    """
    handle = serial.serial_for_url(port, **options)
    sock = getattr(handle, "_socket", None)  # pyserial's socket:// handler keeps it there
    if isinstance(sock, socket.socket):
        with contextlib.suppress(OSError):
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return cast(serial.Serial, handle)  # the URL handlers have the same interface


_MODULE_FAULT_TEXT = {
    ModuleFault.NO_RESPONSE: "not responding on I2C",
    ModuleFault.DRIVER: "motor driver fault (DRV8801 nFAULT)",
    ModuleFault.ENCODER: "encoder counter fault (LS7366R)",
    ModuleFault.FOLLOWING: "following error too large",
}


class SerialLinkDevice(Device):
    """The real arm behind the bridge (or the emulator), on a serial port.

    Args:
        robot: Module count, tendon bounds, spool radius and encoder resolution.
        port: Serial port path, e.g. ``/dev/ttyACM0`` or the emulator's pty, or a pyserial
            URL such as ``socket://127.0.0.1:PORT`` (the emulator's TCP wire).
        baudrate: UART rate of the bridge (bridge.ino: 500000; ignored by ptys and TCP).
        reply_timeout: Wait for one reply (s).
        retries: Attempts per request before the link counts as lost.
        heartbeat_period: Longest idle time between requests (s); must stay well below the
            bridge watchdog (150 ms).
        link_timeout: The link counts as lost when no valid reply arrived for this long (s);
            longer than the bridge watchdog, so the bridge has stopped the arm by then.
        reconnect_period: Delay between reopen attempts while the link is down (s).
        serial_factory: Opens the port (:func:`open_port`); injectable.
        clock: Monotonic clock (s).
    """

    kind = "serial"

    def __init__(
        self,
        robot: Robot,
        *,
        port: str,
        baudrate: int = 500_000,
        reply_timeout: float = 0.03,
        retries: int = 3,
        heartbeat_period: float = 0.04,
        link_timeout: float = 0.5,
        reconnect_period: float = 0.25,
        serial_factory: SerialFactory = open_port,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not port:
            raise ValueError("serial link: port must be a non-empty path")
        if not 0.001 <= reply_timeout <= 5.0:
            raise ValueError(
                f"serial link: reply_timeout must be in [0.001, 5] s, got {reply_timeout}"
            )
        if not 1 <= retries <= 20:
            raise ValueError(f"serial link: retries must be in [1, 20], got {retries}")
        if not 0.005 <= heartbeat_period <= 0.1:
            raise ValueError(
                f"serial link: heartbeat_period must be in [0.005, 0.1] s, got {heartbeat_period}"
            )
        if not 0.05 <= link_timeout <= 30.0:
            raise ValueError(
                f"serial link: link_timeout must be in [0.05, 30] s, got {link_timeout}"
            )
        if not 0.01 <= reconnect_period <= 60.0:
            raise ValueError(
                f"serial link: reconnect_period must be in [0.01, 60] s, got {reconnect_period}"
            )
        self.robot = robot
        self.port = port
        self.baudrate = int(baudrate)
        self.reply_timeout = float(reply_timeout)
        self.retries = int(retries)
        self.heartbeat_period = float(heartbeat_period)
        self.reconnect_period = float(reconnect_period)
        self.link_timeout = float(link_timeout)
        self.stats = LinkStats()
        self.firmware: HelloReply | None = None
        self.addresses: tuple[int, ...] = ()
        self._factory = serial_factory
        self._clock = clock
        self._io = threading.Lock()  # one request in flight
        self._lock = threading.Lock()  # cached state
        self._serial: serial.Serial | None = None
        self._read_size = 4096 if is_port_url(port) else 0  # 0: what the tty says is waiting
        self._reader = PacketReader()
        self._seq = 0
        self._last_request = 0.0
        self._last_reply = 0.0
        zero = robot.straight_tendons()
        self._measured = zero.copy()
        self._commanded = zero.copy()
        self._timestamp = clock()
        self._connected = False
        self._bridge_stopped = False
        self._latched: dict[StopCode, str] = {}  # stops that hold until reset_stop
        self._suspended = threading.Event()  # heartbeats paused: the bridge watchdog trips
        self._bridge_seen = False  # after the first handshake, BOOTED means a restart
        self._stop_unsent = False  # a restart was seen in a reply: STOP goes out next
        self._led = False
        self._flags = 0
        self._module_faults = [0] * robot.n_modules
        self._faults: collections.deque[str] = collections.deque(maxlen=50)
        self._closing = threading.Event()
        self._thread: threading.Thread | None = None

    # -- Device interface ------------------------------------------------------------------

    def connect(self, *, keep_trying: bool = False) -> None:
        """Open the port, handshake, and start the heartbeat/reconnect thread.

        Args:
            keep_trying: If the first handshake fails, start the thread anyway: it reopens
                the port every ``reconnect_period`` (a replacement link process).

        Raises:
            LinkError: the port cannot be opened or the bridge is incompatible (the thread
                is not started; call again after fixing the cause). Not with ``keep_trying``.
        """
        if self._thread is not None:
            return
        with self._io:
            try:
                self._open_and_handshake()
            except LinkError:
                if not keep_trying:
                    raise
        self._closing.clear()
        self._thread = threading.Thread(target=self._run, name="serial-link", daemon=True)
        self._thread.start()

    def send_tendon_targets(self, tendons: NDArray[np.float64]) -> None:
        """Send targets (N, 3) (m) as encoder counts in one SET_TARGETS frame.

        While e-stopped or disconnected the targets are not sent and a fault is recorded.

        Raises:
            ValueError: wrong shape, non-finite or out-of-bound targets; nothing is sent.
        """
        checked = self.robot.check_tendons(tendons, name="tendon targets")
        counts = tendons_to_counts(self.robot, checked)
        with self._lock:
            if not self._connected:
                self._fault("command dropped: serial link is down")
                return
            if self._why():
                self._fault("command ignored: e-stop is active")
                return
        reply = self._request_or_drop(SetTargets(counts=tuple(int(c) for c in counts.ravel())))
        if isinstance(reply, State):
            with self._lock:
                self._commanded = counts_to_tendons(self.robot, counts)

    def read_state(self) -> DeviceState:
        """The latest reported state (refreshed by every reply, at least every heartbeat)."""
        with self._lock:
            return DeviceState(
                measured_tendons=self._measured.copy(),
                commanded_tendons=self._commanded.copy(),
                timestamp=self._timestamp,
                connected=self._connected,
                estopped=bool(why := self._why()),
                led=self._led,
                faults=tuple(self._faults),
                why=why,
                needs_homing="needs_homing" in self._latched,
            )

    def extra_state(self) -> dict[str, Any]:
        """Port, firmware version, module addresses and link counters (for the studio)."""
        with self._lock:
            hello = self.firmware
            return {
                "port": self.port,
                "firmware": None
                if hello is None
                else f"{hello.firmware_major}.{hello.firmware_minor}",
                "protocol_version": None if hello is None else hello.protocol_version,
                "watchdog_ms": None if hello is None else hello.watchdog_ms,
                "modules": [f"{a:#04x}" for a in self.addresses],
                "link": dataclasses.asdict(self.stats),
            }

    def set_led(self, on: bool) -> None:
        """Switch the tip LED (recorded as a fault if the bridge does not acknowledge)."""
        reply = self._request_or_drop(Led(on=bool(on)))
        if isinstance(reply, Ack):
            with self._lock:
                self._led = bool(on)

    def stop(self) -> None:
        """E-stop: the bridge holds every module; refuses targets until :meth:`reset_stop`.

        Latched locally first, so nothing more is sent even if the STOP frame is lost (the
        bridge watchdog then stops the modules on link loss).
        """
        with self._lock:
            self._latch("estop", "E-stop pressed; reset the e-stop to move again.")
            self._commanded = self._measured.copy()
            connected = self._connected
        if connected:
            self._request_or_drop(Stop())

    def reset_stop(self) -> None:
        """Clear every latched stop (e-stop, watchdog, module fault, link loss) if the bridge
        agrees; refused (recorded, ``why`` unchanged) while the link is down, a module is
        missing or the arm needs homing (:meth:`home`)."""
        with self._lock:
            if not self._connected:
                self._fault("cannot reset the e-stop: serial link is down")
                return
            if "needs_homing" in self._latched:
                self._fault("cannot reset the e-stop: the bridge restarted; home the arm first")
                return
        reply = self._request_or_drop(ResetStop())
        if isinstance(reply, Ack):
            with self._lock:
                # A restart seen meanwhile still needs homing: the RESET_STOP did not clear it.
                homing = self._latched.get("needs_homing")
                self._latched.clear()
                if homing is not None:
                    self._latched["needs_homing"] = homing
                self._bridge_stopped = False
                self._commanded = self._measured.copy()
            self._request_or_drop(Heartbeat())
        elif reply is None:
            with self._lock:
                self._fault("cannot reset the e-stop: the bridge did not answer")

    def home(self) -> str:
        """Confirm the home pose: the arm, stopped, stands at its home pose (count 0: every
        tendon at extension 0, straight and fully compressed). After a STOP (the bridge holds
        meanwhile), ZERO makes that pose count 0 on every module and CLEAR_BOOT accepts it,
        which clears ``needs_homing``; the e-stop stays latched until :meth:`reset_stop`.
        Refused (nothing sent) while the link is down, the arm is not stopped or a module is
        missing.

        Returns:
            "" once homed, else why not (also in the faults).
        """
        with self._lock:
            refusal = ""
            if not self._connected:
                refusal = "the serial link is down"
            elif not self._why():
                refusal = "the arm is not stopped; press the e-stop first"
            elif any(f & ModuleFault.NO_RESPONSE for f in self._module_faults):
                refusal = "a module is not responding"
        every = (1 << self.robot.n_modules) - 1
        # STOP first: the bridge holds while its zero moves, even if it restarted a moment ago.
        for message in () if refusal else (Stop(), Zero(mask=every), ClearBoot()):
            if not isinstance(self._request_or_drop(message), Ack):
                refusal = f"the bridge did not acknowledge {message.TYPE.name}"
                break
        if refusal:
            with self._lock:
                self._fault(f"cannot home the arm: {refusal}")
            return refusal
        self._request_or_drop(Heartbeat())
        with self._lock:
            self._latched.pop("needs_homing", None)
            self._commanded = self._measured.copy()
            self._fault("homed: the arm's pose is count 0 on every module")
        return ""

    def take_over(
        self, *, stops: tuple[StopReason, ...], stats: dict[str, int], faults: tuple[str, ...]
    ) -> None:
        """Continue from a link that was replaced (before :meth:`connect`): its latched
        ``stops`` hold here (the handshake sends STOP), its counters and fault log go on, and
        the bridge counts as met, so BOOTED means it restarted."""
        with self._lock:
            for reason in stops:
                self._latch(reason.code, reason.text)
            known = {f.name for f in dataclasses.fields(LinkStats)}
            self.stats = LinkStats(**{k: int(v) for k, v in stats.items() if k in known})
            self._faults.extend(faults)
            self._bridge_seen = True

    def suspend(self, text: str) -> None:
        """Stop the arm and stop heartbeating (the port is released, so the bridge watchdog
        trips even if the STOP frame is lost); latched as ``server_silent`` with ``text``.
        :meth:`resume` lets the link reconnect (still stopped)."""
        with self._lock:
            self._latch("server_silent", text)
            connected = self._connected
        if connected:
            self._request_or_drop(Stop())
        self._suspended.set()
        with self._io:
            self._close_port()
            with self._lock:
                if self._connected:
                    self.stats.link_losses += 1
                self._connected = False

    def resume(self) -> None:
        """Undo :meth:`suspend`: reconnect (the stop stays latched until reset)."""
        self._suspended.clear()

    def close(self) -> None:
        """Stop the arm (best effort), stop the thread and release the port."""
        self.stop()
        self._closing.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout=2.0)
        self._thread = None
        with self._io:
            self._close_port()
        with self._lock:
            self._connected = False

    # -- extras ----------------------------------------------------------------------------

    def zero(self, *, modules: tuple[int, ...] | None = None) -> None:
        """Home: the current position becomes count 0 (extension 0) on ``modules`` (all)."""
        chosen = range(self.robot.n_modules) if modules is None else modules
        mask = 0
        for i in chosen:
            if not 0 <= i < self.robot.n_modules:
                raise ValueError(f"zero: module index {i} out of range")
            mask |= 1 << i
        self._request_or_drop(Zero(mask=mask))
        self._request_or_drop(Heartbeat())

    # -- link machinery --------------------------------------------------------------------

    def _run(self) -> None:
        while not self._closing.is_set():
            with self._lock:
                connected = self._connected
            if not connected:
                if self._closing.wait(self.reconnect_period):
                    break
                if self._suspended.is_set():
                    continue
                with self._io, contextlib.suppress(LinkError):
                    self._open_and_handshake()
                continue
            wait = self._last_request + self.heartbeat_period - self._clock()
            if wait > 0:
                if self._closing.wait(min(wait, self.heartbeat_period)):
                    break
                if self._clock() - self._last_request < self.heartbeat_period:
                    continue
            if self._stop_unsent:
                self._stop_unsent = False
                self._request_or_drop(Stop())
                continue
            self._request_or_drop(Heartbeat())

    def _open_and_handshake(self) -> None:
        """Open the port and run HELLO/DISCOVER/HEARTBEAT (holding ``_io``)."""
        self._close_port()
        try:
            port = self._factory(
                self.port,
                baudrate=self.baudrate,
                timeout=0.0,
                write_timeout=0.5,
                exclusive=True,
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            if "exclusively lock" in str(exc):
                raise LinkError(
                    f"cannot open {self.port}: another process has it open (is a second "
                    "server running on this port?)"
                ) from None
            raise LinkError(f"cannot open {self.port}: {exc}") from None
        self._serial = port
        self._reader.reset()
        try:
            port.reset_input_buffer()
            hello = self._transact(Hello())
            if not isinstance(hello, HelloReply):
                raise LinkError(f"bridge answered HELLO with {hello.TYPE.name}")
            if hello.protocol_version != PROTOCOL_VERSION:
                raise LinkError(
                    f"bridge speaks protocol v{hello.protocol_version}, we speak "
                    f"v{PROTOCOL_VERSION}"
                )
            modules = self._transact(Discover())
            if not isinstance(modules, Modules):
                raise LinkError(f"bridge answered DISCOVER with {modules.TYPE.name}")
            if len(modules.addresses) != self.robot.n_modules:
                raise LinkError(
                    f"bridge found {len(modules.addresses)} module boards "
                    f"({', '.join(hex(a) for a in modules.addresses) or 'none'}); "
                    f"the robot has {self.robot.n_modules}"
                )
            with self._lock:
                stop_requested = bool(self._latched)
            if stop_requested:  # a stop latched while the link was down reaches the bridge
                self._transact(Stop())
            state = self._transact(Heartbeat())
            if not isinstance(state, State):
                raise LinkError(f"bridge answered HEARTBEAT with {state.TYPE.name}")
            if state.flags & StateFlag.BOOTED:
                if self._bridge_seen:  # it restarted: its zero is not the one we knew
                    with self._lock:
                        self._latch_restart()
                    if not stop_requested:
                        self._transact(Stop())
                elif not isinstance(ack := self._transact(ClearBoot()), Ack):
                    raise LinkError(f"bridge answered CLEAR_BOOT with {ack.TYPE.name}")
                state = self._transact(Heartbeat())
                if not isinstance(state, State):
                    raise LinkError(f"bridge answered HEARTBEAT with {state.TYPE.name}")
        except LinkError as exc:
            self._close_port()
            if is_port_url(self.port) and _closed_by_far_end(exc):
                exc = LinkError(
                    f"cannot open {self.port}: it closed the connection at the handshake; "
                    "another process has it open (is a second server running on this port?)"
                )
            with self._lock:
                self._fault(f"connect failed: {exc}")
            raise exc from None
        self.firmware, self.addresses = hello, modules.addresses
        budget = self.heartbeat_period + self.retries * self.reply_timeout
        if budget >= hello.watchdog_ms / 1000.0:
            self._fault(
                f"timing: heartbeat {self.heartbeat_period * 1000:.0f} ms + {self.retries} x "
                f"{self.reply_timeout * 1000:.0f} ms reply timeout exceeds the bridge watchdog "
                f"({hello.watchdog_ms} ms); one lost frame may stop the arm"
            )
        with self._lock:
            was_lost = self.stats.link_losses > 0
            self._bridge_seen = True
            self._stop_unsent = False  # the handshake stopped the arm if it had to
            self._connected = True
            self._last_reply = self._clock()
            self.stats.reconnects += 1
            self._apply_state(state)
            self._commanded = self._measured.copy()
            self._fault(
                f"{'reconnected to' if was_lost else 'connected to'} bridge firmware "
                f"{hello.firmware_major}.{hello.firmware_minor} on {self.port}, "
                f"{len(modules.addresses)} modules"
            )

    def _close_port(self) -> None:
        if self._serial is not None:
            with contextlib.suppress(serial.SerialException, OSError):
                self._serial.close()
            self._serial = None

    def _request_or_drop(self, message: Message) -> Message | None:
        """One request; on link failure the link is dropped (reported) and None returned."""
        with self._io:
            if self._serial is None:
                return None
            try:
                reply = self._transact(message)
            except _Unanswered as exc:
                silent = self._clock() - self._last_reply
                self.stats.unanswered += 1
                if silent < self.link_timeout:
                    return None  # line noise: the port stays open, the next request retries
                self._drop(f"{exc}; no valid reply for {silent * 1000:.0f} ms")
                return None
            except LinkError as exc:
                self._drop(str(exc))
                return None
            self._last_reply = self._clock()
        with self._lock:
            if isinstance(reply, State):
                self._apply_state(reply)
            elif isinstance(reply, ErrorReply):
                self._apply_error(message, reply)
        return reply

    def _drop(self, cause: str) -> None:
        """Close the port and latch the link loss (holding ``_io``)."""
        self._close_port()
        with self._lock:
            if self._connected:
                self.stats.link_losses += 1
                self._fault(f"link lost ({cause}); reconnecting every {self.reconnect_period:g} s")
                self._latch(
                    "link_lost",
                    f"The link to the bridge on {self.port} was lost ({cause}); the arm stays "
                    "stopped until the e-stop is reset.",
                )
            self._connected = False

    def _transact(self, message: Message) -> Message:
        """Send ``message`` and wait for the reply with its sequence number (holding ``_io``).

        Raises:
            LinkError: the port failed, or no valid reply after ``retries`` attempts.
        """
        port = self._serial
        if port is None:
            raise LinkError("port is closed")
        for attempt in range(self.retries):
            self._seq = (self._seq + 1) & 0xFF
            seq = self._seq
            if attempt:
                self.stats.retries += 1
            self.stats.requests += 1
            try:
                # A leading delimiter flushes any partial frame left by line noise.
                port.write(b"\x00" + encode_packet(Packet(seq, message)))
                self._last_request = self._clock()
                reply = self._await(port, seq)
            except (serial.SerialException, OSError) as exc:
                raise LinkError(f"serial port error: {exc}") from None
            if reply is not None:
                self.stats.replies += 1
                return reply
        raise _Unanswered(f"no reply to {message.TYPE.name} after {self.retries} attempts")

    def _await(self, port: serial.Serial, seq: int) -> Message | None:
        """Wait up to ``reply_timeout`` for the reply numbered ``seq``.

        Polls the input count (TIOCINQ), sleeping ``REPLY_POLL`` between, and reads only
        bytes already waiting: never ``select``/``read`` on an empty tty. The kernel hands tty
        input over in deferred work at normal priority, and ``select``/``read`` on an empty
        tty wait for that work without a timeout (``__flush_work``); on a loaded 2-core
        machine it ran up to 230 ms late, and a link thread waiting in ``select`` (30 ms
        timeout) slept 100-130 ms, sending no heartbeat meanwhile. Polling, a late reply only
        costs a retry, and every retry is a frame that feeds the bridge watchdog. (A TCP
        port's input count only says whether bytes wait; then everything waiting is read.)
        """
        deadline = self._clock() + self.reply_timeout
        while True:
            waiting = port.in_waiting
            if waiting:
                chunk = port.read(max(waiting, self._read_size))
                for item in self._reader.feed(chunk):
                    if isinstance(item, ProtocolError):
                        self.stats.bad_frames += 1
                    elif item.seq != seq:
                        self.stats.stale_replies += 1
                    else:
                        return item.message
                continue
            remaining = deadline - self._clock()
            if remaining <= 0:
                return None
            time.sleep(min(REPLY_POLL, remaining))

    def _apply_state(self, state: State) -> None:
        """Update the cache from a STATE report (holding ``_lock``)."""
        n = self.robot.n_modules
        if len(state.modules) != n:
            self._fault(f"state report for {len(state.modules)} modules, robot has {n}")
            return
        counts = np.array([m.counts for m in state.modules], dtype=np.int64)
        self._measured = counts_to_tendons(self.robot, counts)
        self._timestamp = self._clock()
        stopped = bool(state.flags & StateFlag.STOPPED)
        rising = state.flags & ~self._flags
        if state.flags & StateFlag.WATCHDOG:
            if rising & StateFlag.WATCHDOG:
                self._fault("bridge watchdog stopped the arm (no heartbeat); reset the e-stop")
            self._latch(
                "watchdog",
                "The bridge watchdog stopped the arm: no valid frame reached it in time.",
            )
        if state.flags & StateFlag.FAULT:
            if rising & StateFlag.FAULT:
                self._fault("bridge stopped the arm after a module fault; reset the e-stop")
            self._latch("module_fault", "The bridge stopped the arm after a module fault.")
        if state.flags & StateFlag.BOOTED and self._bridge_seen and self._connected:
            self._latch_restart()
            if not stopped:  # restarted under a live link: the heartbeat thread sends STOP
                self._stop_unsent = True
        self._flags = state.flags
        self._bridge_stopped = stopped
        self._led = bool(state.flags & StateFlag.LED)
        for i, m in enumerate(state.modules):
            new = m.faults & ~self._module_faults[i]
            for bit, text in _MODULE_FAULT_TEXT.items():
                if new & bit:
                    address = self.addresses[i] if i < len(self.addresses) else 0x10 + i
                    self._fault(f"module {i} (I2C {address:#04x}): {text}")
            if self._module_faults[i] and not m.faults:
                self._fault(f"module {i}: fault cleared")
            self._module_faults[i] = m.faults

    def _apply_error(self, request: Message, reply: ErrorReply) -> None:
        """Record an ERROR reply (holding ``_lock``)."""
        code = ErrorCode(reply.code)
        if code == ErrorCode.STOPPED:
            self._bridge_stopped = True
            self._fault(f"bridge refused {request.TYPE.name}: arm is stopped")
        elif code == ErrorCode.MODULE_FAULT:
            self._fault(f"bridge refused {request.TYPE.name}: module {reply.detail} is faulty")
            self._latch(
                "module_fault",
                f"Module {reply.detail} is not responding on I2C (the bridge refused the reset); "
                "reset the e-stop once it is back.",
            )
        elif code == ErrorCode.MODULE_COUNT:
            self._fault(
                f"bridge refused {request.TYPE.name}: it drives {reply.detail} modules, "
                f"the robot has {self.robot.n_modules}"
            )
        else:
            self._fault(f"bridge refused {request.TYPE.name}: {code.name} (detail {reply.detail})")

    def note(self, text: str) -> None:
        """Add ``text`` to the fault log (e.g. a timing warning)."""
        with self._lock:
            self._fault(text)

    def _latch_restart(self) -> None:
        """The bridge reports BOOTED after the first connection (holding ``_lock``): latch
        ``needs_homing`` and ``link_lost`` (it forgot every stop; the reset re-arms)."""
        if "needs_homing" not in self._latched:
            self._fault("the bridge restarted; its encoder zero may be off: home the arm")
        self._latch(
            "needs_homing",
            "The bridge restarted, so its encoders may no longer count from the arm's home "
            "pose: put the arm at its home pose (straight, fully compressed) and confirm it "
            "(Confirm home pose, POST /api/v1/device/home), then reset the e-stop.",
        )
        self._latch(
            "link_lost",
            f"The bridge on {self.port} restarted and forgot its stops; the arm stays stopped "
            "until the e-stop is reset.",
        )

    def _latch(self, code: StopCode, text: str) -> None:
        """Hold a stop for ``code`` until :meth:`reset_stop` (holding ``_lock``)."""
        self._latched.setdefault(code, text)

    def _why(self) -> tuple[StopReason, ...]:
        """Every reason motion is refused now (holding ``_lock``)."""
        missing = [i for i, f in enumerate(self._module_faults) if f & ModuleFault.NO_RESPONSE]
        why = [
            StopReason(code, text)
            for code, text in self._latched.items()
            if not (code == "module_fault" and missing)  # said below, with the module
        ]
        if not self._connected:
            what = (
                "heartbeats are suspended"
                if self._suspended.is_set()
                else f"reconnecting every {self.reconnect_period:g} s"
            )
            why.append(
                StopReason("disconnected", f"The serial link to {self.port} is down ({what}).")
            )
        if missing:
            why.append(
                StopReason(
                    "module_fault",
                    f"Module {', '.join(map(str, missing))} is not responding on I2C; the "
                    "e-stop cannot be reset until it is back.",
                )
            )
        if self._bridge_stopped and not why:
            why.append(StopReason("bridge_stopped", "The bridge reports the arm stopped."))
        return tuple(why)

    def _fault(self, text: str) -> None:
        """Append a fault message unless it repeats the newest one (holding ``_lock``)."""
        if not self._faults or self._faults[-1] != text:
            self._faults.append(text)
