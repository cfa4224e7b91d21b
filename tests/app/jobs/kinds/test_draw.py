"""Job kind "draw": text/SVG/strokes -> a plan result."""

from __future__ import annotations

import pytest

from app.jobs.kinds.draw import draw_job


def test_text_job_reports_progress_and_returns_a_plan() -> None:
    seen: list[float] = []
    result = draw_job({"text": "I", "height": 0.03, "mode": "stepwise"}, seen.append)
    assert seen[0] == 0.0 and seen[-1] == 1.0 and seen == sorted(seen)
    assert result["reachable"] and len(result["times"]) == len(result["led"])
    assert len(result["strokes"]) == 1


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({}, "exactly one of"),
        ({"text": "A", "svg": "<svg/>"}, "exactly one of"),
        ({"text": "A", "speed": 1}, "speed: Extra inputs are not permitted"),
        ({"text": "A", "height": -1}, "height"),
        ({"text": "A", "mode": "fast"}, "mode"),
        ({"svg": "<svg"}, "malformed SVG"),
        ({"text": "ü"}, "unsupported characters"),
    ],
)
def test_bad_params_are_rejected_with_clear_errors(params: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        draw_job(params, lambda _: None)
