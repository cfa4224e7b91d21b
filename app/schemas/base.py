"""Shared pieces of the JSON contract: strict models, finite numbers, vectors, tendon arrays and
the limits every route and job kind enforces (SI units)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from core.errors import InvalidInput

MAX_TARGETS = 10_000
"""Most targets in one trajectory, batch or sweep."""

MAX_MODULES = 64

FiniteFloat = Annotated[float, Field(allow_inf_nan=False)]
Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-100.0, le=100.0)]
Vector3 = Annotated[list[Coordinate], Field(min_length=3, max_length=3)]
MatrixEntry = Annotated[float, Field(allow_inf_nan=False, ge=-1.5, le=1.5)]
Matrix3 = Annotated[
    list[Annotated[list[MatrixEntry], Field(min_length=3, max_length=3)]],
    Field(min_length=3, max_length=3),
]
TendonRow = Annotated[
    list[FiniteFloat],
    Field(min_length=3, max_length=3, description="Tendon extensions l1, l2, l3 of a module (m)."),
]
Tendons = Annotated[
    list[TendonRow],
    Field(
        min_length=1,
        max_length=MAX_MODULES,
        description="Tendon extensions beyond L0 per module, base to tip, shape (N, 3) (m).",
    ),
]
Method = Literal["dls", "dls_fixed", "cost1", "cost2", "cost3"]
Status = Literal["converged", "unreachable", "failed"]

METHOD_DESCRIPTION = (
    "IK method: 'dls' (damped least squares, Chiaverini variable damping), 'dls_fixed' "
    "(fixed damping), 'cost1' (weighted pose error), 'cost2' (curvature, pose equality), "
    "'cost3' (smallest tendon change, pose equality; the paper's choice)."
)


class StrictModel(BaseModel):
    """Rejects unknown fields so typos fail loudly."""

    model_config = ConfigDict(extra="forbid")


class ErrorMessage(BaseModel):
    """An error that is not a validation error."""

    detail: str = Field(description="What went wrong.")
    message: str = Field(description="The same, as one readable line (as in 422 bodies).")


def field_path(loc: Sequence[Any]) -> str:
    """``("body", "targets", 3, "position")`` -> ``"targets[3].position"``."""
    # Only the leading location kind is dropped: a body field may itself be named "path".
    parts = list(loc[1:]) if loc and loc[0] in ("body", "query", "path") else list(loc)
    text = ""
    for p in parts:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else str(p))
    return text or ".".join(str(p) for p in loc)


ModelT = TypeVar("ModelT", bound=BaseModel)


def validated(model: type[ModelT], data: Any) -> ModelT:
    """``data`` checked against ``model``, for callers outside FastAPI (jobs, CLI).

    Raises:
        InvalidInput: the first problem, naming its field (``"path[0].curvature"``); the
            message counts any others.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0]
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise InvalidInput(
            field_path(("body", *first["loc"])) or "params", first["msg"] + more
        ) from None
