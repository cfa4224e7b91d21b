"""The emulated bridge's wire to the host: a pseudo-terminal or one TCP connection.

Both carry the same bytes (docs/protocol.md). A pty is the real serial protocol as a host
opens a USB-serial port; TCP (``socket://HOST:PORT`` for pyserial's ``serial_for_url``) takes
the host's bytes at once, where a loaded machine was measured delivering pty lines up to
230 ms late, so a soak measures the link rather than the emulator's wire.

A wire has the paths the host opens (:attr:`path`), the objects to wait on for input
(:meth:`waitables`), :meth:`receive` (what arrived; accepts and ends TCP connections too),
:meth:`send` and :meth:`close`. :attr:`sessions` counts host connections, so the bridge drops a
partial frame of a host that left.
"""

from __future__ import annotations

import contextlib
import os
import socket
import tty
from collections.abc import Sequence
from typing import Protocol

READ_SIZE = 4096
"""Most bytes taken from the wire at once."""


class Wire(Protocol):
    """What the emulated bridge needs of its wire."""

    path: str
    sessions: int

    def waitables(self) -> list[int | socket.socket]:
        """Objects ``select`` waits on for input."""
        ...

    def receive(self, ready: Sequence[object]) -> bytes:
        """Bytes from the host (``ready``: what ``select`` found readable)."""
        ...

    def send(self, data: bytes) -> None:
        """Bytes to the host (lost if nobody is there, as on USB)."""
        ...

    def close(self) -> None:
        """Release the wire."""
        ...


class PtyWire:
    """One pseudo-terminal; the emulator keeps the slave open so the master never sees EIO."""

    def __init__(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.set_blocking(self.master, False)
        self.path = os.ttyname(self.slave)
        self.sessions = 0  # a pty does not tell when the host opens it

    def waitables(self) -> list[int | socket.socket]:
        return [self.master]

    def receive(self, ready: Sequence[object]) -> bytes:
        del ready  # non-blocking: read whatever is there
        try:
            return os.read(self.master, READ_SIZE)
        except OSError:
            return b""  # nothing waiting (EAGAIN), or closed under our feet

    def send(self, data: bytes) -> None:
        with contextlib.suppress(OSError):  # nobody reading: the bytes are lost
            os.write(self.master, data)

    def close(self) -> None:
        for fd in (self.master, self.slave):
            with contextlib.suppress(OSError):
                os.close(fd)


class TcpWire:
    """A TCP listener serving one host at a time, like a serial port opened exclusively: a
    second connection while one is open is closed at once (counted in :attr:`refused`).

    Args:
        host: Bind address (an address of this machine, e.g. 127.0.0.1).
        port: TCP port; 0 picks a free one (:attr:`port` tells which).
    """

    def __init__(self, *, host: str, port: int) -> None:
        self._listener = socket.create_server((host, port))
        self._listener.setblocking(False)
        self.host = host
        self.port = int(self._listener.getsockname()[1])
        self.path = f"socket://{host}:{self.port}"
        self.sessions = 0
        self.refused = 0
        self._client: socket.socket | None = None

    def waitables(self) -> list[int | socket.socket]:
        return [self._listener] if self._client is None else [self._listener, self._client]

    def receive(self, ready: Sequence[object]) -> bytes:
        data = b""
        client = self._client
        # The current host first: one that just left frees the wire for the one connecting.
        if client is not None and client in ready:
            try:
                data = client.recv(READ_SIZE)
            except BlockingIOError:
                data = b""
            except OSError:
                self._end_client()
            else:
                if not data:
                    self._end_client()
        if self._listener in ready:
            try:
                conn, _ = self._listener.accept()
            except OSError:
                return data
            if self._client is None:
                conn.setblocking(False)
                conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
                self._client = conn
                self.sessions += 1
            else:
                self.refused += 1
                conn.close()
        return data

    def send(self, data: bytes) -> None:
        if self._client is None:
            return
        try:
            self._client.sendall(data)
        except BlockingIOError:
            pass  # the host stopped reading: the bytes are lost, as on a full USB buffer
        except OSError:
            self._end_client()

    def _end_client(self) -> None:
        if self._client is not None:
            with contextlib.suppress(OSError):
                self._client.close()
            self._client = None

    def close(self) -> None:
        self._end_client()
        with contextlib.suppress(OSError):
            self._listener.close()
