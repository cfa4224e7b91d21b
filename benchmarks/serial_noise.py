"""How much line noise the serial link holds: the link process against ``python -m app
emulator --drop-rate R --corrupt-rate R`` (own process), streaming targets at 30 Hz.

For each noise rate (per byte, both directions, dropped and corrupted each): link losses,
watchdog trips, requests left unanswered after every retry, and whether an e-stop could be
reset (attempts needed). docs/protocol.md uses 0.001 as its example.

    .venv/bin/python benchmarks/serial_noise.py [--seconds 30] [--rates 0.001 0.003 0.01]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.devices.link_process import LinkProcessDevice
from app.devices.serial_link import LinkError
from core import Robot


def hold(robot: Robot, *, rate: float, seconds: float) -> str:
    """One noise rate; returns the report line."""
    stats = Path(tempfile.mkdtemp(prefix="serial-noise-")) / "emulator.json"
    command = [sys.executable, "-m", "app", "emulator", "--realtime", "--stats", str(stats)]
    command += ["--drop-rate", str(rate), "--corrupt-rate", str(rate)]
    emulator = subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert emulator.stdout is not None
        device = LinkProcessDevice(robot, port=emulator.stdout.readline().strip())
        try:
            device.connect()
        except LinkError as exc:
            return f"noise {rate:g}/byte: cannot connect ({exc})"
        device.stop()
        attempts = 0
        while device.read_state().estopped and attempts < 20:
            attempts += 1
            device.reset_stop()
        reset = (
            f"reset after {attempts} attempt(s)"
            if not device.read_state().estopped
            else ("reset FAILED after 20 attempts")
        )
        rng = np.random.default_rng(0)
        stopped_at: float | None = None
        start = time.monotonic()
        while time.monotonic() - start < seconds:
            device.send_tendon_targets(rng.uniform(0.0, 0.05, (robot.n_modules, 3)))
            if stopped_at is None and device.read_state().estopped:
                stopped_at = time.monotonic() - start
            time.sleep(1 / 30)
        link = device.extra_state()["link"]
        why = [r.code for r in device.read_state().why]
        device.close()
        time.sleep(1.2)
        seen = json.loads(stats.read_text())
        first_stop = "never stopped" if stopped_at is None else f"first stop at {stopped_at:.1f} s"
        return (
            f"noise {rate:g}/byte: {reset}; {seconds:.0f} s at 30 Hz: {link['link_losses']} link "
            f"losses, {seen['watchdog_trips']} watchdog trips, {link['unanswered']} unanswered "
            f"of {link['requests']} requests ({link['retries']} retries, {link['bad_frames']} bad "
            f"frames); {first_stop}; stopped now: {why or 'no'}"
        )
    finally:
        emulator.terminate()
        emulator.wait(timeout=10)


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=30.0, help="streaming time per rate")
    parser.add_argument(
        "--rates", type=float, nargs="+", default=[0.001, 0.003, 0.01, 0.03], help="noise rates"
    )
    args = parser.parse_args()
    robot = Robot()
    for rate in args.rates:
        print(hold(robot, rate=rate, seconds=args.seconds), flush=True)


if __name__ == "__main__":
    main()
