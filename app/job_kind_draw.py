"""Job kind ``draw``: text, SVG or strokes -> a timed LED drawing plan (as JSON).

Params (JSON object)::

    {"text": "WPI", "font"?: "futural", "height"?: 0.08}       # or
    {"svg": "<svg ...>", "height"?: 0.1}                         # or
    {"strokes": [[[x, y, z], ...], ...]}                         # base frame, m
    + optional "tip_speed" (m/s), "spacing" (m), "mode" ("whole" | "stepwise"),
      "robot" (robot JSON, default the seed robot)

The result is :func:`app.led_exports.plan_to_dict` plus ``"strokes"`` (the strokes planned).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from app.led_exports import plan_to_dict
from app.svg_strokes import svg_strokes
from app.text_strokes import DEFAULT_FONT, text_strokes
from core import Robot, robot_from_dict
from core.drawing_plane import default_drawing_plane, reachable_region
from core.led_path_plan import DEFAULT_SPACING, plan_led_path

Progress = Callable[[float], None]
"""Called with the fraction done, 0..1."""

_KNOWN = {"text", "font", "height", "svg", "strokes", "tip_speed", "spacing", "mode", "robot"}


def draw_job(params: dict[str, Any], progress: Progress) -> dict[str, Any]:
    """Run a ``draw`` job.

    Raises:
        ValueError: unknown keys, not exactly one of text/svg/strokes, or any invalid value
            (the message names the field).
    """
    if not isinstance(params, dict):
        raise ValueError("params: expected a JSON object")
    unknown = set(params) - _KNOWN
    if unknown:
        raise ValueError(f"params: unknown keys {sorted(unknown)}")
    sources = [k for k in ("text", "svg", "strokes") if params.get(k) is not None]
    if len(sources) != 1:
        raise ValueError("params: give exactly one of 'text', 'svg' or 'strokes'")
    robot = robot_from_dict(params["robot"]) if params.get("robot") is not None else Robot()
    mode = params.get("mode", "whole")
    if mode not in ("whole", "stepwise"):
        raise ValueError(f"mode: must be 'whole' or 'stepwise', got {mode!r}")
    height = params.get("height")
    if height is not None and (
        isinstance(height, bool) or not isinstance(height, int | float) or not 0 < height <= 1
    ):
        raise ValueError(f"height: must be a number in (0, 1] m, got {height!r}")
    progress(0.0)
    plane = default_drawing_plane(robot)
    region = reachable_region(robot, plane)
    progress(0.2)
    if sources[0] == "text":
        strokes = text_strokes(
            str(params["text"]),
            region,
            height=height,
            font=str(params.get("font", DEFAULT_FONT)),
        )
    elif sources[0] == "svg":
        strokes = svg_strokes(str(params["svg"]), region, height=height)
    else:
        raw = params["strokes"]
        if not isinstance(raw, list):
            raise ValueError("strokes: expected a list of strokes")
        strokes = tuple(np.asarray(s, dtype=float) for s in raw)
    progress(0.3)
    plan = plan_led_path(
        robot,
        strokes,
        tip_speed=float(params.get("tip_speed", 0.02)),
        spacing=float(params.get("spacing", DEFAULT_SPACING)),
        plane=plane,
        mode=mode,
    )
    progress(1.0)
    return {**plan_to_dict(plan), "strokes": [np.asarray(s).tolist() for s in strokes]}
