"""The compiled bridge firmware running in simavr, with the emulator's inspection interface.

:func:`build_firmware` runs ``make -C firmware avr simavr`` (avr-gcc against Debian's
arduino-core-avr, and the host harness ``firmware/simavr/bridge_sim.c``). :class:`SimavrBridge`
starts the harness on the bridge ELF: its UART0 is a pty and three module boards answer on its
I2C bus. It offers what the tests use of :class:`app.devices.emulator.EmulatedBridge`:
``port``, ``set_faults``, ``unplug``/``replug``, ``restart``, ``stopped``, ``true_tendons`` and
``stats``.
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import subprocess
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from core.robot import Robot

FIRMWARE_DIR = Path(__file__).resolve().parents[1] / "firmware"
ARDUINO_AVR = Path("/usr/share/arduino/hardware/arduino/avr")
REPLY_TIMEOUT = 10.0
"""Wait for one answer of the harness (s); generous: simavr shares two loaded cores."""


@dataclass(frozen=True)
class FirmwareSize:
    """avr-size of one ELF.

    Attributes:
        flash: Program bytes (.text + .data).
        ram: Static RAM bytes (.data + .bss + .noinit); the stack comes on top.
    """

    flash: int
    ram: int


@dataclass(frozen=True)
class FirmwareBuild:
    """The avr-gcc build and the simavr harness, in one build directory."""

    bridge_elf: Path
    module_elf: Path
    harness: Path
    sizes: dict[str, FirmwareSize]


def missing_toolchain() -> str | None:
    """Why the firmware cannot be built and simulated here, or None if it can."""
    missing = [
        tool
        for tool in ("avr-gcc", "avr-g++", "avr-size", "gcc", "make", "pkg-config")
        if shutil.which(tool) is None
    ]
    if not (ARDUINO_AVR / "cores" / "arduino" / "Arduino.h").exists():
        missing.append("arduino-core-avr")
    if not Path("/usr/include/simavr/sim_avr.h").exists():
        missing.append("libsimavr-dev")
    if not missing:
        return None
    return "cannot build the firmware for the AVR / run it in simavr: missing " + ", ".join(missing)


def build_firmware(build_dir: Path) -> FirmwareBuild:
    """Build both sketches for their MCUs and the simavr harness into ``build_dir``.

    Raises:
        RuntimeError: the build failed (its output is in the message).
    """
    done = subprocess.run(
        ["make", "-C", str(FIRMWARE_DIR), "avr", "simavr", f"BUILD={build_dir}"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    if done.returncode != 0:
        raise RuntimeError(f"firmware build failed:\n{done.stdout[-4000:]}\n{done.stderr[-4000:]}")
    sizes = {}
    for sketch in ("bridge", "module"):
        text = (build_dir / sketch / "size.txt").read_text()
        flash = re.search(r"Program:\s+(\d+) bytes", text)
        ram = re.search(r"Data:\s+(\d+) bytes", text)
        assert flash is not None and ram is not None, text
        sizes[sketch] = FirmwareSize(flash=int(flash.group(1)), ram=int(ram.group(1)))
    return FirmwareBuild(
        bridge_elf=build_dir / "bridge" / "bridge.elf",
        module_elf=build_dir / "module" / "module.elf",
        harness=build_dir / "bridge_sim",
        sizes=sizes,
    )


class BridgeStats(Protocol):
    """What a bridge under test counted (emulator or firmware in simavr)."""

    @property
    def frames_ok(self) -> int: ...
    @property
    def frames_bad(self) -> int: ...
    @property
    def watchdog_trips(self) -> int: ...
    @property
    def watchdog_latency(self) -> float | None: ...
    @property
    def bytes_dropped(self) -> int: ...
    @property
    def bytes_corrupted(self) -> int: ...
    @property
    def motor_seconds(self) -> float: ...


class BridgeUnderTest(Protocol):
    """What the link tests use of a bridge: the Python emulator or the firmware in simavr."""

    @property
    def port(self) -> str: ...
    @property
    def stopped(self) -> bool: ...
    @property
    def stats(self) -> BridgeStats: ...
    def set_faults(self, **changes: object) -> object: ...
    def unplug(self) -> None: ...
    def replug(self) -> None: ...
    def restart(self) -> None: ...
    def true_tendons(self) -> NDArray[np.float64]: ...


def let_the_motors_run(bridge: BridgeUnderTest, seconds: float, *, timeout: float = 60.0) -> None:
    """Return once the bridge's motors have run ``seconds`` of their own clock (simulated time
    in simavr, stepped time in the emulator): the time a target that reached them would have had
    to move them, however far the bridge falls behind on a loaded machine.

    Raises:
        TimeoutError: The bridge's clock did not advance that far within ``timeout`` wall seconds.
    """
    start = bridge.stats.motor_seconds
    deadline = time.monotonic() + timeout
    while bridge.stats.motor_seconds < start + seconds:
        if time.monotonic() > deadline:
            raise TimeoutError(f"the bridge ran less than {seconds} s in {timeout} s")
        time.sleep(0.01)


@dataclass
class SimavrStats:
    """What the harness saw; the fields the tests read of the emulator's stats.

    Attributes:
        frames_ok: Valid frames delivered to the firmware's UART.
        frames_bad: Frames with CRC/COBS/length errors delivered to it.
        watchdog_trips: Rising edges of the firmware's ``watchdog_tripped`` flag.
        watchdog_latency: Last trip: from the last byte the firmware received to every module
            board holding, in simulated time (s); None before a trip.
        bytes_dropped: Bytes removed by fault injection.
        bytes_corrupted: Bytes altered by fault injection.
        speed: Simulated seconds per wall second since start (1.0 at most).
        motor_seconds: Simulated time since the harness started (s): the firmware's and the
            module boards' own clock.
    """

    frames_ok: int = 0
    frames_bad: int = 0
    watchdog_trips: int = 0
    watchdog_latency: float | None = None
    bytes_dropped: int = 0
    bytes_corrupted: int = 0
    speed: float = 0.0
    motor_seconds: float = 0.0


@dataclass(frozen=True)
class _Faults:
    drop_rate: float = 0.0
    corrupt_rate: float = 0.0
    reply_delay: float = 0.0
    dead_modules: frozenset[int] = frozenset()
    mute: bool = False


class SimavrBridge:
    """``bridge_sim`` running the bridge ELF; a context manager.

    Args:
        build: The firmware build.
        robot: Supplies the module count and metres per encoder count.
        link_path: A stable symlink to the current pty (survives unplug/replug).
    """

    def __init__(
        self, build: FirmwareBuild, robot: Robot, *, link_path: str | os.PathLike[str]
    ) -> None:
        self.robot = robot
        self.link_path = Path(link_path)
        self._build = build
        self._lock = threading.Lock()
        self._faults = _Faults()
        self._proc: subprocess.Popen[str] | None = None

    @property
    def port(self) -> str:
        """The path to open (the stable link)."""
        return str(self.link_path)

    def start(self) -> SimavrBridge:
        """Start the harness; returns once its pty exists."""
        self._proc = subprocess.Popen(
            [
                str(self._build.harness),
                str(self._build.bridge_elf),
                "--modules",
                str(self.robot.n_modules),
                "--link",
                str(self.link_path),
            ],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            bufsize=1,
        )
        self._expect("pty ")
        return self

    def close(self) -> None:
        """Stop the harness (it removes its pty and link)."""
        proc = self._proc
        if proc is None:
            return
        self._proc = None
        if proc.stdin is not None:
            try:
                proc.stdin.write("quit\n")
                proc.stdin.close()
            except (BrokenPipeError, OSError):
                pass
        try:
            proc.wait(timeout=REPLY_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()

    def __enter__(self) -> SimavrBridge:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _expect(self, prefix: str, command: str | None = None) -> str:
        proc = self._proc
        if proc is None or proc.stdin is None or proc.stdout is None:
            raise RuntimeError("simavr bridge: not started")
        with self._lock:
            if command is not None:
                proc.stdin.write(command + "\n")
                proc.stdin.flush()
            # A blocking readline on the harness's line-buffered stdout; it answers each
            # command within one simulated millisecond, far inside REPLY_TIMEOUT.
            line = proc.stdout.readline()
        if not line.startswith(prefix):
            raise RuntimeError(f"simavr bridge: expected {prefix!r}, got {line!r}")
        return line

    # -- fault injection -------------------------------------------------------------------

    def set_faults(self, **changes: object) -> None:
        """Change injected faults (the fields of the emulator's ``FaultInjection``)."""
        if "dead_modules" in changes:
            changes["dead_modules"] = frozenset(changes["dead_modules"])  # type: ignore[arg-type]
        self._faults = dataclasses.replace(self._faults, **changes)  # type: ignore[arg-type]
        f = self._faults
        mask = sum(1 << i for i in f.dead_modules)
        self._expect(
            "ok",
            f"faults drop={f.drop_rate} corrupt={f.corrupt_rate} delay={f.reply_delay} "
            f"dead={mask} mute={int(f.mute)}",
        )

    def unplug(self) -> None:
        """Pull the USB cable: the pty disappears (the firmware keeps running)."""
        self._expect("ok", "unplug")

    def replug(self) -> None:
        """Plug it back in: a fresh pty behind the same link."""
        self._expect("pty ", "replug")

    def restart(self) -> None:
        """Power-cycle the bridge and its boards: a new harness on a fresh pty behind the same
        link, the firmware booting from its reset vector, every spool at count 0."""
        self.close()
        self.start()
        if self._faults != _Faults():
            self.set_faults()

    # -- inspection ------------------------------------------------------------------------

    def _status(self) -> dict[str, str]:
        line = self._expect("status ", "status")
        return dict(item.split("=", 1) for item in line.split()[1:])

    @property
    def stopped(self) -> bool:
        """The firmware's ``stopped`` latch is set and every module board holds."""
        status = self._status()
        return status["stopped"] == "1" and all(h == "1" for h in status["holding"].split(","))

    def true_tendons(self) -> NDArray[np.float64]:
        """The spools' true tendon extensions (N, 3) (m), from power-up position 0."""
        counts = np.array([float(c) for c in self._status()["true_counts"].split(",")])
        return counts.reshape(self.robot.n_modules, 3) * self.robot.actuation.metres_per_count

    @property
    def stats(self) -> SimavrStats:
        """A fresh snapshot of what the harness saw."""
        s = self._status()
        latency = float(s["latency"])
        return SimavrStats(
            frames_ok=int(s["frames_ok"]),
            frames_bad=int(s["frames_bad"]),
            watchdog_trips=int(s["trips"]),
            watchdog_latency=latency if latency >= 0 else None,
            bytes_dropped=int(s["dropped"]),
            bytes_corrupted=int(s["corrupted"]),
            speed=float(s["speed"]),
            motor_seconds=float(s["sim_s"]),
        )
