"""Time-bounded fuzzing of both frame decoders (Python and the firmware's C) on garbage.

Feeds random byte streams and randomly mutated valid frames to ``app.protocol.PacketReader``
and to ``firmware/protocol`` built with gcc (AddressSanitizer + UBSan when available).
Counts inputs, crashes, and "false accepts": a packet decoded from bytes that do not contain
its exact encoding. Both must be 0.

    .venv/bin/python benchmarks/fuzz_frame_decoder.py [--seconds 20]
"""

from __future__ import annotations

import argparse
import random
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

from app.protocol import Packet, PacketReader, encode_packet
from app.protocol.vectors import _valid_packets

PROTOCOL_DIR = Path(__file__).resolve().parents[1] / "firmware" / "protocol"
VALID = [encode_packet(p) for _, p in _valid_packets()]


def garbage(rng: random.Random) -> bytes:
    """Random bytes, or a valid frame with a few bytes flipped, inserted or deleted."""
    if rng.random() < 0.5:
        return rng.randbytes(rng.randint(0, 300))
    frame = bytearray(rng.choice(VALID)[:-1])
    for _ in range(rng.randint(1, 4)):
        pos = rng.randrange(len(frame))
        action = rng.random()
        if action < 0.6:
            frame[pos] ^= rng.randint(1, 255)
        elif action < 0.8:
            frame.insert(pos, rng.randint(0, 255))
        elif len(frame) > 1:
            del frame[pos]
    return bytes(frame) + b"\x00"


def fuzz_python(seconds: float, rng: random.Random) -> tuple[int, int, int]:
    inputs = crashes = false_accepts = 0
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        data = garbage(rng)
        inputs += 1
        try:
            for item in PacketReader().feed(data):
                if isinstance(item, Packet) and encode_packet(item) not in b"\x00" + data:
                    false_accepts += 1
        except Exception:  # a crash is exactly what we count
            crashes += 1
    return inputs, crashes, false_accepts


def fuzz_c(seconds: float, rng: random.Random) -> tuple[int, int, int] | None:
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        exe = Path(tmp) / "host_check"
        sources = [str(PROTOCOL_DIR / n) for n in ("origami_protocol.c", "host_check.c")]
        base = [gcc, "-std=c99", "-O1", *sources, "-o", str(exe)]
        built = subprocess.run([*base, "-fsanitize=address,undefined"], capture_output=True)
        if built.returncode != 0:
            subprocess.run(base, check=True)
        inputs = crashes = false_accepts = 0
        end = time.perf_counter() + seconds
        while time.perf_counter() < end:
            batch = [garbage(rng) for _ in range(500)]
            done = subprocess.run(
                [str(exe)],
                input="".join(f"S {b.hex()}\n" for b in batch),
                capture_output=True,
                text=True,
            )
            inputs += len(batch)
            if done.returncode != 0:
                crashes += 1
                continue
            for data, line in zip(batch, done.stdout.splitlines(), strict=True):
                for result in line.split(" ; "):
                    if " | " in result:
                        wire = bytes.fromhex(result.split(" | ")[1])
                        if wire[:-1] not in data:
                            false_accepts += 1
        return inputs, crashes, false_accepts


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="time per decoder")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = random.Random(args.seed)
    n, crashes, false = fuzz_python(args.seconds, rng)
    tail = f"in {args.seconds:g} s"
    print(f"Python decoder: {n} inputs {tail}, crashes {crashes}, false accepts {false}")
    result = fuzz_c(args.seconds, rng)
    if result is None:
        print("C decoder: skipped (gcc missing)")
    else:
        n, crashes, false = result
        print(f"C decoder:      {n} inputs {tail}, crashes {crashes}, false accepts {false}")


if __name__ == "__main__":
    main()
