"""Typed text -> single-stroke Hershey glyphs."""

from __future__ import annotations

import numpy as np
import pytest

from app.paths.text_strokes import TEXT_FONTS, TEXT_PRESETS, text_strokes, text_strokes_2d
from core import Robot
from core.paths import default_drawing_plane, reachable_region

pytestmark = pytest.mark.processes


def test_wpi_is_a_few_single_line_strokes_of_the_asked_height() -> None:
    strokes = text_strokes_2d(TEXT_PRESETS["WPI"], height=0.05)
    # One stroke per letter: the font's segments that meet are joined.
    assert len(strokes) == 3
    pts = np.vstack(strokes)
    assert np.ptp(pts[:, 1]) == pytest.approx(0.05)
    assert pts[:, 1].min() == pytest.approx(0.0)
    assert np.ptp(pts[:, 0]) > 2 * 0.05  # three letters side by side


def test_every_text_font_renders_letters() -> None:
    for font in TEXT_FONTS:
        assert text_strokes_2d("Ab", font=font), font


def test_newlines_start_lower_lines() -> None:
    one = np.vstack(text_strokes_2d("A", height=1.0))
    two = np.vstack(text_strokes_2d("A\nA", height=1.0))
    assert two[:, 1].min() == pytest.approx(one[:, 1].min() - 1.6)


@pytest.mark.parametrize(
    ("text", "font", "message"),
    [
        ("héllo", "futural", r"unsupported characters 'é'"),
        ("WPI", "nosuchfont", r"font: unknown font 'nosuchfont'"),
        ("   ", "futural", r"text: is empty"),
        ("x" * 201, "futural", r"at most 200 characters"),
    ],
)
def test_bad_text_gets_clear_errors(text: str, font: str, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        text_strokes_2d(text, font=font)


def test_text_on_the_plane_is_centred_in_reach(robot: Robot) -> None:
    plane = default_drawing_plane(robot)
    region = reachable_region(robot, plane)
    strokes = text_strokes("WPI", region, height=0.06)
    pts = np.vstack(strokes)
    np.testing.assert_allclose(plane.distance(pts), 0.0, atol=1e-12)
    assert np.ptp(plane.to_plane(pts)[:, 1]) == pytest.approx(0.06)
    assert region.contains(pts).all()
    fitted = np.vstack(text_strokes("WPI", region))
    assert np.ptp(plane.to_plane(fitted)[:, 1]) > 0.06  # fitting makes it as large as fits
    assert region.contains(fitted).all()
