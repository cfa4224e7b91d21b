"""LED drawing plans as JSON-able dicts, JSON text and CSV of the timed tendon + LED commands.

Units: seconds, metres (SI), booleans for the LED. CSV columns: ``t_s, led,
q{module}_{tendon}_m...`` (module and tendon numbered from 1); ``led`` is 1 or 0, already
delayed by the plan's ``led_delay`` (the motors' lag) so the light follows the actual tip.
"""

from __future__ import annotations

import csv
import io
import json
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.paths import LedPathPlan, uniform_samples


def _finite(value: float | None) -> float | None:
    return None if value is None or not math.isfinite(value) else float(value)


def plan_to_dict(plan: LedPathPlan) -> dict[str, Any]:
    """The plan as plain JSON types (the ``POST /api/v1/paths/plan`` response)."""
    return {
        "times": plan.times.tolist(),
        "tendons": plan.tendons.tolist(),
        "led": plan.led.tolist(),
        "stroke_index": plan.stroke_index.tolist(),
        "tip_positions": plan.tip_positions.tolist(),
        "desired_positions": plan.desired_positions.tolist(),
        "axis": plan.axis.tolist(),
        "smoothness": plan.smoothness,
        "stepwise_smoothness": _finite(plan.stepwise_smoothness),
        "smoothness_ratio": _finite(plan.smoothness_ratio),
        "max_deviation": plan.max_deviation,
        "rms_deviation": plan.rms_deviation,
        "max_axis_error": plan.max_axis_error,
        "duration": plan.duration,
        "path_length": plan.path_length,
        "travel_length": plan.travel_length,
        "peak_tendon_speed": plan.timing.peak_tendon_speed,
        "peak_tendon_acceleration": plan.timing.peak_tendon_acceleration,
        "peak_tip_speed": plan.timing.peak_tip_speed,
        "ik_mode": plan.ik_mode,
        "solve_time": plan.solve_time,
        "reachable": plan.reachable,
        "out_of_reach": plan.out_of_reach.tolist(),
        "out_of_reach_positions": plan.out_of_reach_positions.tolist(),
        "led_delay": plan.led_delay,
    }


def plan_to_json(plan: LedPathPlan) -> str:
    """The plan as JSON text."""
    return json.dumps(plan_to_dict(plan))


def led_at(plan: LedPathPlan, t: NDArray[np.float64]) -> NDArray[np.bool_]:
    """LED state at times ``t`` (M,): on inside a segment whose two samples are on (so off
    before the start and from the end of the plan on)."""
    last = len(plan.times) - 1
    k = np.clip(np.searchsorted(plan.times, t, side="right") - 1, 0, last)
    nxt = np.minimum(k + 1, last)
    same = plan.stroke_index[k] == plan.stroke_index[nxt]
    return plan.led[k] & plan.led[nxt] & same & (nxt > k) & (t >= plan.times[0])


def timed_commands(
    plan: LedPathPlan, *, dt: float | None = None, led_delay: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """What to send: (t (M,), tendons (M, N, 3), led (M,)) at the plan's samples or every
    ``dt`` s, the LED switched ``led_delay`` s (default the plan's) after the path says."""
    delay = plan.led_delay if led_delay is None else led_delay
    if dt is None:
        t, q = plan.times, plan.tendons
    else:
        t, q = uniform_samples(plan.times, plan.tendons, dt=dt)
    return t, q, led_at(plan, t - delay)


def plan_to_csv(
    plan: LedPathPlan, *, dt: float | None = None, led_delay: float | None = None
) -> str:
    """CSV of the timed tendon and LED commands (one row per command)."""
    t, q, led = timed_commands(plan, dt=dt, led_delay=led_delay)
    n_modules = q.shape[1]
    header = ["t_s", "led"] + [
        f"q{i + 1}_{j + 1}_m" for i in range(n_modules) for j in range(q.shape[2])
    ]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    flat = q.reshape(len(t), -1)
    for k in range(len(t)):
        writer.writerow([f"{t[k]:.6f}", int(led[k]), *(f"{v:.9f}" for v in flat[k])])
    return buf.getvalue()
