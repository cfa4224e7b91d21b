"""The viser studio: the only package that talks to viser.

:class:`Studio` is imported on first use: the server's proxy needs only
:mod:`app.studio.proxy_gate`, and the REST API answers before viser has loaded.
:mod:`app.studio.launch` builds it on a thread of its own beside the serving API.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.studio.studio import Studio

__all__ = ["Studio"]


def __getattr__(name: str) -> Any:
    if name == "Studio":
        from app.studio.studio import Studio

        return Studio
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
