"""Protocol messages and their payload codec with strict validation (docs/protocol.md §3).

Payload = ``version u8 | type u8 | seq u8 | body``; integers in the body are little-endian.
Every decoder check is exact: version, known type, exact body length, value ranges and
reserved bits. Anything else raises :class:`ProtocolError` and must be ignored.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass, field
from typing import ClassVar

from app.protocol.errors import ProtocolError

PROTOCOL_VERSION = 2
MAX_MODULES = 8
MAX_PAYLOAD = 3 + 2 + MAX_MODULES * 13
"""Largest payload (a STATE report for MAX_MODULES modules)."""

COUNT_LIMIT = 2**31 - 1


class MessageType(enum.IntEnum):
    """Message type byte; requests (host -> bridge) < 0x80 <= replies."""

    HELLO = 0x01
    DISCOVER = 0x02
    SET_TARGETS = 0x03
    HEARTBEAT = 0x04
    ZERO = 0x05
    LED = 0x06
    STOP = 0x07
    RESET_STOP = 0x08
    CLEAR_BOOT = 0x09
    ACK = 0x80
    HELLO_REPLY = 0x81
    MODULES = 0x82
    STATE = 0x83
    ERROR = 0xEE


class StateFlag(enum.IntFlag):
    """Bridge flags in a STATE report (``BOOTED``: the bridge has booted and no host has sent
    CLEAR_BOOT since; it refuses targets meanwhile)."""

    STOPPED = 0x01
    WATCHDOG = 0x02
    LED = 0x04
    FAULT = 0x08
    BOOTED = 0x10


class ModuleFault(enum.IntFlag):
    """Per-module fault bits in a STATE report."""

    NO_RESPONSE = 0x01
    DRIVER = 0x02
    ENCODER = 0x04
    FOLLOWING = 0x08


class ErrorCode(enum.IntEnum):
    """Codes of an ERROR reply; ``detail`` is explained per code in docs/protocol.md."""

    BAD_VERSION = 0x01
    UNKNOWN_TYPE = 0x02
    BAD_LENGTH = 0x03
    BAD_VALUE = 0x04
    MODULE_COUNT = 0x05
    STOPPED = 0x06
    MODULE_FAULT = 0x07


_STATE_FLAGS_MASK = int(
    StateFlag.STOPPED | StateFlag.WATCHDOG | StateFlag.LED | StateFlag.FAULT | StateFlag.BOOTED
)
_MODULE_FAULT_MASK = int(
    ModuleFault.NO_RESPONSE | ModuleFault.DRIVER | ModuleFault.ENCODER | ModuleFault.FOLLOWING
)


def _u8(value: int, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 255:
        raise ValueError(f"{name}: expected an integer in [0, 255], got {value!r}")
    return value


def _module_count(n: int) -> None:
    if not 1 <= n <= MAX_MODULES:
        raise ValueError(f"module count: expected 1..{MAX_MODULES}, got {n}")


def _counts(values: tuple[int, ...], name: str) -> None:
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int) or not -COUNT_LIMIT <= v <= COUNT_LIMIT:
            raise ValueError(f"{name}: expected int32 counts, got {v!r}")


def _need(body: bytes, size: int, kind: str) -> None:
    if len(body) != size:
        raise ProtocolError("length", f"{kind}: body of {len(body)} bytes, expected {size}")


@dataclass(frozen=True)
class Message:
    """Base of all messages; ``TYPE`` is the type byte."""

    TYPE: ClassVar[MessageType]

    def body(self) -> bytes:
        """The encoded body."""
        return b""

    @classmethod
    def from_body(cls, body: bytes) -> Message:
        """Decode and validate a body (empty-body messages)."""
        _need(body, 0, cls.TYPE.name)
        return cls()

    @property
    def is_request(self) -> bool:
        """Whether the host sends this message (type < 0x80)."""
        return self.TYPE < 0x80


@dataclass(frozen=True)
class Hello(Message):
    """Ask the bridge for its version; reply :class:`HelloReply`."""

    TYPE: ClassVar[MessageType] = MessageType.HELLO


@dataclass(frozen=True)
class Discover(Message):
    """Rescan the I2C bus for module boards; reply :class:`Modules`."""

    TYPE: ClassVar[MessageType] = MessageType.DISCOVER


@dataclass(frozen=True)
class Heartbeat(Message):
    """Keep the watchdog fed; reply :class:`State`."""

    TYPE: ClassVar[MessageType] = MessageType.HEARTBEAT


@dataclass(frozen=True)
class Stop(Message):
    """E-stop: every module holds its measured position; reply :class:`Ack`."""

    TYPE: ClassVar[MessageType] = MessageType.STOP


@dataclass(frozen=True)
class ResetStop(Message):
    """Clear a stop (user or watchdog); targets restart at the measured counts; reply Ack."""

    TYPE: ClassVar[MessageType] = MessageType.RESET_STOP


@dataclass(frozen=True)
class ClearBoot(Message):
    """The host accepts the bridge's encoder zero since its boot (at the first connection, or
    once the arm is homed): clears BOOTED; reply :class:`Ack`."""

    TYPE: ClassVar[MessageType] = MessageType.CLEAR_BOOT


@dataclass(frozen=True)
class SetTargets(Message):
    """Encoder-count targets for every tendon of every module, base module first.

    Attributes:
        counts: 3 * n int32 counts, module-major (module 0 tendons 1-3, module 1, ...).
    """

    TYPE: ClassVar[MessageType] = MessageType.SET_TARGETS
    counts: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if len(self.counts) % 3:
            raise ValueError(f"set targets: need 3 counts per module, got {len(self.counts)}")
        _module_count(len(self.counts) // 3)
        _counts(self.counts, "set targets")

    @property
    def n_modules(self) -> int:
        """Number of modules addressed."""
        return len(self.counts) // 3

    def body(self) -> bytes:
        return struct.pack(f"<B{len(self.counts)}i", self.n_modules, *self.counts)

    @classmethod
    def from_body(cls, body: bytes) -> SetTargets:
        if not body:
            raise ProtocolError("length", "SET_TARGETS: empty body")
        n = body[0]
        if not 1 <= n <= MAX_MODULES:
            raise ProtocolError("value", f"SET_TARGETS: module count {n} not in 1..{MAX_MODULES}")
        _need(body, 1 + 12 * n, "SET_TARGETS")
        return cls(counts=struct.unpack_from(f"<{3 * n}i", body, 1))


@dataclass(frozen=True)
class Zero(Message):
    """Make the current position count 0 on the modules in ``mask`` (bit i = module i)."""

    TYPE: ClassVar[MessageType] = MessageType.ZERO
    mask: int = 0xFF

    def __post_init__(self) -> None:
        if _u8(self.mask, "zero mask") == 0:
            raise ValueError("zero mask: must select at least one module")

    def body(self) -> bytes:
        return bytes([self.mask])

    @classmethod
    def from_body(cls, body: bytes) -> Zero:
        _need(body, 1, "ZERO")
        if body[0] == 0:
            raise ProtocolError("value", "ZERO: empty module mask")
        return cls(mask=body[0])


@dataclass(frozen=True)
class Led(Message):
    """Switch the tip LED."""

    TYPE: ClassVar[MessageType] = MessageType.LED
    on: bool = False

    def body(self) -> bytes:
        return bytes([1 if self.on else 0])

    @classmethod
    def from_body(cls, body: bytes) -> Led:
        _need(body, 1, "LED")
        if body[0] > 1:
            raise ProtocolError("value", f"LED: value {body[0]} is not 0 or 1")
        return cls(on=body[0] == 1)


@dataclass(frozen=True)
class Ack(Message):
    """Positive reply to ZERO, LED, STOP, RESET_STOP, CLEAR_BOOT."""

    TYPE: ClassVar[MessageType] = MessageType.ACK
    acked: int = 0

    def __post_init__(self) -> None:
        if _u8(self.acked, "ack type") not in _REQUEST_TYPES:
            raise ValueError(f"ack: {self.acked:#04x} is not a request type")

    def body(self) -> bytes:
        return bytes([self.acked])

    @classmethod
    def from_body(cls, body: bytes) -> Ack:
        _need(body, 1, "ACK")
        if body[0] not in _REQUEST_TYPES:
            raise ProtocolError("value", f"ACK: {body[0]:#04x} is not a request type")
        return cls(acked=body[0])


@dataclass(frozen=True)
class HelloReply(Message):
    """The bridge's identity.

    Attributes:
        protocol_version: Protocol version the bridge speaks.
        firmware_major: Firmware major version.
        firmware_minor: Firmware minor version.
        n_modules: Module boards found on the I2C bus at the last scan.
        watchdog_ms: Heartbeat timeout after which the bridge stops the modules (ms).
    """

    TYPE: ClassVar[MessageType] = MessageType.HELLO_REPLY
    protocol_version: int = PROTOCOL_VERSION
    firmware_major: int = 1
    firmware_minor: int = 0
    n_modules: int = 0
    watchdog_ms: int = 150

    def __post_init__(self) -> None:
        for name in ("protocol_version", "firmware_major", "firmware_minor", "n_modules"):
            _u8(getattr(self, name), name)
        if self.n_modules > MAX_MODULES:
            raise ValueError(f"n_modules: at most {MAX_MODULES}")
        if not 1 <= self.watchdog_ms <= 0xFFFF:
            raise ValueError(f"watchdog_ms: expected 1..65535, got {self.watchdog_ms}")

    def body(self) -> bytes:
        return struct.pack(
            "<BBBBH",
            self.protocol_version,
            self.firmware_major,
            self.firmware_minor,
            self.n_modules,
            self.watchdog_ms,
        )

    @classmethod
    def from_body(cls, body: bytes) -> HelloReply:
        _need(body, 6, "HELLO_REPLY")
        version, major, minor, n, watchdog = struct.unpack("<BBBBH", body)
        if n > MAX_MODULES or watchdog == 0:
            raise ProtocolError("value", "HELLO_REPLY: module count or watchdog out of range")
        return cls(version, major, minor, n, watchdog)


@dataclass(frozen=True)
class Modules(Message):
    """I2C addresses of the module boards, base module first (7-bit, 0x08..0x77)."""

    TYPE: ClassVar[MessageType] = MessageType.MODULES
    addresses: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        if len(self.addresses) > MAX_MODULES:
            raise ValueError(f"modules: at most {MAX_MODULES} addresses")
        for a in self.addresses:
            if not 0x08 <= _u8(a, "i2c address") <= 0x77:
                raise ValueError(f"i2c address {a:#04x} outside 0x08..0x77")

    def body(self) -> bytes:
        return bytes([len(self.addresses), *self.addresses])

    @classmethod
    def from_body(cls, body: bytes) -> Modules:
        if not body:
            raise ProtocolError("length", "MODULES: empty body")
        n = body[0]
        if n > MAX_MODULES:
            raise ProtocolError("value", f"MODULES: count {n} exceeds {MAX_MODULES}")
        _need(body, 1 + n, "MODULES")
        addresses = tuple(body[1:])
        if any(not 0x08 <= a <= 0x77 for a in addresses) or len(set(addresses)) != n:
            raise ProtocolError("value", "MODULES: invalid or duplicate I2C address")
        return cls(addresses=addresses)


@dataclass(frozen=True)
class ModuleState:
    """One module's report: fault bits and measured counts of its three tendons."""

    faults: int = 0
    counts: tuple[int, int, int] = (0, 0, 0)

    def __post_init__(self) -> None:
        if _u8(self.faults, "module faults") & ~_MODULE_FAULT_MASK:
            raise ValueError(f"module faults: reserved bits set in {self.faults:#04x}")
        if len(self.counts) != 3:
            raise ValueError("module counts: expected 3")
        _counts(self.counts, "module counts")


