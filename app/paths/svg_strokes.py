"""SVG -> strokes, parsed with svgelements (paths, lines, polylines, polygons, basic shapes and
their transforms). Curves and arcs are flattened into polylines; each subpath is one stroke.
Text elements and images are ignored (convert text to paths first)."""

from __future__ import annotations

import io
import math
import xml.etree.ElementTree as ET
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.paths import ReachableRegion, place_strokes

if TYPE_CHECKING:
    from svgelements import Path

MAX_SVG_BYTES = 2_000_000
MAX_SVG_STROKES = 500
"""Most strokes (subpaths) of one SVG; checked before any curve is flattened."""
MAX_SVG_SEGMENTS = 20_000
"""Most path segments (lines, curves, arcs) of one SVG; bounds the flattening work."""
CURVE_STEPS_PER_DIAGONAL = 400
"""Curves are flattened with chords of about 1/400 of the drawing's diagonal."""


def svg_strokes_2d(data: bytes | str) -> tuple[NDArray[np.float64], ...]:
    """Strokes (K_i, 2) of an SVG document in its user units, x right and y up.

    Raises:
        ValueError: too large, not well-formed XML, not SVG, or nothing drawable in it.
    """
    raw = data.encode() if isinstance(data, str) else bytes(data)
    if len(raw) > MAX_SVG_BYTES:
        raise InvalidInput("svg", f"at most {MAX_SVG_BYTES} bytes, got {len(raw)}")
    if not raw.strip():
        raise InvalidInput("svg", "the document is empty")
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise InvalidInput("svg", f"malformed SVG (not well-formed XML: {exc})") from None
    if not root.tag.endswith("svg"):
        raise InvalidInput("svg", f"malformed SVG (root element is <{root.tag}>, expected <svg>)")
    from svgelements import SVG, Path, Shape  # on first use: the server starts without it

    try:
        document = SVG.parse(io.BytesIO(raw))
        paths: list[Path] = []
        for element in document.elements():
            if isinstance(element, Shape) and not isinstance(element, Path | SVG):
                element = Path(element)
            if isinstance(element, Path):
                paths.extend(Path(sub) for sub in element.as_subpaths())
            if len(paths) > MAX_SVG_STROKES:
                raise InvalidInput(
                    "svg", f"at most {MAX_SVG_STROKES} paths (subpaths), got more than that"
                )
        segments = sum(len(p) for p in paths)
    except InvalidInput:
        raise
    except Exception as exc:  # svgelements raises many types on bad attributes
        raise InvalidInput("svg", f"malformed SVG ({type(exc).__name__}: {exc})") from None
    if segments > MAX_SVG_SEGMENTS:
        raise InvalidInput("svg", f"at most {MAX_SVG_SEGMENTS} path segments, got {segments}")
    strokes = _flatten(paths)
    if not strokes:
        raise InvalidInput("svg", "no drawable paths, lines, polylines or shapes found")
    if len(strokes) > MAX_SVG_STROKES:
        raise InvalidInput("svg", f"at most {MAX_SVG_STROKES} strokes, got {len(strokes)}")
    return tuple(strokes)


def _flatten(paths: list[Path]) -> list[NDArray[np.float64]]:
    from svgelements import Close, Line, Move

    boxes = [p.bbox() for p in paths]
    boxes = [b for b in boxes if b is not None]
    if not boxes:
        return []
    b = np.array(boxes, dtype=float)
    diagonal = math.hypot(b[:, 2].max() - b[:, 0].min(), b[:, 3].max() - b[:, 1].min())
    chord = diagonal / CURVE_STEPS_PER_DIAGONAL if diagonal > 0 else 1.0
    strokes: list[NDArray[np.float64]] = []
    for path in paths:
        pts: list[tuple[Any, Any]] = []
        for seg in path:
            if isinstance(seg, Move):
                if seg.end is not None:
                    pts = [(seg.end.x, seg.end.y)]
                continue
            if seg.start is None or seg.end is None:
                continue
            if isinstance(seg, Line | Close):
                pts.append((seg.end.x, seg.end.y))
                continue
            length = float(seg.length())
            steps = max(2, min(1000, math.ceil(length / chord)))
            for t in np.linspace(0.0, 1.0, steps + 1)[1:]:
                p = seg.point(float(t))
                pts.append((p.x, p.y))
        arr = np.array(pts, dtype=float).reshape(-1, 2)
        if len(arr) and np.all(np.isfinite(arr)):
            arr[:, 1] = -arr[:, 1]  # SVG y points down
            keep = np.ones(len(arr), dtype=bool)
            keep[1:] = np.any(np.diff(arr, axis=0) != 0, axis=1)
            arr = arr[keep]
            if len(arr) >= 2:
                strokes.append(arr)
    return strokes


def svg_strokes(
    data: bytes | str,
    region: ReachableRegion,
    *,
    height: float | None = None,
    margin: float = 0.05,
) -> tuple[NDArray[np.float64], ...]:
    """Strokes (K_i, 3) of an SVG on the region's plane, robot base frame (m), centred in the
    largest reachable rectangle.

    Args:
        data: The SVG document.
        region: Reachable region of the drawing plane.
        height: Height of the drawing (m); default the largest that fits.
        margin: Fraction of the rectangle kept free on each side when fitting.
    """
    strokes = svg_strokes_2d(data)
    scale = None
    if height is not None:
        if not (math.isfinite(height) and height > 0):
            raise InvalidInput("height", f"must be a finite number > 0, got {height}")
        pts = np.vstack(strokes)
        extent = float(pts[:, 1].max() - pts[:, 1].min())
        scale = height / extent if extent > 0 else 1.0
    return place_strokes(region, strokes, scale=scale, margin=margin)
