"""The shared test vectors (firmware/protocol/test_vectors.json) and their canonical text.

Both codecs, Python and the firmware's C, must turn every vector's ``wire`` bytes into the
vector's ``expect`` text. ``python -m app.protocol.vectors [--check]`` (re)writes or checks
the file.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from cobs import cobs

from app.protocol.crc import crc16_ccitt_false
from app.protocol.errors import ProtocolError
from app.protocol.framing import encode_frame
from app.protocol.messages import (
    PROTOCOL_VERSION,
    Ack,
    ClearBoot,
    Discover,
    ErrorCode,
    ErrorReply,
    Heartbeat,
    Hello,
    HelloReply,
    Led,
    ModuleFault,
    Modules,
    ModuleState,
    Packet,
    ResetStop,
    SetTargets,
    State,
    StateFlag,
    Stop,
    Zero,
)
from app.protocol.stream import PacketReader, encode_packet
from app.resources import FIRMWARE_DIR

VECTOR_FILE = FIRMWARE_DIR / "protocol" / "test_vectors.json"


def _ints(values: tuple[int, ...] | list[int]) -> str:
    return ",".join(str(v) for v in values)


def canonical(item: Packet | ProtocolError) -> str:
    """Canonical one-line text of a decoded packet or of the reason a frame was refused."""
    if isinstance(item, ProtocolError):
        return f"error={item.reason}"
    m, head = item.message, f"{item.message.TYPE.name} seq={item.seq}"
    if isinstance(m, SetTargets):
        text = f"{head} counts={_ints(m.counts)}"
    elif isinstance(m, Zero):
        text = f"{head} mask={m.mask}"
    elif isinstance(m, Led):
        text = f"{head} on={int(m.on)}"
    elif isinstance(m, Ack):
        text = f"{head} acked={m.acked}"
    elif isinstance(m, HelloReply):
        text = (
            f"{head} version={m.protocol_version} firmware={m.firmware_major}.{m.firmware_minor}"
            f" modules={m.n_modules} watchdog_ms={m.watchdog_ms}"
        )
    elif isinstance(m, Modules):
        text = f"{head} addresses={_ints(m.addresses)}"
    elif isinstance(m, State):
        faults = _ints([s.faults for s in m.modules])
        counts = _ints([c for s in m.modules for c in s.counts])
        text = f"{head} flags={m.flags} faults={faults} counts={counts}"
    elif isinstance(m, ErrorReply):
        text = f"{head} code={m.code} detail={m.detail}"
    else:
        text = head
    return f"{text} | {encode_packet(item).hex()}"


def _raw_frame(payload: bytes) -> bytes:
    """Frame arbitrary payload bytes (valid CRC), bypassing message validation."""
    return encode_frame(payload)


def _valid_packets() -> list[tuple[str, Packet]]:
    three = (
        ModuleState(counts=(0, 1, -1)),
        ModuleState(faults=int(ModuleFault.NO_RESPONSE), counts=(2**31 - 1, -(2**31 - 1), 0)),
        ModuleState(faults=int(ModuleFault.DRIVER | ModuleFault.FOLLOWING), counts=(4, 0, 256)),
    )
    return [
        ("hello", Packet(0, Hello())),
        ("discover", Packet(1, Discover())),
        ("heartbeat", Packet(255, Heartbeat())),
        ("clear_boot", Packet(13, ClearBoot())),
        ("stop", Packet(7, Stop())),
        ("reset_stop", Packet(8, ResetStop())),
        ("set_targets_1", Packet(2, SetTargets(counts=(0, 0, 0)))),
        ("set_targets_3", Packet(3, SetTargets(counts=(100, -200, 0, 5307, 0, 256, -1, 1, 65536)))),
        ("set_targets_8", Packet(4, SetTargets(counts=tuple(range(-12, 12))))),
        ("zero_all", Packet(9, Zero(mask=0x07))),
        ("led_on", Packet(10, Led(on=True))),
        ("led_off", Packet(11, Led(on=False))),
        ("ack_stop", Packet(7, Ack(acked=0x07))),
        ("hello_reply", Packet(0, HelloReply(n_modules=3, watchdog_ms=150))),
        ("modules", Packet(1, Modules(addresses=(0x10, 0x11, 0x12)))),
        ("modules_none", Packet(1, Modules(addresses=()))),
        ("state_3", Packet(3, State(flags=0, modules=three))),
        (
            "state_stopped",
            Packet(
                12,
                State(flags=int(StateFlag.STOPPED | StateFlag.WATCHDOG), modules=three[:1]),
            ),
        ),
        ("state_booted", Packet(14, State(flags=int(StateFlag.BOOTED), modules=three[:1]))),
        ("error_stopped", Packet(3, ErrorReply(code=ErrorCode.STOPPED, detail=0x03))),
    ]


def _invalid_frames() -> list[tuple[str, bytes]]:
    good = encode_packet(Packet(3, SetTargets(counts=(1, 2, 3))))
    v = PROTOCOL_VERSION
    hello = bytes([v, 0x01, 0])
    wrong_crc = (crc16_ccitt_false(hello) ^ 0x0001).to_bytes(2, "big")
    return [
        ("bad_crc", cobs.encode(hello + wrong_crc) + b"\x00"),
        ("truncated", good[:-3] + b"\x00"),
        ("cobs_code_overruns", b"\x05\x01\x02\x00"),
        ("too_short", cobs.encode(b"\x01\x01\x00\x00") + b"\x00"),
        ("wrong_version", _raw_frame(bytes([v + 1, 0x01, 0]))),
        ("former_version", _raw_frame(bytes([v - 1, 0x01, 0]))),
        ("unknown_type", _raw_frame(bytes([v, 0x42, 0]))),
        ("reply_type_unknown", _raw_frame(bytes([v, 0x84, 0]))),
        ("hello_with_body", _raw_frame(bytes([v, 0x01, 0, 0]))),
        ("set_targets_zero_modules", _raw_frame(bytes([v, 0x03, 0, 0]))),
        ("set_targets_nine_modules", _raw_frame(bytes([v, 0x03, 0, 9]) + bytes(12))),
        ("set_targets_short", _raw_frame(bytes([v, 0x03, 0, 1]) + bytes(11))),
        ("set_targets_int32_min", _raw_frame(bytes([v, 0x03, 0, 1]) + bytes(8) + b"\0\0\0\x80")),
        ("led_value_2", _raw_frame(bytes([v, 0x06, 0, 2]))),
        ("zero_empty_mask", _raw_frame(bytes([v, 0x05, 0, 0]))),
        ("ack_of_reply", _raw_frame(bytes([v, 0x80, 0, 0x83]))),
        ("state_reserved_flag", _raw_frame(bytes([v, 0x83, 0, 0x20, 1, 0]) + bytes(12))),
        ("clear_boot_with_body", _raw_frame(bytes([v, 0x09, 0, 1]))),
        ("state_reserved_fault", _raw_frame(bytes([v, 0x83, 0, 0, 1, 0x80]) + bytes(12))),
        ("modules_bad_address", _raw_frame(bytes([v, 0x82, 0, 1, 0x03]))),
        ("modules_duplicate", _raw_frame(bytes([v, 0x82, 0, 2, 0x10, 0x10]))),
        ("error_unknown_code", _raw_frame(bytes([v, 0xEE, 0, 0x99, 0]))),
        ("hello_reply_zero_watchdog", _raw_frame(bytes([v, 0x81, 0, 1, 1, 0, 3, 0, 0]))),
        ("overlong", bytes([0x01]) * 200 + b"\x00"),
    ]


def _stream_vectors() -> list[tuple[str, bytes]]:
    a = encode_packet(Packet(1, Heartbeat()))
    b = encode_packet(Packet(2, SetTargets(counts=(10, 20, 30))))
    return [
        ("two_frames", a + b),
        ("garbage_between", b"\x13\x37" + a + b"\xff\xfe\x00" + b),
        ("repeated_delimiters", b"\x00\x00" + a + b"\x00\x00" + b),
        ("overlong_then_valid", b"\x02" * 300 + b"\x00" + a),
        ("partial_then_valid", a[:-4] + b),
    ]


def _expect(data: bytes) -> str:
    return " ; ".join(canonical(item) for item in PacketReader().feed(data))


def build_vectors() -> dict[str, Any]:
    """All vectors, with the Python codec's expected output."""
    crc_inputs = [b"", b"123456789", b"\x00", b"\xff" * 32, bytes(range(256))]
    frames = [(name, encode_packet(p)) for name, p in _valid_packets()]
    frames += _invalid_frames() + _stream_vectors()
    return {
        "description": (
            f"Origami Studio link protocol v{PROTOCOL_VERSION} test vectors (docs/protocol.md)."
            " CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection, xorout 0). Each"
            " 'wire' is fed byte by"
            " byte to a stream decoder; 'expect' lists the results (' ; '-separated): canonical"
            " message text ' | ' its re-encoded wire bytes, or error=<reason>."
        ),
        "protocol_version": PROTOCOL_VERSION,
        "crc": [{"input": d.hex(), "crc": f"{crc16_ccitt_false(d):04X}"} for d in crc_inputs],
        "frames": [{"name": n, "wire": w.hex(), "expect": _expect(w)} for n, w in frames],
    }


def main(argv: list[str] | None = None) -> int:
    """Write the vector file, or with ``--check`` verify it is current."""
    parser = argparse.ArgumentParser(prog="python -m app.protocol.vectors")
    parser.add_argument("--check", action="store_true", help="fail if the file is out of date")
    args = parser.parse_args(argv)
    text = json.dumps(build_vectors(), indent=1) + "\n"
    if args.check:
        ok = VECTOR_FILE.exists() and VECTOR_FILE.read_text() == text
        print(f"{VECTOR_FILE}: {'up to date' if ok else 'OUT OF DATE'}")
        return 0 if ok else 1
    VECTOR_FILE.write_text(text)
    print(f"wrote {VECTOR_FILE}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
