"""SVG -> strokes with svgelements."""

from __future__ import annotations

import numpy as np
import pytest

from app.paths.svg_strokes import svg_strokes, svg_strokes_2d
from core import Robot
from core.paths import default_drawing_plane, reachable_region

pytestmark = pytest.mark.processes

SVG = """<svg xmlns="http://www.w3.org/2000/svg" width="100" height="60" viewBox="0 0 100 60">
  <g transform="translate(10, 5)">
    <path d="M0 0 L10 0 L10 10"/>
    <polyline points="20,0 25,5 30,0" fill="none"/>
    <line x1="40" y1="0" x2="40" y2="20"/>
    <circle cx="70" cy="20" r="10"/>
  </g>
</svg>"""


def test_paths_lines_polylines_and_shapes_become_strokes_with_transforms() -> None:
    strokes = svg_strokes_2d(SVG)
    assert len(strokes) == 4
    path, poly, line, circle = strokes
    # translate(10, 5) applied; y flipped (SVG y points down).
    np.testing.assert_allclose(path, [[10, -5], [20, -5], [20, -15]])
    np.testing.assert_allclose(poly, [[30, -5], [35, -10], [40, -5]])
    np.testing.assert_allclose(line, [[50, -5], [50, -25]])
    radius = np.linalg.norm(circle - [80, -25], axis=1)
    np.testing.assert_allclose(radius, 10, rtol=1e-6)
    assert len(circle) > 20  # curves are flattened finely


def test_svg_bytes_are_accepted_and_placed_on_the_plane(robot: Robot) -> None:
    region = reachable_region(robot, default_drawing_plane(robot))
    strokes = svg_strokes(SVG.encode(), region, height=0.05)
    pts = np.vstack(strokes)
    assert np.ptp(region.plane.to_plane(pts)[:, 1]) == pytest.approx(0.05)
    assert region.contains(pts).all()


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ("<svg><path d='M 0 0 L", "malformed SVG"),
        ("<html><body/></html>", "root element is <html>"),
        ("", "empty"),
        ('<svg xmlns="http://www.w3.org/2000/svg"><text>hi</text></svg>', "no drawable"),
    ],
)
def test_bad_svg_gets_clear_errors(data: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        svg_strokes_2d(data)
