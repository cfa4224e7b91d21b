"""A short run of benchmarks/serial_soak.py: the studio, its REST API and the emulated bridge
(own process, on its TCP wire: a loaded machine delivers pty lines up to 230 ms late, which would
measure the emulator's wire, not the link; the device tests run the link over a real pty) under
load; the bridge's watchdog must never stop the arm. The gaps it prints are for reading, not
asserted (timing)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.processes

REPO = Path(__file__).resolve().parents[2]


def test_half_a_minute_of_load_never_trips_the_bridge_watchdog() -> None:
    command = [sys.executable, "benchmarks/serial_soak.py", "--seconds", "30"]
    command += ["--clients", "3", "--tabs", "1", "--transport", "socket"]
    command += ["--warm-kernels", "--json"]
    run = subprocess.run(
        command,
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=240,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    print(run.stdout)
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["startup"]["watchdog_trips"] == 0
    assert result["total"]["watchdog_trips"] == 0, result["total"]
    assert result["total"]["frames_ok"] > 300  # the link really ran (25 heartbeats a second)
    device = result["device"]
    assert device["connected"] and not device["estopped"], device["why"]
    assert any(k.startswith("target 200") for k in result["requests"])
    assert result["transport"] == "socket"
    assert result["requests"].get("tab messages", 0) > 0  # the studio tab really streamed
