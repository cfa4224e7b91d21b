"""``python -m app emulator`` prints the pty it serves and speaks the protocol there."""

from __future__ import annotations

import subprocess
import sys
import time

import numpy as np
import pytest

from app.devices.emulator import EmulatedBridge, FaultInjection
from app.devices.serial_link import SerialLinkDevice
from core.robot import Robot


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
