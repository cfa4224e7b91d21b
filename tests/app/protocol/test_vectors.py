"""The shared vector file is current and the Python codec reproduces every vector."""

import json

from app.protocol.crc import crc16_ccitt_false
from app.protocol.stream import PacketReader
from app.protocol.vectors import VECTOR_FILE, build_vectors, canonical


def test_vector_file_is_up_to_date() -> None:
    on_disk = json.loads(VECTOR_FILE.read_text())
    assert on_disk == build_vectors(), "run: python -m app.protocol.vectors"


def test_python_codec_reproduces_every_vector() -> None:
    vectors = json.loads(VECTOR_FILE.read_text())
    for case in vectors["crc"]:
        assert f"{crc16_ccitt_false(bytes.fromhex(case['input'])):04X}" == case["crc"]
    for case in vectors["frames"]:
        reader = PacketReader()
        got = [
            canonical(item) for b in bytes.fromhex(case["wire"]) for item in reader.feed(bytes([b]))
        ]
        assert " ; ".join(got) == case["expect"], case["name"]


def test_vectors_cover_every_refusal_reason() -> None:
    text = " ".join(case["expect"] for case in build_vectors()["frames"])
    for reason in ("crc", "cobs", "length", "version", "type", "value"):
        assert f"error={reason}" in text
