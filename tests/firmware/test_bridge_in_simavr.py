"""The bridge and module firmware built for their MCUs; the bridge ELF running in simavr answers
the shared protocol vectors exactly as the Python emulator does, and the studio drives the arm
through it. (The link's fault-injection tests run against it in
tests/app/devices/test_serial_link.py.)"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
import serial
from origami_testing import RunningStudio, wait_for
from simavr_bridge import FIRMWARE_DIR, BridgeUnderTest, FirmwareBuild, SimavrBridge

from app.devices.emulator import EmulatedBridge
from app.devices.motion_refused import EStopActive
from app.devices.serial_link import SerialLinkDevice
from app.protocol import Heartbeat, Packet, encode_packet
from app.protocol.errors import ProtocolError
from app.protocol.messages import State
from app.protocol.stream import PacketReader
from app.protocol.vectors import VECTOR_FILE
from core import Target
from core.robot import Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()
SYNC_SEQ = 0xA5
"""Sequence number of the HEARTBEAT sent after each vector: its reply ends that vector's."""

# Arduino's upload limits (boards.txt: bootloader excluded) and static RAM minus stack room.
BOARDS = {
    "bridge": {"flash": 253_952, "ram": 8192 - 2048},  # Mega 2560
    "module": {"flash": 28_672, "ram": 2560 - 512},  # ATmega32U4 (Leonardo caterina)
}


def test_both_sketches_build_for_their_mcu_and_fit(firmware_build: FirmwareBuild) -> None:
    for sketch, limit in BOARDS.items():
        size = firmware_build.sizes[sketch]
        print(f"{sketch}: flash {size.flash} B, static RAM {size.ram} B")
        assert 0 < size.flash <= limit["flash"], sketch
        assert 0 < size.ram <= limit["ram"], f"{sketch}: too little RAM left for the stack"
    assert firmware_build.bridge_elf.read_bytes()[:4] == b"\x7fELF"
    assert firmware_build.module_elf.read_bytes()[:4] == b"\x7fELF"


def test_a_warning_in_a_sketch_fails_the_avr_build(
    firmware_build: FirmwareBuild, tmp_path: Path
) -> None:
    """-Wall -Wextra -Werror hold for the sketches as built for the MCU (compiled first)."""
    copy = tmp_path / "firmware"
    shutil.copytree(FIRMWARE_DIR, copy, ignore=shutil.ignore_patterns("build", "src"))
    sketch = copy / "bridge" / "bridge.ino"
    sketch.write_text(sketch.read_text() + "\nstatic int never_used_counter;\n")
    done = subprocess.run(
        ["make", "-C", str(copy), "avr-bridge", f"BUILD={tmp_path / 'build'}"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode != 0
    assert "never_used_counter" in done.stderr and "-Werror=unused-variable" in done.stderr
    assert not (tmp_path / "build" / "bridge" / "bridge.elf").exists()


def _normalised(packet: Packet) -> str:
    """A reply without the measured counts (the motors move at their own pace)."""
    message = packet.message
    if isinstance(message, State):
        faults = [m.faults for m in message.modules]
        return f"seq={packet.seq} STATE flags={message.flags} faults={faults}"
    return f"seq={packet.seq} {message!r}"


def _replies_to_every_vector(port: str) -> dict[str, list[str]]:
    """Each vector's wire bytes, then a HEARTBEAT; the replies that came before its reply."""
    frames = json.loads(VECTOR_FILE.read_text())["frames"]
    assert all(f" seq={SYNC_SEQ} " not in f["expect"] for f in frames)
    sync = b"\x00" + encode_packet(Packet(SYNC_SEQ, Heartbeat()))
    replies: dict[str, list[str]] = {}
    with serial.Serial(port, timeout=0.05) as link:
        reader = PacketReader()
        for case in frames:
            link.write(bytes.fromhex(case["wire"]) + sync)
            got: list[str] = []
            deadline = time.monotonic() + 10.0  # simavr may run behind on a loaded machine
            done = False
            while not done and time.monotonic() < deadline:
                for item in reader.feed(link.read(256)):
                    assert not isinstance(item, ProtocolError), f"{case['name']}: {item}"
                    if item.seq == SYNC_SEQ and isinstance(item.message, State):
                        done = True
                    else:
                        got.append(_normalised(item))
            assert done, f"{case['name']}: no reply to the HEARTBEAT after it"
            replies[case["name"]] = got
    return replies


def test_firmware_answers_every_vector_as_the_emulator_does(
    firmware_bridge: SimavrBridge, tmp_path: Path
) -> None:
    with EmulatedBridge(ROBOT, link_path=tmp_path / "ttyEMU0") as emulator:
        expected = _replies_to_every_vector(emulator.port)
    got = _replies_to_every_vector(firmware_bridge.port)
    assert got == expected
    # The vectors exercise every reply: not a comparison of two silent bridges.
    text = " ".join(r for replies in got.values() for r in replies)
    for reply in ("HelloReply", "Modules(", "STATE", "Ack(", "ErrorReply("):
        assert reply in text
    assert got["bad_crc"] == [] and got["hello"] != []
    assert firmware_bridge.stats.watchdog_trips == 0


TARGET = Target(position=np.array([0.02, 0.0, 0.33]), axis=np.array([0.0, 0.0, 1.0]))


def test_studio_drives_the_arm_and_estops_it_over_the_link(
    bridge: BridgeUnderTest, running_studio: RunningStudio
) -> None:
    device = SerialLinkDevice(ROBOT, port=bridge.port)  # connected by the controller's start
    with running_studio(device=device, start=True) as studio:
        controller = studio.controller
        controller.set_target(TARGET)

        def arrived() -> bool:
            planned = np.asarray(controller.state()["planned_tendons"])
            moved = bridge.true_tendons()
            return moved.max() > 0.005 and bool(np.abs(moved - planned).max() < 3 * 2e-5)

        wait_for(arrived, timeout=30.0, what="the spools to reach the IK solution")
        controller.stop()
        wait_for(lambda: bridge.stopped, timeout=10.0, what="the bridge to hold the modules")
        with pytest.raises(EStopActive):
            controller.set_target(Target(position=np.array([0.0, 0.02, 0.32])))
        controller.reset_estop()
        wait_for(lambda: not bridge.stopped, timeout=10.0, what="the reset to reach the bridge")
        assert not controller.state()["device"]["estopped"]
