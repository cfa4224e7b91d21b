"""Job kind ``grow``: grow-to-shape along a path of arcs or a centreline (``points``, fitted with
arcs first); params and result are those of ``POST /api/v1/grow`` (plus an optional ``robot``)."""

from __future__ import annotations

from typing import Any

from app.grow.exports import growth_to_csv
from app.grow.service import run_grow
from app.jobs.kind import Progress, single_step_kind
from app.scenes import job_robot
from app.schemas.base import validated
from app.schemas.grow import GrowJobParams


def grow_job(params: dict[str, Any], progress: Progress) -> dict[str, Any]:
    """Run a ``grow`` job; the result is the ``POST /grow`` response.

    Raises:
        InvalidInput: params that do not fit :class:`GrowJobParams` or a path the arm cannot
            grow along (the field is named).
    """
    request = validated(GrowJobParams, params)
    progress(0.0)
    result = run_grow(job_robot(request.robot), request)
    progress(1.0)
    return result


GROW = single_step_kind(
    name="grow",
    description="Grow-to-shape along a path of arcs or a centreline's points (the result is "
    "POST /grow's).",
    run=grow_job,
    params_model=GrowJobParams,
    to_csv=growth_to_csv,
)
