"""LED paths for the studio, REST and jobs: text and SVG to strokes, plan exports, LED playback.

Modules:
    text_strokes, svg_strokes: typed text (Hershey fonts) and SVG to strokes.
    drawing_canvas, canvas_plane: the LED canvas a drawing maps onto, and a scene's canvas as
        the drawing plane (base frame).
    regions, reach_map: the plane's reachable region (sampled once per machine) and its heat map.
    plan_refused: why an LED Plan planned nothing (one error for the GUI and REST).
    exports: plans as dicts, JSON and CSV.
    playback: an LED plan's playback, tendons plus LED switching (it pulls in the control loop
        and the devices: imported from its module, so schemas, jobs and the CLI start without).
"""

from app.paths.exports import led_at, plan_to_csv, plan_to_dict, plan_to_json, timed_commands
from app.paths.svg_strokes import MAX_SVG_BYTES, svg_strokes, svg_strokes_2d
from app.paths.text_strokes import (
    DEFAULT_FONT,
    MAX_TEXT_LENGTH,
    TEXT_FONTS,
    TEXT_PRESETS,
    text_strokes,
    text_strokes_2d,
)

__all__ = [
    "DEFAULT_FONT",
    "MAX_SVG_BYTES",
    "MAX_TEXT_LENGTH",
    "TEXT_FONTS",
    "TEXT_PRESETS",
    "led_at",
    "plan_to_csv",
    "plan_to_dict",
    "plan_to_json",
    "svg_strokes",
    "svg_strokes_2d",
    "text_strokes",
    "text_strokes_2d",
    "timed_commands",
]
