"""Typed text -> single-stroke (engraving) glyph strokes, from the Hershey fonts.

Glyph data comes from the ``Hershey-Fonts`` package (MIT licence; the Hershey font data itself is
free to use with attribution to A. V. Hershey, U.S. National Bureau of Standards). Hershey
glyphs are built of straight line segments, one polyline per pen-down stroke, which is exactly
what an LED drawing needs.
"""

from __future__ import annotations

import functools

import numpy as np
from HersheyFonts import HersheyFonts
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.paths import ReachableRegion, join_connected_strokes, place_strokes

DEFAULT_FONT = "futural"
"""Hershey "Futura light": a clean single-stroke sans serif."""

TEXT_PRESETS: dict[str, str] = {"WPI": "WPI"}
"""Named texts offered in the UI (the paper's Fig. 8E letters)."""

MAX_TEXT_LENGTH = 200

# Symbol fonts have no letters where a user expects them; keep the ones that render text.
TEXT_FONTS: tuple[str, ...] = (
    "futural",
    "futuram",
    "rowmans",
    "rowmand",
    "rowmant",
    "scripts",
    "scriptc",
    "cursive",
    "timesr",
    "timesrb",
    "timesi",
    "timesib",
    "gothiceng",
    "gothicger",
    "gothicita",
    "greek",
    "cyrillic",
)


@functools.lru_cache(maxsize=len(TEXT_FONTS))
def _font(name: str) -> HersheyFonts:
    font = HersheyFonts()
    font.load_default_font(name)
    return font


def text_strokes_2d(
    text: str, *, height: float = 1.0, font: str = DEFAULT_FONT, line_spacing: float = 1.6
) -> tuple[NDArray[np.float64], ...]:
    """Strokes (K_i, 2) of ``text``, x right and y up, cap height ``height``.

    The first line's baseline is y = 0 and its first glyph starts at x = 0; further lines
    (separated by newlines) go down by ``line_spacing * height``.

    Args:
        text: The text; printable ASCII (and newlines) as far as the font has glyphs.
        height: Cap height (baseline to top of capitals), in the output unit (e.g. m).
        font: A Hershey font name from :data:`TEXT_FONTS`.
        line_spacing: Baseline-to-baseline distance in cap heights.

    Raises:
        ValueError: unknown font, empty text, text too long, characters the font lacks, or a
            bad height.
    """
    if font not in TEXT_FONTS:
        raise InvalidInput("font", f"unknown font {font!r}; choose one of {', '.join(TEXT_FONTS)}")
    if not isinstance(text, str):
        raise InvalidInput("text", f"expected a string, got {type(text).__name__}")
    if len(text) > MAX_TEXT_LENGTH:
        raise InvalidInput("text", f"at most {MAX_TEXT_LENGTH} characters, got {len(text)}")
    if not text.strip():
        raise InvalidInput("text", "is empty (nothing to draw)")
    if not (np.isfinite(height) and height > 0):
        raise InvalidInput("height", f"must be a finite number > 0, got {height}")
    hf = _font(font)
    glyphs = hf.all_glyphs
    missing = sorted({c for c in text if c != "\n" and c not in glyphs})
    if missing:
        shown = ", ".join(repr(c) for c in missing[:10])
        raise InvalidInput(
            "text", f"unsupported characters {shown} for font {font!r} (printable ASCII only)"
        )
    opts = hf.render_options
    cap, base = float(opts["cap_line"]), float(opts["base_line"])
    scale = height / (base - cap)
    out: list[NDArray[np.float64]] = []
    for row, line in enumerate(text.split("\n")):
        line_strokes: list[NDArray[np.float64]] = []
        y0 = -row * line_spacing * height
        for stroke in hf.strokes_for_text(line):
            pts = np.asarray(stroke, dtype=float).reshape(-1, 2)
            if len(pts) == 0:
                continue
            xy = np.column_stack([pts[:, 0] * scale, y0 + (base - pts[:, 1]) * scale])
            line_strokes.append(xy)
        out.extend(join_connected_strokes(line_strokes, tolerance=1e-9 * height))
    if not out:
        raise InvalidInput("text", "has no visible strokes")
    return tuple(out)


def text_strokes(
    text: str,
    region: ReachableRegion,
    *,
    height: float | None = None,
    font: str = DEFAULT_FONT,
    margin: float = 0.05,
) -> tuple[NDArray[np.float64], ...]:
    """Strokes (K_i, 3) of ``text`` on the region's plane, robot base frame (m).

    Args:
        text: The text.
        region: Reachable region of the drawing plane; the text is centred in its largest
            reachable rectangle.
        height: Cap height (m); default the largest that fits the reachable rectangle.
        font: A Hershey font name.
        margin: Fraction of the rectangle kept free on each side when fitting.
    """
    strokes = text_strokes_2d(text, height=1.0, font=font)
    return place_strokes(region, strokes, scale=height, margin=margin)
