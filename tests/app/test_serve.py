"""``python -m app serve``: device selection and refusing unsafe binds."""

from __future__ import annotations

import socket
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from app.devices.emulator import EmulatedBridge
from app.devices.serial_link import SerialLinkDevice
from app.serve import main, make_device, port_free
from core.robot import Robot


@pytest.fixture
def bridge(tmp_path: Path) -> Iterator[EmulatedBridge]:
    with EmulatedBridge(Robot(), link_path=tmp_path / "ttyEMU0") as emulated:
        yield emulated


def test_serial_device_connects_through_the_emulated_bridge(bridge: EmulatedBridge) -> None:
    device = make_device(f"serial:{bridge.port}", Robot())
    try:
        assert isinstance(device, SerialLinkDevice)
        state = device.read_state()
        assert state.connected
        np.testing.assert_allclose(state.measured_tendons, 0.0, atol=1e-3)
    finally:
        device.close()


@pytest.mark.parametrize(
    ("spec", "message"),
    [("serial:/dev/does-not-exist", "serial:/dev/does-not-exist"), ("usb", "expected 'sim'")],
)
def test_bad_devices_are_refused_with_a_clear_message(spec: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make_device(spec, Robot())


def test_binding_beyond_localhost_needs_a_token(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--host", "0.0.0.0"]) == 2
    assert "refusing to bind 0.0.0.0" in capsys.readouterr().err


def test_cli_reports_a_bad_robot_file(tmp_path: Path) -> None:
    bad = tmp_path / "robot.json"
    bad.write_text('{"modules": []}')
    done = subprocess.run(
        [sys.executable, "-m", "app", "serve", "--robot", str(bad)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2
    assert "robot.modules" in done.stderr


def test_unknown_scene_is_refused_before_anything_starts(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["--scene", "wall_three_holes", "--db", "/dev/null/never"]) == 2
    err = capsys.readouterr().err
    assert "wall_three_holes" in err and "wall_two_holes" in err


def test_a_port_left_in_time_wait_by_a_stopped_server_counts_as_free(free_port: Any) -> None:
    port = free_port()
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", port))
    server.listen()
    assert not port_free("127.0.0.1", port)  # a live listener is in use
    client = socket.create_connection(("127.0.0.1", port))
    accepted, _ = server.accept()
    accepted.close()  # the server side closes first: its socket waits in TIME-WAIT
    client.close()
    server.close()
    with socket.socket() as plain, pytest.raises(OSError):
        plain.bind(("127.0.0.1", port))  # what the old check did: "port ... is in use"
    assert port_free("127.0.0.1", port)
