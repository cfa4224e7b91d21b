"""LED drawing plans as JSON-able dicts (and back), JSON text and CSV of the timed tendon + LED
commands.

Units: seconds, metres (SI), booleans for the LED. CSV columns: ``t_s, led,
q{module}_{tendon}_m...`` (module and tendon numbered from 1); ``led`` is 1 or 0, already
delayed by the plan's ``led_delay`` (the motors' lag) so the light follows the actual tip.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.paths import LedPathPlan, uniform_samples
from core.paths.timing import PathTiming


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
        "tip_axes": plan.tip_axes.tolist(),
        "desired_positions": plan.desired_positions.tolist(),
        "axis": plan.axis.tolist(),
        "deviations": plan.deviations.tolist(),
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


def plan_from_dict(data: Mapping[str, Any], *, field: str = "plan") -> LedPathPlan:
    """The plan :func:`plan_to_dict` gave (e.g. kept in a saved studio session).

    Raises:
        InvalidInput: a key is missing or an array has the wrong shape (the field is named,
            under ``field``).
    """

    def array(key: str, dtype: Any, shape: tuple[int | None, ...]) -> NDArray[Any]:
        if key not in data:
            raise InvalidInput(f"{field}.{key}", "missing")
        try:
            value = np.asarray(data[key], dtype=dtype)
        except (TypeError, ValueError) as exc:
            raise InvalidInput(f"{field}.{key}", f"not an array of numbers ({exc})") from None
        if value.size == 0 and len(shape) > 1:
            value = value.reshape(0, *(n or 0 for n in shape[1:]))
        if value.ndim != len(shape) or any(
            n is not None and n != m for n, m in zip(shape, value.shape, strict=True)
        ):
            raise InvalidInput(f"{field}.{key}", f"expected shape {shape}, got {value.shape}")
        return value

    def number(key: str, *, optional: bool = False) -> Any:
        value = data.get(key)
        if value is None and optional and key in data:
            return None
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise InvalidInput(f"{field}.{key}", "expected a number")
        return float(value)

    times = array("times", float, (None,))
    k = len(times)
    tendons = array("tendons", float, (k, None, 3))
    ik_mode = data.get("ik_mode")
    if ik_mode not in ("whole", "stepwise"):
        raise InvalidInput(f"{field}.ik_mode", "expected 'whole' or 'stepwise'")
    return LedPathPlan(
        times=times,
        tendons=tendons,
        led=array("led", bool, (k,)),
        stroke_index=array("stroke_index", np.int64, (k,)),
        desired_positions=array("desired_positions", float, (k, 3)),
        tip_positions=array("tip_positions", float, (k, 3)),
        tip_axes=array("tip_axes", float, (k, 3)),
        axis=array("axis", float, (3,)),
        deviations=array("deviations", float, (None,)),
        max_deviation=number("max_deviation"),
        rms_deviation=number("rms_deviation"),
        max_axis_error=number("max_axis_error"),
        smoothness=number("smoothness"),
        stepwise_smoothness=number("stepwise_smoothness", optional=True),
        smoothness_ratio=number("smoothness_ratio", optional=True),
        duration=number("duration"),
        timing=PathTiming(
            times=times,
            duration=number("duration"),
            peak_tendon_speed=number("peak_tendon_speed"),
            peak_tendon_acceleration=number("peak_tendon_acceleration"),
            peak_tip_speed=number("peak_tip_speed"),
        ),
        ik_mode=ik_mode,
        solve_time=number("solve_time"),
        out_of_reach=array("out_of_reach", np.int64, (None,)),
        out_of_reach_positions=array("out_of_reach_positions", float, (None, 3)),
        path_length=number("path_length"),
        travel_length=number("travel_length"),
        led_delay=number("led_delay"),
    )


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
