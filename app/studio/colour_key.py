"""One colour per tendon, shared by the tendon chart and the 3D tendons.

The user picks what the hue means: the tendon index j (red, blue, green; the same for every
module) or the module i (one hue per module). The other index shades the hue (lighter further
along), so every one of the 3N lines has its own colour and the chart's legend names it.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import NDArray

ColourKey = Literal["tendon", "module"]
"""What a tendon's hue stands for."""

COLOUR_KEY_LABELS: dict[str, ColourKey] = {"Tendon": "tendon", "Module": "module"}
"""GUI label -> colour key."""

TENDON_HUES = np.array([[214, 39, 40], [31, 119, 180], [44, 160, 44]], dtype=np.float64)
"""Hue per tendon index j (red, blue, green)."""

MODULE_HUES = np.array(
    [[148, 103, 189], [255, 127, 14], [23, 190, 207], [140, 86, 75], [227, 119, 194]],
    dtype=np.float64,
)
"""Hue per module index i (purple, orange, cyan, brown, pink; repeated past five)."""

_MAX_LIGHTEN = 0.55
"""How far toward white the last shade goes (0 = the hue, 1 = white)."""


def _shade(hue: NDArray[np.float64], index: int, count: int) -> NDArray[np.float64]:
    amount = _MAX_LIGHTEN * index / max(count - 1, 1)
    return hue + (255.0 - hue) * amount


def tendon_colours(n_modules: int, key: ColourKey) -> NDArray[np.uint8]:
    """RGB colour (3N, 3) of tendon k = 3 i + j (module i, tendon j) under ``key``."""
    colours = []
    for i in range(n_modules):
        for j in range(3):
            if key == "tendon":
                colours.append(_shade(TENDON_HUES[j], i, n_modules))
            else:
                colours.append(_shade(MODULE_HUES[i % len(MODULE_HUES)], j, 3))
    return np.rint(np.array(colours)).astype(np.uint8)


def hex_colour(rgb: NDArray[np.uint8]) -> str:
    """``#rrggbb`` of one RGB colour (3,)."""
    r, g, b = (int(v) for v in rgb)
    return f"#{r:02x}{g:02x}{b:02x}"


def tendon_name(k: int) -> str:
    """Legend name of tendon k = 3 i + j: "m{i+1} t{j+1}" (module, tendon; 1-based)."""
    return f"m{k // 3 + 1} t{k % 3 + 1}"


def key_description(n_modules: int, key: ColourKey) -> str:
    """One markdown line saying what the colours mean (for the chart and the 3D tendons)."""
    if key == "tendon":
        return (
            "**Colour = tendon** (same in the chart and the 3D arm): t1 red, t2 blue, t3 "
            f"green; lighter = further from the base (m1 … m{n_modules})."
        )
    names = ("purple", "orange", "cyan", "brown", "pink")
    hues = ", ".join(f"m{i + 1} {names[i % len(names)]}" for i in range(n_modules))
    return f"**Colour = module** (same in the chart and the 3D arm): {hues}; lighter = t1 → t3."
