"""Serial link over the emulated bridge: round-trip latency and sustained command rate.

Starts ``python -m app emulator`` in its own process (as the real bridge is another
computer), then measures, in the same run:

- baseline: a raw pyserial SET_TARGETS -> STATE exchange (framing only, no device layer);
- SerialLinkDevice.send_tendon_targets round trips (3 modules) with the heartbeat running;
- the highest sustained command rate, and a paced 100 Hz stream (the goal) for 3 s.

    .venv/bin/python benchmarks/serial_link.py [--seconds 3]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import numpy as np
import serial

from app.devices.serial_link import SerialLinkDevice
from app.protocol import Packet, PacketReader, SetTargets, encode_packet
from core import Robot


def percentiles(samples: list[float]) -> str:
    ms = np.array(samples) * 1e3
    return (
        f"median {np.median(ms):.3f} ms, p95 {np.percentile(ms, 95):.3f} ms, "
        f"max {ms.max():.3f} ms (n={ms.size})"
    )


def raw_exchange(port_path: str, n: int) -> list[float]:
    """Round trips of a SET_TARGETS frame with bare pyserial (the transport floor)."""
    times = []
    reader = PacketReader()
    with serial.Serial(port_path, timeout=0.5) as port:
        for i in range(n):
            frame = b"\x00" + encode_packet(Packet(i & 0xFF, SetTargets(counts=(0,) * 9)))
            t0 = time.perf_counter()
            port.write(frame)
            got = []
            while not got:
                got = [p for p in reader.feed(port.read(max(1, port.in_waiting))) if p]
            times.append(time.perf_counter() - t0)
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="length of each rate test")
    args = parser.parse_args()
    robot = Robot()
    for baud in (None, 500_000, 115_200):
        print(f"\n== {'ideal link' if baud is None else f'emulated UART at {baud} baud'} ==")
        run_against_emulator(robot, baud=baud, seconds=args.seconds)


def run_against_emulator(robot: Robot, *, baud: int | None, seconds: float) -> None:
    """All measurements against one emulator process."""
    command = [sys.executable, "-m", "app", "emulator"]
    if baud is not None:
        command += ["--baud", str(baud)]
    emulator = subprocess.Popen(command, stdout=subprocess.PIPE, text=True)
    try:
        assert emulator.stdout is not None
        port = emulator.stdout.readline().strip()
        print(f"emulator on {port} (separate process)")
        raw = raw_exchange(port, 500)
        print(f"baseline raw pyserial SET_TARGETS->STATE: {percentiles(raw)}")

        device = SerialLinkDevice(robot, port=port, baudrate=baud or 500_000)
        device.connect()
        rng = np.random.default_rng(0)
        targets = rng.uniform(0.0, 0.1, (1000, 3, 3))
        rtt = []
        for q in targets[:500]:
            t0 = time.perf_counter()
            device.send_tendon_targets(q)
            rtt.append(time.perf_counter() - t0)
        print(f"SerialLinkDevice round trip (3 modules): {percentiles(rtt)}")
        print(f"  device / raw median ratio: {np.median(rtt) / np.median(raw):.2f}x")

        count, t0 = 0, time.perf_counter()
        while time.perf_counter() - t0 < seconds:
            device.send_tendon_targets(targets[count % len(targets)])
            count += 1
        rate = count / (time.perf_counter() - t0)
        print(f"sustained rate, back to back: {rate:.0f} Hz ({rate / 100:.1f}x the 100 Hz goal)")

        period, late, sent = 0.01, 0, 0
        start = time.perf_counter()
        next_at = start
        while time.perf_counter() - start < seconds:
            device.send_tendon_targets(targets[sent % len(targets)])
            sent += 1
            next_at += period
            pause = next_at - time.perf_counter()
            if pause > 0:
                time.sleep(pause)
            else:
                late += 1
        achieved = sent / (time.perf_counter() - start)
        print(f"paced 100 Hz stream: {achieved:.1f} Hz achieved, {late} of {sent} periods overran")
        s = device.stats
        print(
            f"link stats: {s.requests} requests, {s.replies} replies, {s.retries} retries, "
            f"{s.bad_frames} bad frames, {s.link_losses} link losses"
        )
        state = device.read_state()
        print(f"device state: connected={state.connected} estopped={state.estopped}")
        device.close()
    finally:
        emulator.terminate()
        emulator.wait(timeout=5)


if __name__ == "__main__":
    main()
