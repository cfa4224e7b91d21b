"""Error responses: 422 bodies that name the field and the limit, and helpers to raise them."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NoReturn

from fastapi import HTTPException, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.schemas.base import field_path
from core.errors import InvalidInput


def invalid(loc: Sequence[str | int], message: str, *, kind: str = "value_error") -> NoReturn:
    """Raise a 422 for ``loc`` (e.g. ``("body", "initial_tendons")``) with ``message``."""
    raise RequestValidationError([{"loc": tuple(loc), "msg": message, "type": kind}])


def motion_refused(exc: Exception) -> NoReturn:
    """Raise a 409 whose ``detail`` is why a motion was refused (e.g. the e-stop message)."""
    raise HTTPException(status_code=409, detail=str(exc))


def invalid_input(
    exc: InvalidInput,
    *,
    known: Sequence[str] | None = None,
    default: str | None = None,
    under: Sequence[str | int] = ("body",),
) -> NoReturn:
    """Raise a 422 for a core :class:`InvalidInput`, located by its ``field``.

    Args:
        exc: The error; its ``root`` (top-level field name) locates it.
        known: Body fields the error may name; an error naming another field (an internal
            one) is reported under ``default``. None: any field is reported as named.
        default: Where errors naming no known field go.
        under: The location prefix (``("body",)``, or ``("body", "plane")`` for a nested model).
    """
    if known is not None and exc.root not in known:
        invalid((*under, default or exc.root), str(exc))
    invalid((*under, *field_parts(exc.field)), exc.message)


def field_parts(field: str) -> list[str | int]:
    """``"targets[3].position"`` -> ``["targets", 3, "position"]`` (a 422 ``loc``)."""
    parts: list[str | int] = []
    for name in field.split("."):
        head, *indices = name.replace("]", "").split("[")
        if head:
            parts.append(head.strip())
        parts.extend(int(i) if i.isdigit() else i for i in indices)
    return parts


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
    content_type = request.headers.get("content-type", "")
    if "json" not in content_type and any(tuple(e["loc"]) == ("body",) for e in errors):
        message += (
            f" (the body was sent as {content_type or 'no content type'}: send JSON with "
            "'Content-Type: application/json', e.g. curl -H 'content-type: application/json')"
        )
    return JSONResponse(
        status_code=422,
        content=jsonable_encoder({"detail": errors, "message": message}),
    )


async def database_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """503 with one line when the job database cannot be read or written (read-only, full,
    removed, locked for too long)."""
    message = f"job database unavailable: {exc}"
    return JSONResponse(status_code=503, content={"detail": message, "message": message})


async def http_error_handler(request: Request, exc: Exception) -> JSONResponse:
    """Any HTTP error (404, 409, 401, 503, ...) with its ``detail`` plus one readable
    ``message``, as the 422s have."""
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail
    message = detail if isinstance(detail, str) else "; ".join(map(str, detail or ()))
    return JSONResponse(
        status_code=exc.status_code,
        content={"detail": detail, "message": message or str(exc.status_code)},
        headers=getattr(exc, "headers", None),
    )
