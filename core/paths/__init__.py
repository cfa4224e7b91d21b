"""LED paths: strokes, resampling, the drawing plane, time scaling and the LED trajectory plan."""

from core.paths.drawing_plane import (
    DrawingPlane,
    ReachableRegion,
    default_drawing_plane,
    place_strokes,
    reachable_region,
)
from core.paths.led_plan import DEFAULT_SPACING, LedPathPlan, plan_led_path, tip_positions
from core.paths.stroke_resample import resample_stroke, resample_strokes
from core.paths.strokes import (
    check_strokes,
    distances_to_strokes,
    join_connected_strokes,
    self_crossings,
    stroke_length,
    strokes_bounds,
)
from core.paths.timing import time_parametrize, uniform_samples

__all__ = [
    "DEFAULT_SPACING",
    "DrawingPlane",
    "LedPathPlan",
    "ReachableRegion",
    "check_strokes",
    "default_drawing_plane",
    "distances_to_strokes",
    "join_connected_strokes",
    "place_strokes",
    "plan_led_path",
    "reachable_region",
    "resample_stroke",
    "resample_strokes",
    "self_crossings",
    "stroke_length",
    "strokes_bounds",
    "time_parametrize",
    "tip_positions",
    "uniform_samples",
]
