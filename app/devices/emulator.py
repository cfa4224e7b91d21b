"""Emulated bridge (Arduino Mega) and module boards (ATmega32U4) on a pty or TCP.

``python -m app emulator`` serves the link protocol of docs/protocol.md on a pty and prints
its path; open that path with :class:`app.devices.serial_link.SerialLinkDevice` (or any serial
tool). ``--listen 127.0.0.1:PORT`` serves the same bytes over TCP instead (one host at a time)
and prints ``socket://127.0.0.1:PORT``, which the link opens as a pyserial URL.
It behaves like ``firmware/bridge/bridge.ino``: the same replies, the same watchdog (modules
stop when no valid frame arrived for ``watchdog`` seconds), the same latched stops. The motors
follow :func:`core.control.motor_model.motor_step` (the simulator's model) and report whole
encoder counts.

Faults can be injected live (:meth:`EmulatedBridge.set_faults`, :meth:`unplug`,
:meth:`replug`, :meth:`restart`): dropped and corrupted bytes, slow replies, module boards that
stop answering, a bridge that reboots (``kill -USR1`` does that to ``python -m app emulator``).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import dataclasses
import gc
import json
import os
import random
import select
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from app.devices.emulator_wire import PtyWire, TcpWire, Wire
from app.process.realtime import request_realtime
from app.process.threads import StoppableThread
from app.protocol.errors import ProtocolError
from app.protocol.framing import FrameDecoder, encode_frame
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
    ModuleState,
    Packet,
    ResetStop,
    SetTargets,
    State,
    StateFlag,
    Stop,
    Zero,
    decode_payload,
    encode_payload,
)
from core.control import MotorParams, MotorState, motor_step
from core.robot import Robot

FIRMWARE_VERSION = (1, 1)
FIRST_MODULE_ADDRESS = 0x10
MAX_GAPS = 200_000
"""Frame gaps the emulator keeps for its statistics (about 80 min of 40 ms heartbeats)."""
MODULE_MISSES_TO_FAULT = 3
"""Consecutive unanswered I2C polls before the bridge declares a module lost (as bridge.ino)."""

_REASON_TO_CODE = {
    "version": ErrorCode.BAD_VERSION,
    "type": ErrorCode.UNKNOWN_TYPE,
    "length": ErrorCode.BAD_LENGTH,
    "value": ErrorCode.BAD_VALUE,
}


@dataclass(frozen=True)
class FaultInjection:
    """Faults the emulator injects; all off by default.

    Attributes:
        drop_rate: Probability that any byte (either direction) is lost.
        corrupt_rate: Probability that any byte (either direction) has bits flipped.
        reply_delay: Extra delay before every reply (s).
        dead_modules: Indices of module boards that stop answering on the I2C bus.
        mute: Whether the bridge ignores every frame (a hung bridge).
    """

    drop_rate: float = 0.0
    corrupt_rate: float = 0.0
    reply_delay: float = 0.0
    dead_modules: frozenset[int] = field(default_factory=frozenset)
    mute: bool = False

    def __post_init__(self) -> None:
        for name in ("drop_rate", "corrupt_rate"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"faults.{name}: expected a probability in [0, 1], got {value}")
        if not 0.0 <= self.reply_delay <= 10.0:
            raise ValueError(f"faults.reply_delay: expected 0..10 s, got {self.reply_delay}")


@dataclass
class EmulatorStats:
    """What the emulated bridge saw (for tests and benchmarks).

    Attributes:
        frames_ok: Valid requests handled.
        frames_bad: Frames dropped for CRC/COBS/length errors.
        errors_sent: ERROR replies sent.
        watchdog_trips: Times the watchdog stopped the modules.
        watchdog_latency: Last trip: time from the last valid frame to the stop (s).
        bytes_dropped: Bytes removed by fault injection.
        bytes_corrupted: Bytes altered by fault injection.
        frame_gaps: Time between consecutive valid frames once armed (s), newest last (the
            last ``MAX_GAPS`` kept); what the watchdog measures.
        motor_seconds: Time the motors have been stepped (s): the bridge's own clock, which
            falls behind the wall clock when its thread waits for the CPU.
    """

    frames_ok: int = 0
    frames_bad: int = 0
    errors_sent: int = 0
    watchdog_trips: int = 0
    watchdog_latency: float | None = None
    bytes_dropped: int = 0
    bytes_corrupted: int = 0
    frame_gaps: collections.deque[float] = field(
        default_factory=lambda: collections.deque(maxlen=MAX_GAPS)
    )
    motor_seconds: float = 0.0

    def gap_summary(self, *, watchdog: float | None = None) -> dict[str, float | int]:
        """Frame gaps the bridge saw: ``n``, ``p50``, ``p99``, ``max`` (s), the trips, and
        with ``watchdog`` (s) ``over_watchdog``: gaps that would trip it (a stopped arm does
        not trip again, so trips alone undercount)."""
        gaps = np.array(self.frame_gaps, dtype=float)
        summary: dict[str, float | int] = {
            "n": int(gaps.size),
            "watchdog_trips": self.watchdog_trips,
            "frames_ok": self.frames_ok,
            "frames_bad": self.frames_bad,
        }
        if watchdog is not None:
            summary["over_watchdog"] = int(np.count_nonzero(gaps > watchdog))
        if gaps.size:
            summary.update(
                p50=float(np.percentile(gaps, 50)),
                p99=float(np.percentile(gaps, 99)),
                max=float(gaps.max()),
            )
        return summary


class EmulatedBridge:
    """The bridge and its module boards, served on a pty (or TCP) by a background thread.

    Args:
        robot: Supplies the number of modules, tendon bounds and motor parameters.
        link_path: If given, a stable symlink to the current pty (survives unplug/replug,
            like ``/dev/ttyACM0``); else use the pty's own path.
        listen: If given, ``(host, port)`` to serve on over TCP instead of a pty (port 0: a
            free one, kept across unplug/replug); :attr:`port` is then ``socket://host:port``.
        watchdog: Heartbeat timeout after which the modules stop (s); the protocol promises
            a stop within 0.2 s of the last valid frame.
        rate_hz: Motor stepping rate (Hz).
        initial: Initial tendon extensions (N, 3) (m); default straight and compressed.
        seed: Seed of the fault-injection random generator.
        baudrate: If given, replies are delayed by the wire time of request and reply at
            this UART rate (10 bits per byte), like the Mega's USB-serial converter; None
            for an ideal link.
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        robot: Robot,
        *,
        link_path: str | os.PathLike[str] | None = None,
        listen: tuple[str, int] | None = None,
        watchdog: float = 0.15,
        rate_hz: float = 500.0,
        initial: NDArray[np.float64] | None = None,
        seed: int = 0,
        baudrate: int | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if baudrate is not None and not 1200 <= baudrate <= 4_000_000:
            raise ValueError(f"emulator: baudrate must be in [1200, 4000000], got {baudrate}")
        self.baudrate = baudrate
        if listen is not None and link_path is not None:
            raise ValueError("emulator: a stable link path is for a pty, not with listen")
        if listen is not None and not 0 <= listen[1] <= 65535:
            raise ValueError(f"emulator: listen port must be in [0, 65535], got {listen[1]}")
        self._listen = listen
        if not 0.01 <= watchdog <= 60.0:
            raise ValueError(f"emulator: watchdog must be in [0.01, 60] s, got {watchdog}")
        if not 10.0 <= rate_hz <= 10000.0:
            raise ValueError(f"emulator: rate_hz must be in [10, 10000], got {rate_hz}")
        self.robot = robot
        self.n_modules = robot.n_modules
        self.watchdog = float(watchdog)
        self.period = 1.0 / rate_hz
        self.link_path = Path(link_path) if link_path is not None else None
        self.params = MotorParams.from_actuation(robot.actuation)
        self.addresses = tuple(FIRST_MODULE_ADDRESS + i for i in range(self.n_modules))
        start = robot.check_tendons(
            robot.straight_tendons() if initial is None else initial, name="initial"
        )
        self._clock = clock
        self._rng = random.Random(seed)
        self._lock = threading.RLock()
        self._motors = MotorState.at_rest(start)
        self._target = start.copy()
        self._zero = np.zeros_like(start)  # true extension at count 0, per tendon
        self._misses = np.zeros(self.n_modules, dtype=int)
        self._module_faults = np.zeros(self.n_modules, dtype=int)
        self._stopped = False
        self._watchdog_flag = False
        self._fault_flag = False
        self._led = False
        self._armed = False  # the watchdog arms at the first valid frame
        self._booted = True  # until CLEAR_BOOT: targets are refused
        self._last_rx = clock()
        self._faults = FaultInjection()
        self._outbox: list[tuple[float, bytes]] = []
        self._decoder = FrameDecoder()
        self._wire: Wire | None = None
        self._session = 0
        self._worker = StoppableThread(self._run, name="emulated-bridge")
        self.stats = EmulatorStats()

    # -- lifecycle -------------------------------------------------------------------------

    @property
    def port(self) -> str:
        """The path to open: the stable link if configured, else the current pty, or the
        ``socket://host:port`` URL when serving over TCP."""
        if self.link_path is not None:
            return str(self.link_path)
        with self._lock:
            if self._wire is None:
                raise RuntimeError("emulator: not started or unplugged")
            return self._wire.path

    def start(self) -> EmulatedBridge:
        """Open the pty (or listen) and start serving (idempotent); returns self."""
        with self._lock:
            if self._worker.running:
                return self
            self._plug()
            self._worker.start()
        return self

    def close(self) -> None:
        """Stop serving and release the wire."""
        self._worker.stop()
        with self._lock:
            self._unplug()

    def __enter__(self) -> EmulatedBridge:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def unplug(self) -> None:
        """Pull the USB cable: the pty (or the TCP connection and listener) disappears (the
        host sees I/O errors)."""
        with self._lock:
            self._unplug()

    def replug(self) -> None:
        """Plug the cable back in: a fresh pty (behind the same ``link_path``), or listening
        again on the same TCP port."""
        with self._lock:
            self._unplug()
            self._plug()

    def _plug(self) -> None:
        if self._listen is not None:
            host, port = self._listen
            wire = TcpWire(host=host, port=port)
            self._listen = (host, wire.port)  # a replug listens on the same port
            self._wire = wire
        else:
            self._wire = PtyWire()
        self._session = self._wire.sessions
        self._decoder.reset()
        self._outbox.clear()
        if self.link_path is not None:
            tmp = self.link_path.with_name(self.link_path.name + ".tmp")
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            tmp.symlink_to(self._wire.path)
            tmp.replace(self.link_path)

    def _unplug(self) -> None:
        if self._wire is not None:
            self._wire.close()
            self._wire = None
        if self.link_path is not None:
            with contextlib.suppress(FileNotFoundError):
                self.link_path.unlink()

    def restart(self) -> None:
        """The bridge reboots, as after a glitch of the supply it shares with the module boards:
        its latches return to their power-up state (not stopped, watchdog unarmed, LED off,
        BOOTED set, so targets are refused until CLEAR_BOOT), the bytes in flight are lost, and
        the module boards' counters restart at 0 where the spools are (the arm does not move,
        but its counts no longer measure from home). The line stays: the USB-serial converter
        is powered by the host."""
        with self._lock:
            here = self._motors.position.copy()
            self._motors = MotorState.at_rest(here)
            self._target = here.copy()
            self._zero = here.copy()
            self._misses[:] = 0
            self._module_faults[:] = 0
            self._stopped = self._watchdog_flag = self._fault_flag = self._led = False
            self._armed = False
            self._booted = True
            self._decoder.reset()
            self._outbox.clear()

    def set_faults(self, **changes: object) -> FaultInjection:
        """Change injected faults (fields of :class:`FaultInjection`); returns the new set."""
        with self._lock:
            if "dead_modules" in changes:
                changes["dead_modules"] = frozenset(changes["dead_modules"])  # type: ignore[arg-type]
            self._faults = dataclasses.replace(self._faults, **changes)  # type: ignore[arg-type]
            return self._faults

    def send_noise(self, data: bytes) -> None:
        """Put ``data`` on the line towards the host as it is (garbage, partial frames)."""
        with self._lock:
            if self._wire is not None:
                self._wire.send(data)

    # -- inspection ------------------------------------------------------------------------

    def true_tendons(self) -> NDArray[np.float64]:
        """The motors' true tendon extensions (N, 3) (m)."""
        with self._lock:
            return self._motors.position.copy()

    def gap_summary(self) -> dict[str, float | int]:
        """:meth:`EmulatorStats.gap_summary`, taken while the serving thread waits."""
        with self._lock:
            return self.stats.gap_summary(watchdog=self.watchdog)

    @property
    def stopped(self) -> bool:
        """Whether the modules are stopped (e-stop, watchdog or module fault)."""
        with self._lock:
            return self._stopped

    # -- the serving loop ------------------------------------------------------------------

    def _run(self, stop: threading.Event) -> None:
        last = self._clock()
        while not stop.is_set():
            with self._lock:
                wire = self._wire
            data = b""
            if wire is None:
                time.sleep(self.period)
                now = self._clock()
            else:
                ready: Sequence[object] = ()
                with contextlib.suppress(OSError, ValueError):  # unplugged under our feet
                    ready = select.select(wire.waitables(), [], [], self.period)[0]
                # The clock is read before the line: bytes that arrived while this thread
                # waited for the CPU count as received by then (a UART interrupt on the real
                # bridge takes them at once), so a starved emulator never trips falsely.
                now = self._clock()
                with self._lock:
                    data = wire.receive(ready) if wire is self._wire else b""
                    if wire.sessions != self._session:  # a new host: drop the old one's bytes
                        self._session = wire.sessions
                        self._decoder.reset()
                        self._outbox.clear()
            with self._lock:
                if data:
                    self._receive(self._inject(data), now)
                self._step(min(now - last, 0.05), now)
                self._flush(now)
            last = now

    def _inject(self, data: bytes) -> bytes:
        faults = self._faults
        if faults.drop_rate == 0.0 and faults.corrupt_rate == 0.0:
            return data
        out = bytearray()
        for b in data:
            if self._rng.random() < faults.drop_rate:
                self.stats.bytes_dropped += 1
                continue
            if self._rng.random() < faults.corrupt_rate:
                self.stats.bytes_corrupted += 1
                b ^= self._rng.randint(1, 255)
            out.append(b)
        return bytes(out)

    def _receive(self, data: bytes, now: float) -> None:
        for item in self._decoder.feed(data):
            if isinstance(item, ProtocolError):
                self.stats.frames_bad += 1
                continue
            if self._faults.mute:
                continue
            if self._armed:
                self.stats.frame_gaps.append(now - self._last_rx)
            self._last_rx = now
            self._armed = True
            seq = item[2]
            try:
                packet = decode_payload(item)
            except ProtocolError as exc:
                detail = {
                    "version": PROTOCOL_VERSION,
                    "type": item[1],
                    "length": item[1],
                    "value": item[1],
                }.get(exc.reason, 0)
                code = _REASON_TO_CODE.get(exc.reason, ErrorCode.BAD_VALUE)
                self._reply(Packet(seq, ErrorReply(code=code, detail=detail)), now)
                continue
            self.stats.frames_ok += 1
            self._reply(Packet(seq, self._handle(packet.message)), now, request_size=len(item))

    def _handle(self, msg: Message) -> Message:
        if not msg.is_request:
            return ErrorReply(code=ErrorCode.UNKNOWN_TYPE, detail=msg.TYPE)
        if isinstance(msg, Hello):
            return HelloReply(
                protocol_version=PROTOCOL_VERSION,
                firmware_major=FIRMWARE_VERSION[0],
                firmware_minor=FIRMWARE_VERSION[1],
                n_modules=len(self._answering()),
                watchdog_ms=round(self.watchdog * 1000),
            )
        if isinstance(msg, Discover):
            return Modules(addresses=tuple(self.addresses[i] for i in self._answering()))
        if isinstance(msg, Heartbeat):
            return self._state()
        if isinstance(msg, SetTargets):
            if msg.n_modules != self.n_modules:
                return ErrorReply(code=ErrorCode.MODULE_COUNT, detail=self.n_modules)
            if self._stopped or self._booted:
                return ErrorReply(code=ErrorCode.STOPPED, detail=msg.TYPE)
            counts = np.asarray(msg.counts, dtype=float).reshape(self.n_modules, 3)
            target = self._zero + counts * self.params.metres_per_count
            # The module boards clamp to their travel limits, as module.ino does.
            self._target = np.clip(target, self.robot.tendon_lower, self.robot.tendon_upper)
            return self._state()
        if isinstance(msg, Zero):
            for i in range(self.n_modules):
                if msg.mask & (1 << i) and i not in self._faults.dead_modules:
                    self._zero[i] = self._motors.position[i]
                    self._target[i] = self._motors.position[i]
            return Ack(acked=msg.TYPE)
        if isinstance(msg, Led):
            self._led = msg.on
            return Ack(acked=msg.TYPE)
        if isinstance(msg, Stop):
            self._halt()
            return Ack(acked=msg.TYPE)
        if isinstance(msg, ClearBoot):
            self._booted = False
            return Ack(acked=msg.TYPE)
        if isinstance(msg, ResetStop):
            lost = np.flatnonzero(self._module_faults & ModuleFault.NO_RESPONSE)
            if lost.size:
                return ErrorReply(code=ErrorCode.MODULE_FAULT, detail=int(lost[0]))
            self._stopped = self._watchdog_flag = self._fault_flag = False
            self._target = self._motors.position.copy()
            return Ack(acked=msg.TYPE)
        return ErrorReply(code=ErrorCode.UNKNOWN_TYPE, detail=msg.TYPE)

    def _answering(self) -> list[int]:
        return [i for i in range(self.n_modules) if i not in self._faults.dead_modules]

    def _state(self) -> State:
        flags = 0
        if self._stopped:
            flags |= StateFlag.STOPPED
        if self._watchdog_flag:
            flags |= StateFlag.WATCHDOG
        if self._led:
            flags |= StateFlag.LED
        if self._fault_flag:
            flags |= StateFlag.FAULT
        if self._booted:
            flags |= StateFlag.BOOTED
        counts = np.rint((self._motors.position - self._zero) / self.params.metres_per_count)
        modules = tuple(
            ModuleState(
                faults=int(self._module_faults[i]),
                counts=(int(counts[i, 0]), int(counts[i, 1]), int(counts[i, 2])),
            )
            for i in range(self.n_modules)
        )
        return State(flags=int(flags), modules=modules)

    def _halt(self) -> None:
        self._stopped = True
        self._motors = MotorState.at_rest(self._motors.position)
        self._target = self._motors.position.copy()

    def _step(self, dt: float, now: float) -> None:
        self.stats.motor_seconds += dt
        if self._armed and not self._stopped and now - self._last_rx > self.watchdog:
            self._halt()
            self._watchdog_flag = True
            self.stats.watchdog_trips += 1
            self.stats.watchdog_latency = now - self._last_rx
        dead = self._faults.dead_modules
        for i in range(self.n_modules):
            if i in dead:
                self._misses[i] += 1
                if self._misses[i] >= MODULE_MISSES_TO_FAULT:
                    self._module_faults[i] |= ModuleFault.NO_RESPONSE
            else:
                self._misses[i] = 0
                self._module_faults[i] &= ~ModuleFault.NO_RESPONSE
        if np.any(self._module_faults & ModuleFault.NO_RESPONSE) and not self._fault_flag:
            self._fault_flag = True
            self._halt()
        # A board that lost the bus holds its own position (module.ino's local watchdog).
        target = self._target.copy()
        for i in dead:
            if 0 <= i < self.n_modules:
                target[i] = self._motors.position[i]
        self._motors = motor_step(
            self._motors,
            target,
            dt,
            params=self.params,
            lower=self.robot.tendon_lower,
            upper=self.robot.tendon_upper,
        )

    def _reply(self, packet: Packet, now: float, *, request_size: int = 0) -> None:
        if isinstance(packet.message, ErrorReply):
            self.stats.errors_sent += 1
        wire = b"\x00" + encode_frame(encode_payload(packet))
        due = now + self._faults.reply_delay
        if self.baudrate is not None:
            # Request payload + CRC + COBS + 2 delimiters, then the reply, at 10 bits a byte.
            due += (request_size + 5 + len(wire)) * 10.0 / self.baudrate
        self._outbox.append((due, wire))

    def _flush(self, now: float) -> None:
        if self._wire is None:
            self._outbox.clear()
            return
        due = [w for t, w in self._outbox if t <= now]
        if not due:
            return
        self._outbox = [(t, w) for t, w in self._outbox if t > now]
        self._wire.send(self._inject(b"".join(due)))


