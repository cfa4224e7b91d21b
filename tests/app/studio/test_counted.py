"""Counts in readouts take the noun's number: "1 stroke", "2 strokes"."""

from __future__ import annotations

from app.studio.counted import counted


def test_one_is_singular_and_every_other_count_plural() -> None:
    assert counted(1, "stroke") == "1 stroke"
    assert [counted(n, "stroke") for n in (0, 2, 15)] == ["0 strokes", "2 strokes", "15 strokes"]
    assert counted(3, "vertex", plural="vertices") == "3 vertices"
