"""``python -m app emulator`` prints the pty it serves and speaks the protocol there; a
restart (``kill -USR1``) reboots the emulated bridge, its counts restarting where the spools
are."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from origami_testing import wait_for

from app.devices.emulator import EmulatedBridge, FaultInjection
from app.devices.serial_link import SerialLinkDevice
from core.robot import Robot

pytestmark = pytest.mark.processes


def test_cli_prints_its_pty_and_serves_the_protocol() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "emulator", "--watchdog", "0.15"],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        assert port.startswith("/dev/")
        assert "emulated bridge: 3 modules" in proc.stdout.readline()
        device = SerialLinkDevice(Robot(), port=port)
        device.connect()
        try:
            target = np.full((3, 3), 0.004)
            device.send_tendon_targets(target)
            end = time.monotonic() + 5
            while time.monotonic() < end:
                measured = device.read_state().measured_tendons
                if np.abs(measured - target).max() < 1e-4:
                    break
                time.sleep(0.02)
            assert np.abs(device.read_state().measured_tendons - target).max() < 1e-4
        finally:
            device.close()
    finally:
        proc.terminate()
        assert proc.wait(timeout=5) == 0


def test_cli_refuses_bad_options() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "app", "emulator", "--drop-rate", "2"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2 and "drop_rate" in done.stderr


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError, match="watchdog"):
        EmulatedBridge(Robot(), watchdog=0.0)
    with pytest.raises(ValueError, match="reply_delay"):
        FaultInjection(reply_delay=-1.0)


def test_a_restart_keeps_the_spools_where_they_are_and_counts_from_there(tmp_path: Path) -> None:
    robot = Robot()
    with EmulatedBridge(robot, link_path=tmp_path / "ttyEMU0") as bridge:
        device = SerialLinkDevice(robot, port=bridge.port, reconnect_period=0.05)
        device.connect()
        try:
            target = np.full((3, 3), 0.02)
            device.send_tendon_targets(target)
            wait_for(lambda: np.abs(bridge.true_tendons() - target).max() < 1e-4, what="arrival")
            bridge.restart()
            wait_for(lambda: device.read_state().needs_homing, what="the restart to be seen")
            # The arm did not move, but its encoders count from where it stands now.
            assert np.abs(bridge.true_tendons() - target).max() < 1e-4
            wait_for(
                lambda: np.abs(device.read_state().measured_tendons).max() < 1e-4,
                what="the counts to restart at 0",
            )
            wait_for(lambda: bridge.stopped, what="the host to stop the rebooted bridge")
        finally:
            device.close()


def test_kill_usr1_restarts_the_cli_emulator() -> None:
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "emulator"], stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None
        port = proc.stdout.readline().strip()
        assert f"kill -USR1 {proc.pid}" in proc.stdout.readline()
        device = SerialLinkDevice(Robot(), port=port)
        device.connect()
        try:
            assert not device.read_state().needs_homing
            os.kill(proc.pid, signal.SIGUSR1)
            assert "restarted" in proc.stdout.readline()
            wait_for(lambda: device.read_state().needs_homing, what="the restart to be seen")
            assert device.read_state().estopped
        finally:
            device.close()
    finally:
        proc.terminate()
        assert proc.wait(timeout=5) == 0
