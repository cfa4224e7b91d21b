"""Counts in readouts with their noun in the right number: "1 stroke", "3 strokes"."""

from __future__ import annotations


def counted(count: int, noun: str, *, plural: str | None = None) -> str:
    """``count`` and ``noun``, plural (``plural``, default ``noun + "s"``) unless exactly 1."""
    return f"{count} {noun if count == 1 else plural or noun + 's'}"
