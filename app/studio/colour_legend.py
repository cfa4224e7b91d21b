"""The studio's "Colour key" folder: what every colour of the 3D view means, with units."""

from __future__ import annotations

from app.studio.panels.grow import TRACE_COLOURS

_TRACE_NAMES = {
    (214, 39, 40): "red",
    (44, 160, 44): "green",
    (31, 119, 180): "blue",
    (148, 103, 189): "purple",
    (255, 127, 14): "orange",
}


def _traces() -> str:
    names = [_TRACE_NAMES.get(c, str(c)) for c in TRACE_COLOURS[:3]]
    return ", ".join(f"P{i + 1} {n}" for i, n in enumerate(names))


COLOUR_LEGEND = f"""| In the 3D view | means |
|---|---|
| blue-grey arm | the arm as **measured** (the device's tendons) |
| orange see-through arm | the **plan** (ghost), drawn only where it is > 1 mm of tendon apart |
| tendon lines | colour by tendon or module: see **Tendons → Colour by** |
| target sphere | green reachable · orange out of reach · red obstacle ahead · grey e-stop |
| black line | a growth's desired path (world, m) |
| {_traces()} lines | module tips P1…Pn over a growth (world, m) |
| gold sphere | the growth goal (Grow to shape → Goal, mm, world) |
| see-through cyan, pink clouds | tips reachable past the first, second wall (Grow to shape) |
| red segments, red boxes | the measured arm touching an obstacle, and that obstacle |
| pale blue square | the LED drawing plane; dark lines strokes; red dots out of reach |
| magenta glow | the LED trail: where the measured tip went with the LED on |
| yellow sphere | the motion-capture tip (Feedback) |
| grid | 50 mm cells, 250 mm sections; the **g** arrow is gravity |
"""
"""Markdown table of the 3D view's colours."""
