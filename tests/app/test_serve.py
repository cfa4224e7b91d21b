"""``python -m app serve``: device selection and refusing unsafe binds."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from origami_testing import fill_filesystem
from simavr_bridge import BridgeUnderTest

from app.devices.link_process import LinkProcessDevice
from app.jobs.db_lock import DatabaseLock
from app.serve import main, make_device, port_free
from core.robot import Robot

pytestmark = pytest.mark.processes


def test_serial_device_connects_through_the_bridge_only_when_started(
    bridge: BridgeUnderTest,
) -> None:
    device = make_device(f"serial:{bridge.port}", Robot())
    try:
        assert isinstance(device, LinkProcessDevice)
        assert device.pid is None  # no link process, so nothing opened the port yet
        assert bridge.stats.frames_ok == 0  # not armed before the server is ready
        device.connect()
        state = device.read_state()
        assert state.connected and not state.estopped
        np.testing.assert_allclose(state.measured_tendons, 0.0, atol=1e-3)
        with pytest.raises(ValueError, match="another process has it open"):
            make_device(f"serial:{bridge.port}", Robot())  # a second server on the port
    finally:
        device.close()
    assert bridge.stats.watchdog_trips == 0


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


def _serve_args(db: Path) -> list[str]:
    """Options for a server on ports of its choosing with the job database ``db``."""
    return ["--port", "0", "--db", str(db)]


def test_a_busy_studio_port_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        args = ["--viser-port", str(port), "--api-port", "0"]
        assert main([*args, "--db", str(tmp_path / "jobs.db")]) == 2
    assert f"--viser-port {port} on 127.0.0.1 is in use" in capsys.readouterr().err


@pytest.mark.parametrize(
    "problem", ["not a database", "not a directory", "in use", "in use through a symlink", "full"]
)
def test_an_unusable_database_is_one_clear_line(
    tmp_path: Path,
    small_filesystem: Callable[[int], Path],
    capsys: pytest.CaptureFixture[str],
    problem: str,
) -> None:
    db = tmp_path / "jobs.db"
    lock = DatabaseLock(db)
    if problem == "full":
        db = small_filesystem(256) / "jobs.db"
        fill_filesystem(db.parent)
    elif problem == "in use through a symlink":
        lock.acquire()
        db = tmp_path / "link.db"
        db.symlink_to(tmp_path / "jobs.db")
    elif problem == "not a database":
        db.write_bytes(b"this is not SQLite" * 100)
    elif problem == "not a directory":
        (tmp_path / "file").write_text("")
        db = tmp_path / "file" / "jobs.db"
    else:
        lock.acquire()
    try:
        assert main(_serve_args(db)) == 2
    finally:
        lock.release()
    err = capsys.readouterr().err.strip()
    assert err.startswith("error: --db: ") and "\n" not in err and "Traceback" not in err
    assert str(db) in err
    if problem.startswith("in use"):
        assert "in use by another server" in err
    if problem == "full":
        assert err.endswith("database or disk is full")
        assert sorted(p.name for p in db.parent.iterdir()) == ["ballast"]  # no empty database


def _has_loaded(pid: int, library: str) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return False


@pytest.mark.parametrize(
    "phase",
    ["importing", "building the studio", "serving"],
)
def test_ctrl_c_stops_the_server_with_130_and_no_traceback(tmp_path: Path, phase: str) -> None:
    server = subprocess.Popen(
        [sys.executable, "-m", "app", "serve", *_serve_args(tmp_path / "jobs.db")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # a terminal's Ctrl-C: SIGINT to the whole process group
    )
    try:
        assert server.stdout is not None
        if phase == "importing":  # pydantic's Rust core loads early in the imports
            deadline = time.monotonic() + 60.0
            while not _has_loaded(server.pid, "pydantic_core") and time.monotonic() < deadline:
                time.sleep(0.002)
        else:
            printed = "REST API:" if phase == "building the studio" else "Origami Studio:"
            while not (line := server.stdout.readline()).startswith(printed):
                assert line, "the server stopped before it printed " + printed
        os.killpg(server.pid, signal.SIGINT)
        _, err = server.communicate(timeout=60)
    finally:
        server.kill()
    assert "Traceback" not in err, err
    assert "KeyboardInterrupt" not in err and "leaked" not in err, err
    assert server.returncode == 130, err
    assert err.strip().splitlines()[-1] == "interrupted", err


def test_a_port_left_in_time_wait_by_a_stopped_server_counts_as_free() -> None:
    server = socket.socket()
    server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    assert not port_free("127.0.0.1", port)  # a live listener is in use
    client = socket.create_connection(("127.0.0.1", port))
    accepted, _ = server.accept()
    accepted.close()  # the server side closes first: its socket waits in TIME-WAIT
    client.close()
    server.close()
    with socket.socket() as plain, pytest.raises(OSError):
        plain.bind(("127.0.0.1", port))  # what the old check did: "port ... is in use"
    assert port_free("127.0.0.1", port)
