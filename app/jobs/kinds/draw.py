"""Job kind ``draw``: text, SVG or strokes -> a timed LED drawing plan (as JSON).

Params (JSON object)::

    {"text": "WPI", "font"?: "futural", "height"?: 0.08}       # or
    {"svg": "<svg ...>", "height"?: 0.1}                         # or
    {"strokes": [[[x, y, z], ...], ...]}                         # base frame, m
    + optional "tip_speed" (m/s), "spacing" (m), "mode" ("whole" | "stepwise"),
      "robot" (robot JSON, default the paper's arm)

The result is :func:`app.paths.exports.plan_to_dict` plus ``"strokes"`` (the strokes planned).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from app.jobs.kind import Progress, single_step_kind
from app.scenes import job_robot
from app.schemas.base import validated
from app.schemas.paths import DrawJobParams
from core.paths import default_drawing_plane, plan_led_path

"""Called with the fraction done, 0..1."""


def draw_job(params: dict[str, Any], progress: Progress) -> dict[str, Any]:
    """Run a ``draw`` job.

    Raises:
        InvalidInput: params that do not fit :class:`DrawJobParams`, or strokes the arm cannot
            draw (the field is named).
    """
    # The LED-path code (fonts, SVG parsing, scipy) is imported by the first draw job only, so
    # every other job and CLI run starts without it.
    from app.paths import plan_to_dict, svg_strokes, text_strokes
    from app.paths.regions import stored_reachable_region

    request = validated(DrawJobParams, params)
    robot = job_robot(request.robot)
    progress(0.0)
    plane = default_drawing_plane(robot)
    region = stored_reachable_region(robot, plane)
    progress(0.2)
    if request.text is not None:
        strokes = text_strokes(request.text, region, height=request.height, font=request.font)
    elif request.svg is not None:
        strokes = svg_strokes(request.svg, region, height=request.height)
    else:
        strokes = tuple(np.asarray(s, dtype=float) for s in request.strokes or ())
    progress(0.3)
    plan = plan_led_path(
        robot,
        strokes,
        tip_speed=request.tip_speed,
        spacing=request.spacing,
        plane=plane,
        mode=request.mode,
    )
    progress(1.0)
    return {**plan_to_dict(plan), "strokes": [np.asarray(s).tolist() for s in strokes]}


DRAW = single_step_kind(
    name="draw",
    description="Plan an LED drawing (text, SVG or strokes) into a timed tendon + LED "
    "trajectory; the result is what POST /paths/plan returns.",
    run=draw_job,
    params_model=DrawJobParams,
)
