"""COBS framing: round trips, delimiter handling, corrupted and over-long frames."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.protocol.errors import FrameError
from app.protocol.framing import MAX_FRAME, FrameDecoder, decode_frame, encode_frame
from app.protocol.messages import MAX_PAYLOAD


@settings(max_examples=300, deadline=None)
@given(st.binary(min_size=3, max_size=MAX_PAYLOAD))
def test_any_payload_round_trips_and_has_no_zero_inside(payload: bytes) -> None:
    wire = encode_frame(payload)
    assert wire.endswith(b"\x00") and b"\x00" not in wire[:-1]
    assert len(wire) - 1 <= MAX_FRAME
    assert decode_frame(wire[:-1]) == payload


def test_payload_size_is_checked() -> None:
    with pytest.raises(ValueError, match="payload"):
        encode_frame(b"\x01")
    with pytest.raises(ValueError, match="payload"):
        encode_frame(bytes(MAX_PAYLOAD + 1))


def test_corrupted_byte_is_refused() -> None:
    wire = bytearray(encode_frame(b"\x01\x04\x09abc"))
    wire[4] ^= 0x20
    with pytest.raises(FrameError) as info:
        decode_frame(bytes(wire[:-1]))
    assert info.value.reason in ("crc", "cobs")


def test_stream_split_anywhere_yields_the_same_frames() -> None:
    frames = [encode_frame(bytes([1, 4, i]) + bytes(i)) for i in range(10)]
    stream = b"".join(frames)
    for cut in range(1, len(stream), 7):
        decoder = FrameDecoder()
        got = decoder.feed(stream[:cut]) + decoder.feed(stream[cut:])
        assert got == [bytes([1, 4, i]) + bytes(i) for i in range(10)]


def test_overlong_garbage_is_discarded_and_the_next_frame_survives() -> None:
    decoder = FrameDecoder()
    good = encode_frame(b"\x01\x04\x00")
    got = decoder.feed(b"\x07" * (3 * MAX_FRAME)) + decoder.feed(b"\x07\x00" + good)
    assert isinstance(got[0], FrameError) and got[0].reason == "length"
    assert got[-1] == b"\x01\x04\x00"
