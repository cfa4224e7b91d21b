"""Byte stream -> validated packets (framing + message decoding in one step)."""

from __future__ import annotations

from app.protocol.errors import ProtocolError
from app.protocol.framing import FrameDecoder, encode_frame
from app.protocol.messages import Packet, decode_payload, encode_payload


def encode_packet(packet: Packet) -> bytes:
    """Wire bytes of a packet (payload, CRC, COBS, delimiter)."""
    return encode_frame(encode_payload(packet))


class PacketReader:
    """Feeds raw bytes; returns fully validated packets or the reason a frame was refused."""

    def __init__(self) -> None:
        self._frames = FrameDecoder()

    def feed(self, data: bytes) -> list[Packet | ProtocolError]:
        """Consume ``data``; one item per completed frame, in order."""
        out: list[Packet | ProtocolError] = []
        for item in self._frames.feed(data):
            if isinstance(item, ProtocolError):
                out.append(item)
                continue
            try:
                out.append(decode_payload(item))
            except ProtocolError as exc:
                out.append(exc)
        return out

    def reset(self) -> None:
        """Drop any partial frame."""
        self._frames.reset()
