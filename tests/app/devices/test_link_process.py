"""The serial link in its own process, over a real pty to the emulated bridge: no watchdog
trip at start-up, every link loss keeps the arm stopped until an explicit reset, a restarted
bridge until the arm is homed too, the port is exclusive, garbage on the line neither crashes
the link nor clears a stop, a silent or dead server stops the arm, and a stalled or killed link
process is reaped and replaced."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from origami_testing import wait_for
from simavr_bridge import let_the_motors_run

from app.devices.emulator import EmulatedBridge
from app.devices.link_process import LinkProcessDevice, probe_port, start_link_process
from app.devices.motion_refused import EStopActive, ResetRefused
from app.devices.serial_link import LinkError
from app.live import StudioController
from core.robot import Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()
REPO = Path(__file__).resolve().parents[3]


def codes(device: LinkProcessDevice) -> set[str]:
    return {reason.code for reason in device.read_state().why}


@pytest.fixture
def link(tmp_path: Path) -> Path:
    return tmp_path / "ttyEMU0"


@pytest.fixture
def bridge(link: Path) -> Iterator[EmulatedBridge]:
    with EmulatedBridge(ROBOT, link_path=link) as em:
        yield em


@pytest.fixture
def device(bridge: EmulatedBridge) -> Iterator[LinkProcessDevice]:
    dev = LinkProcessDevice(ROBOT, port=bridge.port, reconnect_period=0.05)
    dev.connect()
    yield dev
    dev.close()


def test_repeated_starts_of_the_studio_never_trip_the_watchdog(link: Path) -> None:
    for _ in range(3):
        with EmulatedBridge(ROBOT, link_path=link) as bridge:  # a bridge just powered on
            device = LinkProcessDevice(ROBOT, port=bridge.port)
            controller = StudioController(ROBOT, device)
            controller.start()
            try:
                wait_for(lambda: bridge.stats.frames_ok > 20, what="heartbeats")
                state = device.read_state()
                assert state.connected and not state.estopped, state.why
                assert device.extra_state()["firmware"] == "1.1"
                assert bridge.stats.watchdog_trips == 0
            finally:
                controller.close()  # stops the arm (STOP), then releases the port


def test_a_restarted_bridge_keeps_the_arm_stopped_until_it_is_homed_and_reset(
    link: Path,
) -> None:
    first = EmulatedBridge(ROBOT, link_path=link).start()
    device = LinkProcessDevice(ROBOT, port=str(link), reconnect_period=0.05)
    controller = StudioController(ROBOT, device)
    controller.start()
    second: EmulatedBridge | None = None
    target = controller.tip_target(ROBOT.straight_tendons(extension=0.03))
    try:
        wait_for(lambda: device.read_state().connected, what="the link")
        assert not device.read_state().needs_homing  # the first connection adopts its zero
        controller.set_target(target)
        first.close()  # the bridge is killed
        wait_for(lambda: not device.read_state().connected, what="the link loss")
        assert {"link_lost", "disconnected"} <= codes(device)
        with pytest.raises(EStopActive):
            controller.set_target(target)  # posted while the link is down: refused
        with pytest.raises(ResetRefused, match="is down"):
            controller.reset_estop()
        second = EmulatedBridge(ROBOT, link_path=link).start()  # restarted, remembers nothing
        wait_for(lambda: device.read_state().connected, what="the reconnect")
        state = device.read_state()
        assert state.estopped and state.needs_homing, state.why
        assert {"link_lost", "needs_homing"} <= codes(device)
        assert second.stopped, "the host must tell a fresh bridge to hold"
        with pytest.raises(EStopActive):
            controller.set_target(target)
        with pytest.raises(ResetRefused, match="The bridge restarted"):
            controller.reset_estop()
        assert second.stopped
        controller.home_device()  # the operator put the arm at its home pose
        state = device.read_state()
        assert not state.needs_homing and state.estopped and "needs_homing" not in codes(device)
        controller.reset_estop()
        state = device.read_state()
        assert not state.estopped and state.why == ()
        # A reset moves nothing: the plan holds the measured arm, no target from before.
        planned = np.asarray(controller.state()["planned_tendons"])
        assert np.abs(planned - state.measured_tendons).max() < 1e-9
        controller.set_target(target)
        wait_for(lambda: second.true_tendons().max() > 0.02, timeout=30.0, what="the arm to move")
    finally:
        controller.close()
        first.close()
        if second is not None:
            second.close()


def test_a_stop_before_the_link_connects_holds_the_arm_once_it_does(
    bridge: EmulatedBridge,
) -> None:
    device = LinkProcessDevice(ROBOT, port=bridge.port)
    controller = StudioController(ROBOT, device)
    controller.stop()  # POST /device/stop while the studio is still being built
    controller.start()  # what the studio does once it is up
    try:
        wait_for(lambda: device.read_state().connected, what="the link")
        assert bridge.stopped, "the bridge must be told to hold once it is connected"
        assert device.read_state().estopped and "estop" in codes(device)
        with pytest.raises(EStopActive):
            controller.set_target(controller.tip_target(ROBOT.straight_tendons(extension=0.03)))
    finally:
        controller.close()


def test_a_second_open_of_the_port_is_refused_naming_it(
    device: LinkProcessDevice, bridge: EmulatedBridge
) -> None:
    with pytest.raises(LinkError, match=f"cannot open {bridge.port}: another process"):
        probe_port(bridge.port)
    second = LinkProcessDevice(ROBOT, port=bridge.port)
    with pytest.raises(LinkError, match=f"cannot open {bridge.port}: another process"):
        second.connect()
    assert device.read_state().connected and not device.read_state().estopped


def test_garbage_on_the_line_neither_crashes_the_link_nor_clears_a_stop(
    device: LinkProcessDevice, bridge: EmulatedBridge
) -> None:
    rng = np.random.default_rng(7)
    device.stop()
    held = bridge.true_tendons()
    bridge.set_faults(corrupt_rate=0.05)
    for _ in range(40):
        bridge.send_noise(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())
        bridge.send_noise(b"\x00\x05\x01\x83\x01\x00")  # a truncated frame
        time.sleep(0.02)
    bridge.set_faults(corrupt_rate=0.0)
    wait_for(lambda: device.read_state().connected, what="the link after the noise")
    assert device.read_state().estopped and "estop" in codes(device)
    assert np.array_equal(bridge.true_tendons(), held)
    assert device.extra_state()["link"]["bad_frames"] > 0
    device.reset_stop()
    assert not device.read_state().estopped, device.read_state().why
    device.send_tendon_targets(np.full((3, 3), 0.01))
    wait_for(lambda: bridge.true_tendons().min() > 0.005, what="the arm to move again")


def test_at_the_documented_noise_rate_the_link_holds_and_the_estop_resets(
    device: LinkProcessDevice, bridge: EmulatedBridge
) -> None:
    bridge.set_faults(drop_rate=0.001, corrupt_rate=0.001)
    device.stop()
    for _ in range(5):  # a RESET_STOP whose reply is lost is simply asked again
        device.reset_stop()
        if not device.read_state().estopped:
            break
    assert not device.read_state().estopped, device.read_state().why
    rng = np.random.default_rng(1)
    for _ in range(100):
        device.send_tendon_targets(rng.uniform(0.0, 0.05, (3, 3)))
        time.sleep(0.03)
    bridge.set_faults(drop_rate=0.0, corrupt_rate=0.0)
    state = device.read_state()
    assert state.connected and not state.estopped, state.why
    assert bridge.stats.bytes_dropped + bridge.stats.bytes_corrupted > 0


def test_a_silent_server_stops_the_arm_and_the_stop_stays_until_reset(
    bridge: EmulatedBridge,
) -> None:
    process, server_end = start_link_process(
        robot=ROBOT, port=bridge.port, options={"reconnect_period": 0.05}, server_silence=0.5
    )
    try:
        assert server_end.poll(60) and server_end.recv() == ("ok", None)
        server_end.send(("targets", (np.full((3, 3), 0.05),)))
        assert server_end.recv()[0] == ""
        wait_for(lambda: bridge.stopped, what="the stop after the server went silent")
        server_end.send(("state", ()))
        _, _, state, _ = server_end.recv()
        assert state.estopped and "server_silent" in {r.code for r in state.why}
        let_the_motors_run(bridge, 0.3)
        server_end.send(("state", ()))
        _, _, state, _ = server_end.recv()
        assert state.estopped and bridge.stopped, "the stop stays until it is reset"
        server_end.send(("reset", ()))
        server_end.recv()
        server_end.send(("state", ()))
        _, _, state, _ = server_end.recv()
        assert not state.estopped, state.why
    finally:
        server_end.close()  # the link process sees EOF and exits
        process.wait(timeout=10)


def test_a_killed_server_takes_its_link_process_with_it_and_the_arm_stops(
    bridge: EmulatedBridge,
) -> None:
    script = (
        "import sys, time\n"
        "from app.devices.link_process import LinkProcessDevice\n"
        "from core.robot import Robot\n"
        "d = LinkProcessDevice(Robot(), port=sys.argv[1])\n"
        "d.connect()\n"
        "print(d.pid, flush=True)\n"
        "time.sleep(600)\n"
    )
    server = subprocess.Popen(
        [sys.executable, "-c", script, bridge.port], cwd=REPO, stdout=subprocess.PIPE, text=True
    )
    try:
        assert server.stdout is not None
        link_pid = int(server.stdout.readline())
        wait_for(lambda: bridge.stats.frames_ok > 10, what="heartbeats")
        assert not bridge.stopped
        server.send_signal(signal.SIGKILL)
        server.wait(timeout=10)
        # Stopped either way: by the link's STOP when it sees the server's end of the pipe
        # close, or by the bridge watchdog when the parent-death signal kills it first.
        wait_for(lambda: bridge.stopped, what="the stop")
        wait_for(lambda: not Path(f"/proc/{link_pid}").exists(), what="the link process to die")
        probe_port(bridge.port)  # released
    finally:
        if server.poll() is None:
            server.kill()


@pytest.mark.parametrize("sig", [signal.SIGSTOP, signal.SIGKILL], ids=["stopped", "killed"])
def test_a_stalled_or_killed_link_process_is_reaped_and_replaced_and_the_stop_holds(
    device: LinkProcessDevice, bridge: EmulatedBridge, sig: signal.Signals
) -> None:
    old = device.pid
    assert old is not None and device.read_state().connected
    os.kill(old, sig)
    # The bridge stops the arm itself: its heartbeats stopped with the process.
    wait_for(lambda: bridge.stopped, what="the bridge watchdog to stop the arm")
    wait_for(lambda: "link_lost" in codes(device), what="the host to show the link loss")
    assert device.read_state().estopped
    wait_for(lambda: device.pid not in (None, old), what="a new link process")
    wait_for(lambda: not Path(f"/proc/{old}").exists(), what="the old process reaped")
    with pytest.raises(LinkError, match="another process"):
        probe_port(bridge.port)  # the new one holds the port
    wait_for(lambda: device.read_state().connected, what="the new link process to connect")
    state = device.read_state()
    assert state.estopped and "link_lost" in codes(device), state.why
    assert bridge.stopped
    extras = device.extra_state()
    assert extras["link_pid"] == device.pid and extras["link"]["process_restarts"] == 1
    assert any(f"link process {old}" in fault for fault in state.faults)
    device.reset_stop()
    assert not device.read_state().estopped, device.read_state().why
    device.send_tendon_targets(np.full((3, 3), 0.01))
    wait_for(lambda: bridge.true_tendons().min() > 0.005, what="the arm to move again")


def test_a_link_process_replaced_while_the_bridge_is_unplugged_connects_when_it_returns(
    device: LinkProcessDevice, bridge: EmulatedBridge
) -> None:
    bridge.unplug()
    wait_for(lambda: not device.read_state().connected, what="the link loss")
    old = device.pid
    assert old is not None
    os.kill(old, signal.SIGKILL)
    wait_for(lambda: device.pid not in (None, old), what="a new link process")
    assert {"link_lost", "disconnected"} <= codes(device)
    device.reset_stop()  # refused while the port is missing
    assert "disconnected" in codes(device)
    bridge.replug()
    wait_for(lambda: device.read_state().connected, what="the new link process to connect")
    assert "link_lost" in codes(device) and bridge.stopped
    device.reset_stop()
    assert not device.read_state().estopped, device.read_state().why
