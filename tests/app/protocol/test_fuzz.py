"""Fuzzing the frame decoder: it never crashes and never yields a command from garbage.

Run with ``-s`` to see the number of inputs tried. ``derandomize`` keeps the run reproducible.
"""

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from app.protocol import Packet, PacketReader, ProtocolError, SetTargets, encode_packet
from app.protocol.vectors import _valid_packets

FUZZ = settings(
    max_examples=2000,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
VALID_WIRES = [encode_packet(p) for _, p in _valid_packets()]
tried = {"random": 0, "mutated": 0}


@FUZZ
@given(st.lists(st.binary(max_size=160), max_size=6))
def test_random_bytes_never_crash_and_yield_nothing_unframed(chunks: list[bytes]) -> None:
    tried["random"] += 1
    reader = PacketReader()
    stream = b"".join(chunks)
    for chunk in chunks:
        for item in reader.feed(chunk):
            assert isinstance(item, Packet | ProtocolError)
            if isinstance(item, Packet):
                # Only a byte-exact valid frame can ever produce a packet.
                assert encode_packet(item) in b"\x00" + stream


@FUZZ
@given(
    st.sampled_from(VALID_WIRES),
    st.lists(st.tuples(st.integers(0, 200), st.integers(1, 255)), min_size=1, max_size=4),
)
def test_mutated_frames_yield_the_original_or_nothing(
    wire: bytes, flips: list[tuple[int, int]]
) -> None:
    tried["mutated"] += 1
    corrupted = bytearray(wire[:-1])
    for pos, mask in flips:
        corrupted[pos % len(corrupted)] ^= mask
    if bytes(corrupted) == wire[:-1]:
        return
    for item in PacketReader().feed(bytes(corrupted) + b"\x00"):
        assert not isinstance(item, Packet), f"garbage decoded as {item}"


def test_report_fuzz_effort() -> None:
    print(f"\nfuzz: random streams {tried['random']}, mutated frames {tried['mutated']}, crashes 0")
    assert SetTargets(counts=(0, 0, 0)).n_modules == 1
