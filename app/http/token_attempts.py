"""Failed token attempts per client address, and the growing wait they earn.

A wrong token sent to ``POST /login`` or as ``Authorization: Bearer`` counts against the
client's address (a wrong session cookie does not: session ids cannot be guessed, and a page on
another port of the host can plant one in the operator's browser). After ``free_failures`` of
them in a row the address must wait ``first_delay`` seconds before its next attempt, twice as
long after each further failure (at most ``max_delay``); meanwhile every request of that
address that presents a token is answered 429 with ``Retry-After`` and the token is not even
compared, so the answer never tells a right token from a wrong one. Two requests go past the
wait (:mod:`app.http.front_door`): an e-stop, whose token is compared (it must never be held
back), and a browser's valid session. A successful ``POST /login`` resets the count (a right
bearer header does not: on a shared address, such as loopback, another client's good requests
must not wipe a guesser's failures).
"""

from __future__ import annotations

import collections
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class _Record:
    failures: int = 0
    blocked_until: float = 0.0
    last_failure: float = 0.0


class TokenAttempts:
    """The failed-attempt count and lock-out of each client address.

    Args:
        free_failures: Failures in a row an address may make before it must wait.
        first_delay: The first wait (s); doubled after each further failure.
        max_delay: Longest wait (s).
        forget_after: An address with no failure for this long starts afresh (s).
        max_clients: Addresses remembered at most (the longest quiet forgotten first).
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        *,
        free_failures: int = 5,
        first_delay: float = 1.0,
        max_delay: float = 300.0,
        forget_after: float = 3600.0,
        max_clients: int = 10_000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if free_failures < 1:
            raise ValueError(f"token attempts: free_failures must be >= 1, got {free_failures}")
        if not 0.0 < first_delay <= max_delay:
            raise ValueError(
                f"token attempts: need 0 < first_delay <= max_delay, got {first_delay}, {max_delay}"
            )
        self.free_failures = int(free_failures)
        self.first_delay = float(first_delay)
        self.max_delay = float(max_delay)
        self.forget_after = float(forget_after)
        self.max_clients = int(max_clients)
        self._clock = clock
        self._lock = threading.Lock()
        self._records: collections.OrderedDict[str, _Record] = collections.OrderedDict()

    def retry_after(self, client: str) -> int:
        """Whole seconds ``client`` must still wait before presenting a token (0: go ahead)."""
        now = self._clock()
        with self._lock:
            record = self._records.get(client)
            if record is None:
                return 0
            if now - record.last_failure > self.forget_after:
                del self._records[client]
                return 0
            left = record.blocked_until - now
        return math.ceil(left) if left > 0 else 0

    def failed(self, client: str) -> None:
        """Count a wrong token from ``client`` (past the free ones, it must wait longer)."""
        now = self._clock()
        with self._lock:
            record = self._records.pop(client, None) or _Record()
            if now - record.last_failure > self.forget_after:
                record = _Record()
            record.failures += 1
            record.last_failure = now
            beyond = record.failures - self.free_failures
            if beyond >= 0:
                delay = min(self.first_delay * 2.0 ** min(beyond, 60), self.max_delay)
                record.blocked_until = now + delay
            self._records[client] = record  # newest last
            while len(self._records) > self.max_clients:
                self._records.popitem(last=False)

    def succeeded(self, client: str) -> None:
        """A right token from ``client``: its count starts afresh."""
        with self._lock:
            self._records.pop(client, None)