def main(argv: list[str] | None = None) -> int:
    """``python -m app emulator``: serve an emulated bridge until Ctrl-C."""
    parser = argparse.ArgumentParser(
        prog="python -m app emulator",
        description="Emulated bridge + module boards on a pseudo-terminal or TCP "
        "(docs/protocol.md).",
    )
    parser.add_argument("--robot", help="robot file (JSON); default the paper's robot")
    parser.add_argument("--link", help="also serve at this stable symlink path (pty only)")
    parser.add_argument(
        "--listen",
        metavar="HOST:PORT",
        default=None,
        help="serve over TCP on HOST:PORT instead of a pty (one host at a time; PORT 0 picks "
        "one); prints socket://HOST:PORT for --device serial:socket://HOST:PORT",
    )
    parser.add_argument("--watchdog", type=float, default=0.15, help="heartbeat timeout (s)")
    parser.add_argument("--drop-rate", type=float, default=0.0, help="byte drop probability")
    parser.add_argument("--corrupt-rate", type=float, default=0.0, help="byte corruption prob.")
    parser.add_argument("--reply-delay", type=float, default=0.0, help="extra reply delay (s)")
    parser.add_argument(
        "--dead-module", type=int, action="append", default=[], help="module index that is mute"
    )
    parser.add_argument("--seed", type=int, default=0, help="fault-injection random seed")
    parser.add_argument(
        "--realtime",
        action="store_true",
        help="serve at real-time priority (as a microcontroller would keep time on a loaded host)",
    )
    parser.add_argument(
        "--stats",
        type=Path,
        default=None,
        metavar="FILE",
        help="write the frame gaps and watchdog trips seen (JSON) to FILE every second",
    )
    parser.add_argument(
        "--baud", type=int, default=None, help="emulate the wire time of this UART baud rate"
    )
    args = parser.parse_args(argv)
    if args.robot:
        from app.scenes.robots import load_robot

        robot = load_robot(args.robot)
    else:
        robot = Robot()
    listen = None if args.listen is None else _listen_address(parser, args.listen)
    try:
        bridge = EmulatedBridge(
            robot,
            link_path=args.link,
            listen=listen,
            watchdog=args.watchdog,
            seed=args.seed,
            baudrate=args.baud,
        )
        bridge.set_faults(
            drop_rate=args.drop_rate,
            corrupt_rate=args.corrupt_rate,
            reply_delay=args.reply_delay,
            dead_modules=args.dead_module,
        )
    except ValueError as exc:
        parser.error(str(exc))
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGUSR1, lambda *_: _restart(bridge))
    if args.realtime:  # a microcontroller's timing: a loaded host must not delay the replies
        refused = request_realtime()
        if refused:
            print(f"emulator: {refused}", file=sys.stderr, flush=True)
    try:
        bridge.start()
    except OSError as exc:
        parser.error(f"--listen {args.listen}: {exc.strerror or exc}")
    with bridge:
        # Full collections walked every start-up object, holding the GIL for 27-41 ms (measured
        # under load) while the serving thread waited: freeze them (never walked again).
        gc.freeze()
        print(bridge.port, flush=True)
        print(
            f"emulated bridge: {robot.n_modules} modules at I2C "
            f"{', '.join(hex(a) for a in bridge.addresses)}; "
            f"watchdog {args.watchdog * 1000:.0f} ms; Ctrl-C to stop, "
            f"kill -USR1 {os.getpid()} to restart it",
            flush=True,
        )
        with contextlib.suppress(KeyboardInterrupt):
            while not done.wait(1.0):
                if args.stats is not None:
                    _write_stats(bridge, args.stats)
        if args.stats is not None:
            _write_stats(bridge, args.stats)
    return 0


def _restart(bridge: EmulatedBridge) -> None:
    """``kill -USR1``: reboot the emulated bridge (:meth:`EmulatedBridge.restart`) and say so."""
    bridge.restart()
    print(
        "emulated bridge: restarted (SIGUSR1); counts restart at 0 where the spools are", flush=True
    )


def _listen_address(parser: argparse.ArgumentParser, text: str) -> tuple[str, int]:
    """``HOST:PORT`` of ``--listen`` (exits with an error naming the option if malformed)."""
    host, sep, port = text.rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 <= int(port) <= 65535:
        parser.error(f"--listen: expected HOST:PORT with PORT in 0..65535, got {text!r}")
    return host, int(port)


def _write_stats(bridge: EmulatedBridge, path: Path) -> None:
    """Replace ``path`` with the bridge's gap summary (JSON, seconds)."""
    summary = bridge.gap_summary()
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(summary))
    tmp.replace(path)
