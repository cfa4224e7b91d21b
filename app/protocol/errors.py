"""Exceptions of the protocol codec."""

from __future__ import annotations


class ProtocolError(ValueError):
    """Bytes that are not a valid protocol frame or message; nothing may act on them.

    Attributes:
        reason: Short machine-readable reason (``"crc"``, ``"cobs"``, ``"length"``, ...).
    """

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class FrameError(ProtocolError):
    """A frame failed COBS decoding, the CRC check or the size limit."""
