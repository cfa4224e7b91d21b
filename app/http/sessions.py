"""Browser sessions: random ids handed out by ``POST /login``, held in this process only.

A session id is 256 random bits (``secrets.token_urlsafe``), new at every login, valid for
``max_age`` seconds from it, until ``POST /logout`` revokes it, or until the server stops (the
ids live in memory only, so a restart ends every session). Nothing in it derives from the API
token: a copied cookie is worth one session of one running server, not the token.

Its cookie is named after the server's port (:func:`session_cookie_name`): browsers scope
cookies by host, not port, and send every cookie of ``127.0.0.1`` to every server on it; a
name of its own keeps two servers on one host from overwriting each other's sessions.

Ids are stored by their SHA-256, so the lookup's timing tells nothing about a stored id.
Guessing one is hopeless, which is why wrong session cookies are not counted against the
client (:mod:`app.http.token_attempts` slows down guesses of the token only).
"""

from __future__ import annotations

import collections
import hashlib
import secrets
import threading
import time
from collections.abc import Callable

from core.errors import InvalidInput

SESSION_MAX_AGE = 12 * 3600.0
"""Seconds a session stays valid after its login."""

MAX_SESSIONS = 1000
"""Sessions held at most; beyond, the oldest ends."""

SESSION_COOKIE_PREFIX = "origami_session"
"""Session cookies are named ``origami_session_<port>``."""


def session_cookie_name(port: int | None) -> str:
    """The session cookie's name for a server on ``port`` (None: unknown port)."""
    return SESSION_COOKIE_PREFIX if port is None else f"{SESSION_COOKIE_PREFIX}_{port}"


class Sessions:
    """The open sessions of one server.

    Args:
        max_age: Seconds a session is valid after its login.
        max_sessions: Sessions held at most (the oldest ends first).
        clock: Monotonic clock (s).
    """

    def __init__(
        self,
        *,
        max_age: float = SESSION_MAX_AGE,
        max_sessions: int = MAX_SESSIONS,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if not max_age > 0:
            raise InvalidInput("max_age", f"must be > 0 s, got {max_age}")
        if max_sessions < 1:
            raise InvalidInput("max_sessions", f"must be >= 1, got {max_sessions}")
        self.max_age = float(max_age)
        self.max_sessions = int(max_sessions)
        self._clock = clock
        self._lock = threading.Lock()
        self._expiry: collections.OrderedDict[bytes, float] = collections.OrderedDict()

    def open(self) -> str:
        """A new session id (URL-safe text), valid for ``max_age`` seconds from now."""
        session_id = secrets.token_urlsafe(32)
        with self._lock:
            self._expiry[_key(session_id)] = self._clock() + self.max_age
            while len(self._expiry) > self.max_sessions:
                self._expiry.popitem(last=False)
        return session_id

    def is_valid(self, session_id: str) -> bool:
        """Whether ``session_id`` is an open session that has not expired."""
        key = _key(session_id)
        now = self._clock()
        with self._lock:
            expiry = self._expiry.get(key)
            if expiry is None:
                return False
            if now >= expiry:
                del self._expiry[key]
                return False
        return True

    def close(self, session_id: str) -> None:
        """End ``session_id`` (nothing happens for an unknown one)."""
        with self._lock:
            self._expiry.pop(_key(session_id), None)


def _key(session_id: str) -> bytes:
    return hashlib.sha256(session_id.encode("utf-8", "surrogateescape")).digest()