@dataclass(frozen=True)
class State(Message):
    """Bridge state: flags and one :class:`ModuleState` per module, base first."""

    TYPE: ClassVar[MessageType] = MessageType.STATE
    flags: int = 0
    modules: tuple[ModuleState, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        if _u8(self.flags, "state flags") & ~_STATE_FLAGS_MASK:
            raise ValueError(f"state flags: reserved bits set in {self.flags:#04x}")
        _module_count(len(self.modules))

    def body(self) -> bytes:
        out = bytearray([self.flags, len(self.modules)])
        for m in self.modules:
            out += struct.pack("<B3i", m.faults, *m.counts)
        return bytes(out)

    @classmethod
    def from_body(cls, body: bytes) -> State:
        if len(body) < 2:
            raise ProtocolError("length", "STATE: body too short")
        flags, n = body[0], body[1]
        if flags & ~_STATE_FLAGS_MASK:
            raise ProtocolError("value", f"STATE: reserved flag bits in {flags:#04x}")
        if not 1 <= n <= MAX_MODULES:
            raise ProtocolError("value", f"STATE: module count {n} not in 1..{MAX_MODULES}")
        _need(body, 2 + 13 * n, "STATE")
        modules = []
        for i in range(n):
            faults, a, b, c = struct.unpack_from("<B3i", body, 2 + 13 * i)
            if faults & ~_MODULE_FAULT_MASK:
                raise ProtocolError("value", f"STATE: reserved fault bits in {faults:#04x}")
            modules.append(ModuleState(faults=faults, counts=(a, b, c)))
        return cls(flags=flags, modules=tuple(modules))


@dataclass(frozen=True)
class ErrorReply(Message):
    """Negative reply: the request was understood as a frame but refused."""

    TYPE: ClassVar[MessageType] = MessageType.ERROR
    code: int = ErrorCode.BAD_VALUE
    detail: int = 0

    def __post_init__(self) -> None:
        if _u8(self.code, "error code") not in _ERROR_CODES:
            raise ValueError(f"error code {self.code!r} unknown")
        _u8(self.detail, "error detail")

    def body(self) -> bytes:
        return bytes([self.code, self.detail])

    @classmethod
    def from_body(cls, body: bytes) -> ErrorReply:
        _need(body, 2, "ERROR")
        if body[0] not in _ERROR_CODES:
            raise ProtocolError("value", f"ERROR: unknown code {body[0]:#04x}")
        return cls(code=body[0], detail=body[1])


_CLASSES: dict[int, type[Message]] = {
    cls.TYPE: cls
    for cls in (
        Hello,
        Discover,
        SetTargets,
        Heartbeat,
        Zero,
        Led,
        Stop,
        ResetStop,
        ClearBoot,
        Ack,
        HelloReply,
        Modules,
        State,
        ErrorReply,
    )
}
_REQUEST_TYPES = frozenset(t for t in _CLASSES if t < 0x80)
_ERROR_CODES = frozenset(int(c) for c in ErrorCode)


@dataclass(frozen=True)
class Packet:
    """A message with its sequence number (a reply echoes its request's ``seq``)."""

    seq: int
    message: Message

    def __post_init__(self) -> None:
        _u8(self.seq, "seq")


def encode_payload(packet: Packet) -> bytes:
    """The payload bytes (header + body) of a packet, before framing."""
    return bytes([PROTOCOL_VERSION, packet.message.TYPE, packet.seq]) + packet.message.body()


def decode_payload(payload: bytes) -> Packet:
    """Decode and fully validate a payload (already CRC-checked by the framing).

    Raises:
        ProtocolError: wrong version (reason ``"version"``), unknown type (``"type"``), wrong
            length (``"length"``) or out-of-range values (``"value"``).
    """
    if len(payload) < 3:
        raise ProtocolError("length", f"payload of {len(payload)} bytes has no header")
    version, type_byte, seq = payload[0], payload[1], payload[2]
    if version != PROTOCOL_VERSION:
        raise ProtocolError("version", f"protocol version {version}, expected {PROTOCOL_VERSION}")
    cls = _CLASSES.get(type_byte)
    if cls is None:
        raise ProtocolError("type", f"unknown message type {type_byte:#04x}")
    try:
        message = cls.from_body(bytes(payload[3:]))
    except ValueError as exc:
        if isinstance(exc, ProtocolError):
            raise
        raise ProtocolError("value", f"{cls.TYPE.name}: {exc}") from None
    return Packet(seq=seq, message=message)
