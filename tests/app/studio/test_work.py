"""The studio keeps the user's work in a file: a new studio on the same file shows it again; a
file it cannot use is set aside and said once; a kept plan that collides with the scene now
cannot be played; a session that is not one is refused naming the field."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from origami_testing import RunningStudio, wait_for

from app.schemas.studio_work import StudioWork, parse_work, work_to_json
from app.studio.studio import Studio

pytestmark = pytest.mark.processes


def _make_work(studio: Studio) -> None:
    """Text strokes and their plan, a trail, a curve grown, a growth planned in a scene."""
    paths = studio.paths_panel
    paths.text.value = "Hi"
    assert paths.plan() is not None
    paths.trail.set_lines([[[0.0, 0.0, 0.3], [0.01, 0.0, 0.3]], [[0.02, 0.0, 0.3]] * 2])
    curve = studio.centreline_panel
    curve.set_waypoints([[0.02, 0.0, 0.2], [0.05, 0.0, 0.3]])
    assert curve.fit() is not None
    worker = curve.start_grow()
    assert worker is not None
    worker.join(timeout=120)
    assert curve.plan is not None
    grow = studio.grow_panel
    grow.select_scene("wall_two_holes")
    worker = grow.start_plan()
    assert worker is not None
    worker.join(timeout=120)
    assert grow.plan is not None and grow.plan.status == "ok"


def test_the_work_comes_back_in_a_new_studio_on_the_same_file(
    running_studio: RunningStudio, tmp_path: Path
) -> None:
    work_file = tmp_path / "studio.work.json"
    with running_studio(work_file=work_file) as studio:
        _make_work(studio)
        made = studio.work.capture()
        wait_for(
            lambda: work_file.exists() and parse_work(work_file.read_bytes()).grow.plan,
            timeout=60,
            what="the work saved",
        )
    kept = parse_work(work_file.read_bytes())  # the last change is saved at stop as well
    assert kept.led.strokes == made.led.strokes and kept.grow.plan is not None
    with running_studio(work_file=work_file) as studio:
        assert studio.scene_obstacles.scene is not None
        assert studio.scene_obstacles.scene.name == "wall_two_holes"
        paths = studio.paths_panel
        assert paths.text.value == "Hi" and paths.source == 'text "Hi"'
        assert [s.tolist() for s in paths.strokes] == made.led.strokes
        plan = paths.plan_result
        assert plan is not None and made.led.plan is not None
        np.testing.assert_array_equal(plan.tendons, made.led.plan["tendons"])
        assert len(paths.trail.lines()) == 2
        curve = studio.centreline_panel
        assert [p.tolist() for p in curve.waypoints] == made.curve.waypoints
        assert curve.fit_result is not None and curve.plan is not None
        grow = studio.grow_panel
        assert grow.plan is not None and grow.plan.status == "ok"
        assert not grow.play_button.disabled  # checked against the walls: clear
        assert grow.goal.value == pytest.approx(np.asarray(made.grow.goal) * 1e3)
        assert "Kept growth" in grow.status.content
        again = studio.work.capture()
        assert again.model_dump(exclude={"saved_at"}) == kept.model_dump(exclude={"saved_at"})


@pytest.mark.parametrize(
    ("content", "kind", "said"),
    [
        (b'{"schema_version": 1, "led": {"strokes": [[[0, 0', "damaged", "not JSON"),
        (b'{"schema_version": 1, "led": {"strokes": [[[0, 0]]]}}', "damaged", "led.strokes[0][0]"),
        (b'{"schema_version": 7, "future": true}', "newer", "newer"),
    ],
)
def test_a_file_that_cannot_be_used_is_set_aside_and_said_once(
    running_studio: RunningStudio,
    tmp_path: Path,
    caplog: pytest.LogCaptureFixture,
    content: bytes,
    kind: str,
    said: str,
) -> None:
    work_file = tmp_path / "studio.work.json"
    work_file.write_bytes(content)
    with caplog.at_level(logging.WARNING), running_studio(work_file=work_file) as studio:
        aside = list(tmp_path.glob(f"studio.work.{kind}-*.json"))
        assert len(aside) == 1 and aside[0].read_bytes() == content  # kept, not deleted
        readout = studio.session_panel.readout.content
        assert said in readout and str(aside[0]) in readout
        warnings = [r for r in caplog.records if "set aside" in r.getMessage()]
        assert len(warnings) == 1 and said in warnings[0].getMessage()
        assert studio.paths_panel.strokes == ()  # started afresh, and serves
        studio.paths_panel.text.value = "A"
        wait_for(
            lambda: work_file.exists() and parse_work(work_file.read_bytes()).led.text == "A",
            timeout=60,
            what="new work saved in its place",
        )


def test_a_kept_plan_that_collides_with_the_scene_now_cannot_be_played(
    running_studio: RunningStudio, tmp_path: Path
) -> None:
    work_file = tmp_path / "studio.work.json"
    with running_studio() as studio:
        paths = studio.paths_panel
        paths.text.value = "Hi"
        assert paths.plan() is not None
        planned = studio.work.capture()  # planned in front of the arm, nothing in the way
    moved = planned.model_copy(update={"scene": "wall_one_hole"})  # a wall across that path
    work_file.write_bytes(work_to_json(moved))
    with running_studio(work_file=work_file, start=True) as studio:
        paths = studio.paths_panel
        assert paths.plan_result is not None  # shown ...
        assert paths.play_button.disabled  # ... but not playable
        assert "collides with wall" in paths.plan_readout.content
        assert "collides with wall" in studio.session_panel.readout.content
        assert not paths.play()
        assert studio.controller.current_playback is None


def test_a_session_that_is_not_one_is_refused_naming_the_field(
    running_studio: RunningStudio,
) -> None:
    with running_studio() as studio:
        paths = studio.paths_panel
        paths.text.value = "Hi"
        strokes = paths.strokes
        good = json.loads(studio.session_panel.save(None))
        bad = {**good, "curve": {**good["curve"], "bounds": "loose"}}
        assert not studio.session_panel.load(json.dumps(bad).encode())
        assert "curve.bounds" in studio.session_panel.readout.content
        assert paths.strokes is strokes  # nothing changed
        other = StudioWork.model_validate({**good, "led": {**good["led"], "text": ""}})
        other.led.strokes = [[[0.0, 0.0, 0.25], [0.01, 0.0, 0.25]]]
        other.led.source = "SVG"
        assert studio.session_panel.load(work_to_json(other))
        assert [s.tolist() for s in paths.strokes] == other.led.strokes
