"""The whole hardware path: SerialLinkDevice -> pyserial -> pty -> bridge, where the bridge is
the Python emulator or the compiled bridge firmware running in simavr (``firmware``).

Includes injected faults: dropped/corrupted bytes, slow replies, unplug/replug, a mute module,
link loss (the bridge watchdog must stop the modules within 200 ms), and a bridge that
restarts (the arm must be homed before it moves again).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np
import pytest
import serial
from simavr_bridge import BridgeUnderTest, let_the_motors_run

from app.devices.motion_refused import EStopActive
from app.devices.safety import SafetyLayer
from app.devices.serial_link import LinkError, SerialLinkDevice
from app.protocol import Hello, Packet, SetTargets, encode_packet
from core.control import tendons_to_counts
from core.robot import ModuleSpec, Robot

pytestmark = pytest.mark.processes

ROBOT = Robot()
MPC = ROBOT.actuation.metres_per_count


def wait_until(condition: Callable[[], bool], timeout: float = 5.0) -> bool:
    """Poll ``condition`` until true or ``timeout`` (s) passes."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(0.01)
    return condition()


@pytest.fixture
def device(bridge: BridgeUnderTest) -> Iterator[SerialLinkDevice]:
    dev = SerialLinkDevice(ROBOT, port=bridge.port, reconnect_period=0.05)
    dev.connect()
    yield dev
    dev.close()


def near(a: np.ndarray, b: np.ndarray, counts: float = 1.5) -> bool:
    return bool(np.abs(a - b).max() <= counts * MPC)


def test_handshake_reports_firmware_and_modules(device: SerialLinkDevice) -> None:
    state = device.read_state()
    assert state.connected and not state.estopped
    assert not state.needs_homing, "the first connection adopts the bridge's encoder zero"
    assert device.firmware is not None and device.firmware.protocol_version == 2
    assert device.addresses == (0x10, 0x11, 0x12)
    assert "connected to bridge firmware 1.1" in state.faults[-1]


