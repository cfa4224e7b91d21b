"""``python -m app serve`` keeps the studio's work beside its database: after a restart the
scene, strokes, LED plan and curve waypoints are back (``GET /api/v1/studio/work``)."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import pytest
from origami_testing import served_url, serving, wait_for

from app.resources import work_file
from app.schemas.studio_work import parse_work

pytestmark = pytest.mark.processes


def _work(client: httpx.Client) -> dict[str, Any] | None:
    try:
        answer = client.get("/api/v1/studio/work")
    except httpx.TransportError:  # not listening yet
        return None
    return answer.json() if answer.status_code == 200 else None


@contextmanager
def _server(command: list[str], tmp_path: Path) -> Iterator[httpx.Client]:
    """The server running ``command``, its studio up; Ctrl-C'd on exit."""
    with (
        serving(command, tmp_path) as (_, out, _err),
        httpx.Client(base_url=served_url(out), timeout=120) as client,
    ):
        wait_for(lambda: _work(client), timeout=240, poll=0.2, what="the studio's work")
        yield client


def _without_time(work: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in work.items() if k != "saved_at"}


def test_the_work_is_back_after_a_restart(tmp_path: Path) -> None:
    db = tmp_path / "jobs.db"
    command = [sys.executable, "-m", "app", "serve", "--port", "0", "--db", str(db)]
    kept = work_file(db)
    with _server(command, tmp_path) as client:
        drawing = {"strokes": [[[0.2, 0.3], [0.8, 0.3], [0.5, 0.8]]], "aspect": 1.0}
        assert client.post("/api/v1/drawings", json=drawing).status_code == 200
        work = wait_for(
            lambda: (w := _work(client)) is not None and w["led"]["strokes"] and w,
            what="the drawing in the studio",
        )
        assert work["led"]["source"] == "the drawing page"
        led = client.get("/api/v1/studio/state").json()["led_drawing"]
        settings = {k: led[k] for k in ("tip_speed", "plane", "initial_tendons")}  # not canvas
        plan = client.post(
            "/api/v1/paths/plan", json={"strokes": work["led"]["strokes"], **settings}
        )
        assert plan.status_code == 200 and plan.json()["reachable"]
        work["led"]["plan"] = plan.json()
        work["scene"] = "wall_one_hole"
        work["curve"]["waypoints"] = [[0.02, 0.0, 0.2], [0.05, 0.01, 0.3]]
        loaded = client.put("/api/v1/studio/work", json=work)
        assert loaded.status_code == 200, loaded.text
        made = _work(client)
        assert made is not None and made["scene"] == "wall_one_hole"
        assert made["led"]["plan"]["tendons"] == work["led"]["plan"]["tendons"]
        wait_for(
            lambda: (
                kept.exists()
                and parse_work(kept.read_bytes()).model_dump(mode="json", exclude={"saved_at"})
                == _without_time(made)
            ),
            timeout=60,
            what="the work kept beside the database",
        )
    with _server(command, tmp_path) as client:
        back = _work(client)
        assert back is not None
        assert _without_time(back) == _without_time(made)
        assert back["led"]["strokes"] == work["led"]["strokes"]
        assert back["curve"]["waypoints"] == work["curve"]["waypoints"]
        bad = {**back, "led": {**back["led"], "tip_speed_mm_s": 0}}
        refused = client.put("/api/v1/studio/work", json=bad)
        assert refused.status_code == 422 and "led.tip_speed_mm_s" in refused.json()["message"]
