"""Wire framing: ``COBS(payload || CRC-16 big-endian) || 0x00`` (docs/protocol.md §2)."""

from __future__ import annotations

from cobs import cobs

from app.protocol.crc import crc16_ccitt_false
from app.protocol.errors import FrameError
from app.protocol.messages import MAX_PAYLOAD

MIN_PAYLOAD = 3
"""Smallest payload: version, type, sequence number."""

MAX_FRAME = MAX_PAYLOAD + 2 + 2
"""Largest COBS-encoded frame without the delimiter (payload + CRC + COBS overhead)."""


def encode_frame(payload: bytes) -> bytes:
    """The wire bytes of one frame, delimiter included.

    Raises:
        ValueError: the payload is shorter than the header or longer than ``MAX_PAYLOAD``.
    """
    if not MIN_PAYLOAD <= len(payload) <= MAX_PAYLOAD:
        raise ValueError(
            f"frame payload: expected {MIN_PAYLOAD}..{MAX_PAYLOAD} bytes, got {len(payload)}"
        )
    crc = crc16_ccitt_false(payload)
    return cobs.encode(bytes(payload) + crc.to_bytes(2, "big")) + b"\x00"


def decode_frame(body: bytes) -> bytes:
    """The payload of one frame; ``body`` is the bytes between two delimiters.

    Raises:
        FrameError: too long/short, invalid COBS, or CRC mismatch.
    """
    if len(body) > MAX_FRAME:
        raise FrameError("length", f"frame of {len(body)} bytes exceeds {MAX_FRAME}")
    try:
        raw = cobs.decode(bytes(body))
    except cobs.DecodeError as exc:
        raise FrameError("cobs", f"invalid COBS encoding: {exc}") from None
    if len(raw) < MIN_PAYLOAD + 2:
        raise FrameError("length", f"frame of {len(raw)} decoded bytes is too short")
    if len(raw) > MAX_PAYLOAD + 2:
        raise FrameError("length", f"frame of {len(raw)} decoded bytes exceeds the limit")
    payload, received = raw[:-2], int.from_bytes(raw[-2:], "big")
    computed = crc16_ccitt_false(payload)
    if received != computed:
        raise FrameError("crc", f"CRC mismatch: received {received:04X}, computed {computed:04X}")
    return payload


class FrameDecoder:
    """Splits a byte stream at 0x00 delimiters into checked payloads.

    Bytes after an over-long frame are discarded up to the next delimiter, so a lost
    delimiter costs at most two frames. Empty frames (repeated delimiters) are skipped.
    """

    def __init__(self) -> None:
        self._buffer = bytearray()
        self._overflow = False

    def feed(self, data: bytes) -> list[bytes | FrameError]:
        """Consume ``data``; returns each completed frame's payload or its error, in order."""
        out: list[bytes | FrameError] = []
        for chunk_end, part in _split_keep_end(data):
            if self._overflow:
                if chunk_end:
                    self._overflow = False
                continue
            self._buffer.extend(part)
            if len(self._buffer) > MAX_FRAME:
                out.append(FrameError("length", f"frame exceeds {MAX_FRAME} bytes; discarded"))
                self._buffer.clear()
                self._overflow = not chunk_end
                continue
            if chunk_end:
                body = bytes(self._buffer)
                self._buffer.clear()
                if not body:
                    continue
                try:
                    out.append(decode_frame(body))
                except FrameError as exc:
                    out.append(exc)
        return out

    def reset(self) -> None:
        """Drop any partial frame (e.g. after reopening the port)."""
        self._buffer.clear()
        self._overflow = False


def _split_keep_end(data: bytes) -> list[tuple[bool, bytes]]:
    """Pieces of ``data`` between delimiters; the flag says whether a delimiter ended it."""
    parts = bytes(data).split(b"\x00")
    return [(i < len(parts) - 1, p) for i, p in enumerate(parts) if p or i < len(parts) - 1]