def test_targets_reach_the_motors_in_encoder_counts(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    target = np.array([[0.01, 0.02, 0.03], [0.0, 0.005, 0.05], [0.07, 0.0, 0.001]])
    device.send_tendon_targets(target)
    assert wait_until(lambda: near(bridge.true_tendons(), target))
    assert wait_until(lambda: near(device.read_state().measured_tendons, target))
    commanded = device.read_state().commanded_tendons
    assert np.array_equal(commanded, tendons_to_counts(ROBOT, target) * MPC)


def test_out_of_bound_targets_are_refused_and_nothing_moves(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    with pytest.raises(ValueError, match="outside"):
        device.send_tendon_targets(np.full((3, 3), 0.5))
    let_the_motors_run(bridge, 0.1)
    assert np.abs(bridge.true_tendons()).max() == 0.0


def test_safety_layer_in_front_clamps_and_estops(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    safety = SafetyLayer(device, ROBOT, upper=np.full((3, 3), 0.04))
    sent = [safety.command(np.full((3, 3), 0.09)) for _ in range(3)]
    for _ in range(40):
        sent.append(safety.command(np.full((3, 3), 0.09)))
        time.sleep(0.02)
    assert max(s.max() for s in sent) <= 0.04 + 1e-12
    assert sent[-1].min() > 0.03, "the rate-limited command should approach the bound"
    safety.estop()
    assert device.read_state().estopped and bridge.stopped
    held = bridge.true_tendons()
    with pytest.raises(EStopActive, match="Reset the e-stop first"):
        safety.command(np.full((3, 3), 0.0))  # refused while stopped: never sent
    let_the_motors_run(bridge, 0.15)
    assert near(bridge.true_tendons(), held)
    safety.reset()
    assert not device.read_state().estopped
    for _ in range(10):  # rate-limited from the measured state
        safety.command(np.full((3, 3), 0.0))
        time.sleep(0.02)
    assert wait_until(lambda: bridge.true_tendons().max() < held.max() - 10 * MPC)


def test_led_and_zero(device: SerialLinkDevice, bridge: BridgeUnderTest) -> None:
    device.set_led(True)
    assert device.read_state().led
    device.send_tendon_targets(np.full((3, 3), 0.01))
    assert wait_until(lambda: near(bridge.true_tendons(), np.full((3, 3), 0.01)))
    device.zero()
    assert near(device.read_state().measured_tendons, np.zeros((3, 3)))


def test_dropped_and_corrupted_bytes_are_survived(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    bridge.set_faults(drop_rate=0.0005, corrupt_rate=0.0005)
    rng = np.random.default_rng(0)
    target = rng.uniform(0.0, 0.05, (3, 3))
    for _ in range(300):  # about one exchange in ten loses or garbles a byte
        device.send_tendon_targets(target)
    bridge.set_faults(drop_rate=0.0, corrupt_rate=0.0)
    stats = device.stats
    # Retried, not given up: most exchanges were answered (fewer requests are sent while a
    # dropped link reconnects, as happens when simavr runs behind on a loaded machine).
    assert stats.retries > 0 and stats.replies > stats.requests // 2
    assert bridge.stats.bytes_dropped > 0 and bridge.stats.bytes_corrupted > 0
    # Rarely three attempts in a row fail: then the link was dropped and re-opened, and if
    # the bridge watchdog stopped the arm meanwhile, that was reported.
    assert wait_until(lambda: device.read_state().connected)
    if device.read_state().estopped:
        assert any("watchdog stopped the arm" in f for f in device.read_state().faults)
        device.reset_stop()
    device.send_tendon_targets(target)
    assert wait_until(lambda: near(bridge.true_tendons(), target))


def test_slow_replies_drop_the_link_and_it_recovers(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    # Slower than usual, within the 30 ms reply timeout with room for the firmware's own
    # exchange (UART at 500 kbaud + three I2C writes: about 5 ms, more when simavr runs behind).
    bridge.set_faults(reply_delay=0.01)
    device.send_tendon_targets(np.full((3, 3), 0.01))
    assert device.read_state().connected
    bridge.set_faults(reply_delay=0.5)
    assert wait_until(lambda: not device.read_state().connected)
    assert any("link lost" in f for f in device.read_state().faults)
    bridge.set_faults(reply_delay=0.0)
    assert wait_until(lambda: device.read_state().connected)
    assert device.stats.link_losses >= 1 and device.stats.reconnects >= 2


def test_unplug_stops_the_arm_within_200_ms_and_replug_reconnects_stopped(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    device.send_tendon_targets(np.full((3, 3), 0.09))
    assert wait_until(lambda: bridge.true_tendons().min() > 0.0)  # on its way
    bridge.unplug()
    assert wait_until(lambda: bridge.stopped)
    assert bridge.stats.watchdog_trips == 1
    latency = bridge.stats.watchdog_latency
    assert latency is not None and latency <= 0.2
    assert wait_until(lambda: not device.read_state().connected)
    held = bridge.true_tendons()
    assert held.max() < 0.09 - 10 * MPC  # stopped on the way, not at the target
    bridge.replug()
    assert wait_until(lambda: device.read_state().connected)
    state = device.read_state()
    assert state.estopped, "a watchdog stop must stay latched across a reconnect"
    assert any("watchdog stopped the arm" in f for f in state.faults)
    device.send_tendon_targets(np.full((3, 3), 0.09))
    let_the_motors_run(bridge, 0.1)
    assert near(bridge.true_tendons(), held)
    device.reset_stop()
    assert not device.read_state().estopped
    device.send_tendon_targets(np.full((3, 3), 0.09))
    assert wait_until(lambda: near(bridge.true_tendons(), np.full((3, 3), 0.09)))


def test_a_restarted_bridge_needs_homing_before_the_arm_moves_again(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    device.send_tendon_targets(np.full((3, 3), 0.01))
    assert wait_until(lambda: near(bridge.true_tendons(), np.full((3, 3), 0.01)))
    bridge.restart()
    assert wait_until(lambda: device.read_state().needs_homing, timeout=20.0)
    assert wait_until(lambda: device.read_state().connected, timeout=20.0)
    assert wait_until(lambda: bridge.stopped), "the host must stop the rebooted bridge"
    state = device.read_state()
    assert state.estopped and "needs_homing" in {r.code for r in state.why}, state.why
    held = bridge.true_tendons()
    device.send_tendon_targets(np.full((3, 3), 0.03))
    assert "command ignored: e-stop is active" in device.read_state().faults
    device.reset_stop()
    state = device.read_state()
    assert state.estopped and state.needs_homing
    assert "cannot reset the e-stop: the bridge restarted; home the arm first" in state.faults
    assert device.home() == ""  # the operator put the arm at its home pose
    state = device.read_state()
    assert state.estopped and not state.needs_homing, "homing does not re-arm"
    assert near(state.measured_tendons, np.zeros((3, 3)))  # this pose is count 0 now
    device.reset_stop()
    assert not device.read_state().estopped, device.read_state().why
    device.send_tendon_targets(np.full((3, 3), 0.02))
    assert wait_until(lambda: near(bridge.true_tendons(), held + 0.02))
    assert wait_until(lambda: near(device.read_state().measured_tendons, np.full((3, 3), 0.02)))


def test_homing_is_refused_while_the_arm_may_move(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    target = np.full((3, 3), 0.01)
    device.send_tendon_targets(target)
    assert wait_until(lambda: near(device.read_state().measured_tendons, target))
    assert "not stopped" in device.home()
    assert wait_until(lambda: near(device.read_state().measured_tendons, target))  # same zero
    assert not device.read_state().estopped


def test_silent_host_trips_the_watchdog_within_200_ms(bridge: BridgeUnderTest) -> None:
    target = tendons_to_counts(ROBOT, np.full((3, 3), 0.09))
    with serial.Serial(bridge.port, timeout=0.2) as port:
        port.write(encode_packet(Packet(1, Hello())))
        port.write(
            encode_packet(Packet(2, SetTargets(counts=tuple(int(c) for c in target.ravel()))))
        )
        assert port.read(20)  # replies arrive
        assert wait_until(lambda: bridge.stopped, timeout=2.0)
    latency = bridge.stats.watchdog_latency
    assert latency is not None and latency <= 0.2
    held = bridge.true_tendons()
    let_the_motors_run(bridge, 0.1)
    assert np.array_equal(bridge.true_tendons(), held)
    assert held.max() < 0.09 / 2


def test_garbage_never_moves_the_arm(bridge: BridgeUnderTest) -> None:
    rng = np.random.default_rng(3)
    with serial.Serial(bridge.port, timeout=0.05) as port:
        for _ in range(50):
            port.write(rng.integers(0, 256, 200, dtype=np.uint8).tobytes())
        let_the_motors_run(bridge, 0.2)
    assert bridge.stats.frames_ok == 0 and bridge.stats.frames_bad > 0
    assert np.abs(bridge.true_tendons()).max() == 0.0


def test_mute_module_stops_the_arm_and_is_reported(
    device: SerialLinkDevice, bridge: BridgeUnderTest
) -> None:
    device.send_tendon_targets(np.full((3, 3), 0.03))
    bridge.set_faults(dead_modules={1})
    mute = "module 1 (I2C 0x11): not responding"
    # The report may follow another stop (a watchdog trip when simavr runs behind).
    assert wait_until(lambda: any(mute in f for f in device.read_state().faults), timeout=20)
    assert device.read_state().estopped
    device.reset_stop()
    assert device.read_state().estopped
    assert "module 1 is faulty" in device.read_state().faults[-1]
    bridge.set_faults(dead_modules=set())
    assert wait_until(lambda: "module 1: fault cleared" in device.read_state().faults)
    device.reset_stop()
    assert not device.read_state().estopped


def test_module_count_mismatch_refuses_to_connect(bridge: BridgeUnderTest) -> None:
    two = Robot(modules=(ModuleSpec(),) * 2)
    dev = SerialLinkDevice(two, port=bridge.port)
    with pytest.raises(LinkError, match="found 3 module boards"):
        dev.connect()
    assert not dev.read_state().connected


def test_missing_port_is_a_clear_error(tmp_path: Path) -> None:
    dev = SerialLinkDevice(ROBOT, port=str(tmp_path / "nothing"))
    with pytest.raises(LinkError, match="cannot open"):
        dev.connect()
