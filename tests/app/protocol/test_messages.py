"""Message codec: round trips of every type and strict refusal of malformed bodies."""

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.protocol import (
    MAX_MODULES,
    PROTOCOL_VERSION,
    Ack,
    ErrorReply,
    HelloReply,
    Led,
    Modules,
    ModuleState,
    Packet,
    PacketReader,
    ProtocolError,
    SetTargets,
    State,
    Zero,
    decode_payload,
    encode_packet,
    encode_payload,
)
from app.protocol.vectors import _valid_packets

INT32 = st.integers(min_value=-(2**31 - 1), max_value=2**31 - 1)


@pytest.mark.parametrize(("name", "packet"), _valid_packets())
def test_every_message_type_round_trips(name: str, packet: Packet) -> None:
    assert decode_payload(encode_payload(packet)) == packet
    assert PacketReader().feed(encode_packet(packet)) == [packet]


@settings(max_examples=200, deadline=None)
@given(
    st.integers(1, MAX_MODULES).flatmap(lambda n: st.lists(INT32, min_size=3 * n, max_size=3 * n)),
    st.integers(0, 255),
)
def test_set_targets_round_trip_any_counts(counts: list[int], seq: int) -> None:
    packet = Packet(seq, SetTargets(counts=tuple(counts)))
    assert decode_payload(encode_payload(packet)) == packet


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(st.integers(0, 15), st.tuples(INT32, INT32, INT32)),
        min_size=1,
        max_size=MAX_MODULES,
    ),
    st.integers(0, 31),
)
def test_state_round_trip(modules: list[tuple[int, tuple[int, int, int]]], flags: int) -> None:
    state = State(flags=flags, modules=tuple(ModuleState(faults=f, counts=c) for f, c in modules))
    assert decode_payload(encode_payload(Packet(1, state))).message == state


@pytest.mark.parametrize(
    "build",
    [
        lambda: SetTargets(counts=(1, 2)),
        lambda: SetTargets(counts=()),
        lambda: SetTargets(counts=(2**31, 0, 0)),
        lambda: SetTargets(counts=(0,) * (3 * MAX_MODULES + 3)),
        lambda: Zero(mask=0),
        lambda: Ack(acked=0x83),
        lambda: Modules(addresses=(0x02,)),
        lambda: ModuleState(faults=0x80),
        lambda: State(flags=0, modules=()),
        lambda: ErrorReply(code=0x42),
        lambda: HelloReply(watchdog_ms=0),
        lambda: Packet(256, Led(on=True)),
    ],
)
def test_invalid_messages_cannot_be_built(build: object) -> None:
    with pytest.raises(ValueError):
        build()  # type: ignore[operator]


V = PROTOCOL_VERSION


@pytest.mark.parametrize(
    ("payload", "reason"),
    [
        (bytes([V + 1, 0x01, 0]), "version"),
        (bytes([V - 1, 0x01, 0]), "version"),
        (bytes([V, 0x7F, 0]), "type"),
        (bytes([V, 0x01, 0, 0]), "length"),
        (bytes([V, 0x09, 0, 0]), "length"),
        (bytes([V, 0x03, 0, 1]) + bytes(13), "length"),
        (bytes([V, 0x03, 0, 0]), "value"),
        (bytes([V, 0x06, 0, 5]), "value"),
        (bytes([V, 0x83, 0, 0x20, 1]) + bytes(13), "value"),
        (bytes([V, 0x83, 0, 0, 2]) + bytes(13), "length"),
    ],
)
def test_malformed_payloads_are_refused_with_a_reason(payload: bytes, reason: str) -> None:
    with pytest.raises(ProtocolError) as info:
        decode_payload(payload)
    assert info.value.reason == reason
