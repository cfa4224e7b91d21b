"""Sessions and exports in a real browser: "Save session…" downloads the work at once and the
file loads back through "Load session…"; growth, curve-growth and LED-command exports download
at once too, with the content the REST API answers for the same request.

Headless Chromium (SwiftShader WebGL) drives the real studio in-process on a free port; the
REST answers come from the real API app. A download that waited for a second click on a
notification link would never reach the download event.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from origami_testing import RunningStudio, wait_for

from app.http import create_api
from app.scenes.scene import load_scene
from app.schemas.studio_work import parse_work
from app.studio.studio import Studio
from core import Robot

playwright_sync = pytest.importorskip("playwright.sync_api")

pytestmark = [pytest.mark.browser]


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


@pytest.fixture(scope="module")
def rest(tmp_path_factory: pytest.TempPathFactory) -> TestClient:
    return TestClient(create_api(robot=Robot(), db_path=tmp_path_factory.mktemp("api") / "j.db"))


def _download(page: Any, button: str, folder: Path) -> Path:
    """Click ``button`` and save the download it starts (no other click)."""
    with page.expect_download(timeout=60_000) as started:
        page.get_by_role("button", name=button, exact=True).click()
    download = started.value
    path = folder / download.suggested_filename
    download.save_as(path)
    return path


def _open(page: Any, *folders: str) -> None:
    for folder in folders:
        page.get_by_text(folder, exact=True).click()


def _timeless(value: Any) -> Any:
    """``value`` without its solve times (they differ from run to run)."""
    if isinstance(value, dict):
        return {k: _timeless(v) for k, v in value.items() if k != "solve_time"}
    if isinstance(value, list):
        return [_timeless(v) for v in value]
    return value


def test_save_session_downloads_the_work_and_load_session_brings_it_back(
    studio: Studio, page: Any, tmp_path: Path
) -> None:
    paths = studio.paths_panel
    paths.text.value = "Hi"
    made = [s.tolist() for s in paths.strokes]
    assert made
    _open(page, "Session")
    saved = _download(page, "Save session…", tmp_path)
    assert saved.name.startswith("origami-session-") and saved.suffix == ".json"
    work = parse_work(saved.read_bytes())
    assert work.led.text == "Hi" and work.led.strokes == made
    paths.text.value = ""  # the work is gone
    wait_for(lambda: paths.strokes == (), what="the strokes cleared")
    with page.expect_file_chooser(timeout=30_000) as chooser:
        page.get_by_role("button", name="Load session…").click()
    chooser.value.set_files(str(saved))
    wait_for(lambda: [s.tolist() for s in paths.strokes] == made, what="the strokes back")
    assert paths.text.value == "Hi"
    page.get_by_text("Session loaded", exact=True).wait_for(timeout=30_000)
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({**json.loads(saved.read_text()), "scene": 5}))
    with page.expect_file_chooser(timeout=30_000) as chooser:
        page.get_by_role("button", name="Load session…").click()
    chooser.value.set_files(str(broken))
    page.get_by_text("Session not loaded", exact=True).first.wait_for(timeout=30_000)
    assert "scene" in studio.session_panel.readout.content
    assert [s.tolist() for s in paths.strokes] == made  # kept


def test_growth_exports_download_what_rest_answers(
    studio: Studio, page: Any, rest: TestClient, tmp_path: Path
) -> None:
    grow = studio.grow_panel
    grow.select_scene("wall_two_holes")
    worker = grow.start_plan()
    assert worker is not None
    worker.join(timeout=120)
    assert grow.plan is not None and grow.plan.status == "ok"
    approach = load_scene("wall_two_holes").approach
    request = {
        "scene": "wall_two_holes",
        "method": grow.method_dropdown.value,
        "goal": (np.asarray(grow.goal.value) * 1e-3).tolist(),
        "approach": None if approach is None else approach.tolist(),
        "steps": 30,
    }
    _open(page, "Grow to shape", "Export growth")
    csv_file = _download(page, "Growth CSV", tmp_path)
    answer = rest.post("/api/v1/plan", params={"format": "csv"}, json=request)
    assert answer.status_code == 200 and answer.headers["content-type"].startswith("text/csv")
    assert csv_file.read_text() == answer.text
    json_file = _download(page, "Growth JSON", tmp_path)
    answer = rest.post("/api/v1/plan", json=request)
    assert _timeless(json.loads(json_file.read_text())) == _timeless(answer.json())


def test_curve_growth_exports_download_what_rest_answers(
    studio: Studio, page: Any, rest: TestClient, tmp_path: Path
) -> None:
    curve = studio.centreline_panel
    curve.set_waypoints([[0.02, 0.0, 0.2], [0.05, 0.01, 0.3]])
    assert curve.fit() is not None
    worker = curve.start_grow()
    assert worker is not None
    worker.join(timeout=120)
    assert curve.plan is not None
    request = {
        "points": [p.tolist() for p in curve.waypoints],
        "method": curve.method_dropdown.value,
        "bounds": curve.bounds_dropdown.value,
        "steps": 30,
        "points_per_module": 10,
        "backbones": True,
    }
    _open(page, "Grow along a curve", "Export curve growth")
    csv_file = _download(page, "Curve growth CSV", tmp_path)
    answer = rest.post("/api/v1/grow", params={"format": "csv"}, json=request)
    assert answer.status_code == 200
    assert csv_file.read_text() == answer.text
    json_file = _download(page, "Curve growth JSON", tmp_path)
    answer = rest.post("/api/v1/grow", json=request)
    assert _timeless(json.loads(json_file.read_text())) == _timeless(answer.json())


def test_led_command_exports_download_at_once(
    studio: Studio, page: Any, rest: TestClient, tmp_path: Path
) -> None:
    paths = studio.paths_panel
    paths.text.value = "Hi"
    plan = paths.plan()
    assert plan is not None
    _open(page, "LED paths", "Export")
    csv_file = _download(page, "Commands CSV", tmp_path)
    assert csv_file.read_text() == paths.export_commands("csv")
    json_file = _download(page, "Commands JSON", tmp_path)
    assert json.loads(json_file.read_text())["tendons"] == plan.tendons.tolist()
