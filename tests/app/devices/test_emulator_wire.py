"""The emulator's TCP wire, with a real ``python -m app emulator --listen`` process and the
server's link process opening it as a pyserial URL: the handshake, targets reaching the
emulated motors, one host at a time (the next one gets the wire when the first leaves), and a
killed emulator leaving the arm stopped (latched) until an explicit reset, also after it comes
back, and then until the arm is homed; bad ``--listen`` addresses are errors naming the
option."""

from __future__ import annotations

import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from origami_testing import wait_for

from app.devices.emulator import EmulatedBridge
from app.devices.link_process import LinkProcessDevice, probe_port
from app.devices.motion_refused import EStopActive, ResetRefused
from app.devices.serial_link import LinkError, SerialLinkDevice
from app.live import StudioController
from core.robot import Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()
REPO = Path(__file__).resolve().parents[3]
TOLERANCE = 3 * ROBOT.actuation.metres_per_count
"""Whole encoder counts: a reached target is within a few counts (m)."""


def start_emulator(listen: str) -> tuple[subprocess.Popen[str], str]:
    """``python -m app emulator --listen LISTEN``; returns the process and the URL it prints."""
    process = subprocess.Popen(
        [sys.executable, "-m", "app", "emulator", "--listen", listen],
        cwd=REPO,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert process.stdout is not None
    url = process.stdout.readline().strip()
    assert url, process.stderr.read() if process.stderr else ""
    return process, url


def stop_process(process: subprocess.Popen[str]) -> None:
    if process.poll() is None:
        process.kill()
    process.wait(timeout=10)
    for stream in (process.stdout, process.stderr):
        if stream is not None:
            stream.close()


def codes(device: LinkProcessDevice) -> set[str]:
    return {reason.code for reason in device.read_state().why}


@pytest.fixture
def emulator() -> Iterator[tuple[subprocess.Popen[str], str]]:
    process, url = start_emulator("127.0.0.1:0")
    yield process, url
    stop_process(process)


@pytest.fixture
def device(emulator: tuple[subprocess.Popen[str], str]) -> Iterator[LinkProcessDevice]:
    _, url = emulator
    probe_port(url)
    dev = LinkProcessDevice(ROBOT, port=url, reconnect_period=0.05)
    dev.connect()
    yield dev
    dev.close()


def test_the_emulator_prints_a_socket_url_and_the_link_handshakes_over_it(
    emulator: tuple[subprocess.Popen[str], str], device: LinkProcessDevice
) -> None:
    _, url = emulator
    assert url.startswith("socket://127.0.0.1:")
    state = device.read_state()
    assert state.connected and not state.estopped, state.why
    extra = device.extra_state()
    assert extra["firmware"] == "1.1" and extra["watchdog_ms"] == 150
    assert extra["modules"] == ["0x10", "0x11", "0x12"]


def test_a_target_reaches_the_emulated_motors(device: LinkProcessDevice) -> None:
    target = ROBOT.straight_tendons(extension=0.03)
    device.send_tendon_targets(target)
    wait_for(
        lambda: np.abs(device.read_state().measured_tendons - target).max() < TOLERANCE,
        what="the encoders to report the target",
    )
    assert not device.read_state().estopped


def test_a_second_host_is_refused_naming_the_port(
    emulator: tuple[subprocess.Popen[str], str], device: LinkProcessDevice
) -> None:
    _, url = emulator
    with pytest.raises(LinkError, match=f"cannot open {url}: .*another process has it open"):
        probe_port(url)
    second = LinkProcessDevice(ROBOT, port=url)
    with pytest.raises(LinkError, match=f"cannot open {url}: .*another process has it open"):
        second.connect()
    state = device.read_state()
    assert state.connected and not state.estopped, state.why


def test_a_killed_emulator_latches_the_stop_through_its_restart_until_homed_and_reset(
    emulator: tuple[subprocess.Popen[str], str], device: LinkProcessDevice
) -> None:
    process, url = emulator
    controller = StudioController(ROBOT, device)
    controller.start()
    restarted: subprocess.Popen[str] | None = None
    try:
        wait_for(lambda: not device.read_state().estopped, what="the arm ready")
        stop_process(process)  # the bridge's power is cut
        wait_for(lambda: "link_lost" in codes(device), what="the link loss")
        state = device.read_state()
        assert state.estopped and not state.connected
        with pytest.raises(EStopActive):  # a target while the link is down is refused
            controller.set_target(controller.tip_target(ROBOT.straight_tendons(extension=0.04)))
        restarted, again = start_emulator(url.removeprefix("socket://"))
        assert again == url
        wait_for(lambda: device.read_state().connected, what="the reconnect", timeout=30)
        state = device.read_state()
        assert state.estopped and {"link_lost", "needs_homing"} <= codes(device), state.why
        measured = state.measured_tendons
        assert np.abs(measured - ROBOT.straight_tendons()).max() < TOLERANCE  # nothing driven
        with pytest.raises(ResetRefused, match="The bridge restarted"):
            controller.reset_estop()
        controller.home_device()
        assert not device.read_state().needs_homing
        controller.reset_estop()
        wait_for(lambda: not device.read_state().estopped, what="the reset")
        controller.set_target(controller.tip_target(ROBOT.straight_tendons(extension=0.02)))
        wait_for(
            lambda: device.read_state().measured_tendons.min() > 0.01,
            what="the arm to move after the reset",
        )
    finally:
        controller.close()
        if restarted is not None:
            stop_process(restarted)


def test_a_malformed_listen_address_is_an_error_naming_the_option() -> None:
    run = subprocess.run(
        [sys.executable, "-m", "app", "emulator", "--listen", "127.0.0.1"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert run.returncode == 2
    assert "--listen: expected HOST:PORT" in run.stderr


def test_a_port_in_use_is_an_error_naming_the_option() -> None:
    with socket.create_server(("127.0.0.1", 0)) as taken:
        address = f"127.0.0.1:{taken.getsockname()[1]}"
        run = subprocess.run(
            [sys.executable, "-m", "app", "emulator", "--listen", address],
            cwd=REPO,
            capture_output=True,
            text=True,
            timeout=60,
        )
    assert run.returncode == 2
    assert f"--listen {address}: Address already in use" in run.stderr


def test_when_the_host_leaves_the_next_one_gets_the_wire_and_sees_the_watchdog_stop() -> None:
    with EmulatedBridge(ROBOT, listen=("127.0.0.1", 0)) as bridge:
        first = SerialLinkDevice(ROBOT, port=bridge.port)
        first.connect()
        first.close()  # a server stopped: its STOP reached the bridge, then the wire closed
        wait_for(lambda: bridge.stopped, what="the bridge to stop")
        second = SerialLinkDevice(ROBOT, port=bridge.port)
        second.connect()
        try:
            state = second.read_state()
            assert state.connected and state.estopped
            second.reset_stop()
            assert not second.read_state().estopped, second.read_state().why
        finally:
            second.close()
