"""Error responses: 422 bodies that name the field and the limit, and helpers to raise them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NoReturn

from fastapi import Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse


def field_path(loc: Sequence[Any]) -> str:
    """``("body", "targets", 3, "position")`` -> ``"targets[3].position"``."""
    # Only the leading location kind is dropped: a body field may itself be named "path".
    parts = list(loc[1:]) if loc and loc[0] in ("body", "query", "path") else list(loc)
    text = ""
    for p in parts:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else str(p))
    return text or ".".join(str(p) for p in loc)


def invalid(loc: Sequence[str | int], message: str, *, kind: str = "value_error") -> NoReturn:
    """Raise a 422 for ``loc`` (e.g. ``("body", "initial_tendons")``) with ``message``."""
    raise RequestValidationError([{"loc": tuple(loc), "msg": message, "type": kind}])


def _compact(error: dict[str, Any]) -> dict[str, Any]:
    # The offending input can be megabytes (10,000 targets); the location says enough.
    out = {k: v for k, v in error.items() if k in ("loc", "msg", "type", "ctx")}
    if "ctx" in out:
        out["ctx"] = {k: str(v) for k, v in out["ctx"].items()}
    return out


def _line(error: dict[str, Any]) -> str:
    path, msg = field_path(error["loc"]), str(error["msg"])
    # Messages from core already start with the field ("tendons[0][1] = ... is outside ..."):
    # keep them, under the parent path ("params.").
    if msg.startswith(path):
        return msg
    parent, _, last = path.rpartition(".")
    if last and msg.startswith(last.split("[")[0]):
        return f"{parent}.{msg}" if parent else msg
    return f"{path}: {msg}"


async def validation_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """422 with FastAPI's ``detail`` list plus one readable ``message``."""
    assert isinstance(exc, RequestValidationError)
    errors = [_compact(dict(e)) for e in exc.errors()]
    first = errors[:3]
    message = "; ".join(_line(e) for e in first)
    if len(errors) > len(first):
        message += f"; and {len(errors) - len(first)} more"
    return JSONResponse(
        status_code=422,
        content=jsonable_encoder({"detail": errors, "message": message}),
    )
