"""Growths as downloads: the JSON answer of ``POST /grow`` or ``POST /plan`` as text, and a CSV
of its steps (one export for REST and the studio).

Units: metres (SI). CSV columns: ``step, stage_m, tip_error_m, path_error_m, clearance_m,
collides, q{module}_{tendon}_m...`` (module and tendon numbered from 1); ``clearance_m`` and
``collides`` are empty for a growth checked against no scene (``POST /grow``), and an infinite
clearance (no obstacle) is written ``inf``.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping
from typing import Any, Literal, TypeVar

import orjson
from pydantic import BaseModel

from core.robot import Robot

RequestT = TypeVar("RequestT", bound=BaseModel)


def growth_steps(result: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The steps of a ``POST /grow`` answer, or of the growth in a ``POST /plan`` answer."""
    growth = result.get("growth", result)
    return list(growth["steps"])


def growth_to_json(result: Mapping[str, Any]) -> str:
    """The answer as JSON text, as the API encodes it: a growth through its response model
    (``POST /grow``), a plan as it is (``POST /plan``)."""
    if "growth" in result:
        return orjson.dumps(result, option=orjson.OPT_SERIALIZE_NUMPY).decode()
    from app.schemas.grow import GrowResponse

    return GrowResponse.model_validate(result).model_dump_json(by_alias=True)


GrowthFormat = Literal["csv", "json"]
"""How a growth is exported: the CSV of its steps, or the JSON answer."""


def growth_export(result: Mapping[str, Any], file_format: GrowthFormat) -> str:
    """The growth ``result`` as :func:`growth_to_csv` or :func:`growth_to_json` writes it."""
    return growth_to_csv(result) if file_format == "csv" else growth_to_json(result)


def growth_to_csv(result: Mapping[str, Any]) -> str:
    """CSV of the growth's steps: stage, errors, clearance and tendons per step (m)."""
    steps = growth_steps(result)
    first = steps[0]["tendons"] if steps else []
    header = ["step", "stage_m", "tip_error_m", "path_error_m", "clearance_m", "collides"]
    header += [f"q{i + 1}_{j + 1}_m" for i, row in enumerate(first) for j in range(len(row))]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for k, step in enumerate(steps):
        clearance = step.get("clearance")
        collides = step.get("collides")
        writer.writerow(
            [
                k,
                f"{float(step['stage']):.9f}",
                f"{float(step['tip_error']):.9f}",
                f"{float(step['path_error']):.9f}",
                "" if clearance is None else f"{float(clearance):.9f}",
                "" if collides is None else int(bool(collides)),
                *(f"{float(v):.9f}" for row in step["tendons"] for v in row),
            ]
        )
    return buf.getvalue()


def service_csv(
    service: Callable[[Robot, RequestT], Mapping[str, Any]], robot: Robot, request: RequestT
) -> str:
    """``service(robot, request)`` (:func:`~app.grow.service.run_grow` or
    :func:`~app.grow.service.run_plan`) as :func:`growth_to_csv` (for a compute worker)."""
    return growth_to_csv(service(robot, request))
