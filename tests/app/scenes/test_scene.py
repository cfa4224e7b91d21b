import json
from pathlib import Path

import numpy as np
import pytest

from app.scenes.scene import Box, load_scene, scene_from_dict, scene_names

EXPECTED = {
    "default",
    "inverted_s",
    "wall_one_hole",
    "wall_two_holes",
    "maze",
    "pick_and_place",
    "led_canvas",
}


def test_every_shipped_scene_loads() -> None:
    assert set(scene_names()) >= EXPECTED
    for name in EXPECTED:
        scene = load_scene(name)
        assert scene.name == name and scene.description
        T = scene.T_world_base
        np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(T[:3, 2], scene.base_axis, atol=1e-12)


def test_scene_specifics() -> None:
    assert load_scene("maze").stage == pytest.approx(0.30)
    assert load_scene("pick_and_place").mounting == "hanging"
    assert load_scene("inverted_s").path is not None
    assert load_scene("led_canvas").canvas is not None
    goal = load_scene("wall_two_holes").goal_in_base()
    assert goal is not None and goal[2] > 0.42  # beyond the second wall along the arm axis


def test_wall_holes_are_passable_by_the_tube() -> None:
    scene = load_scene("wall_one_hole")
    boxes = [s for s in scene.obstacles if isinstance(s, Box)]
    # A point on the arm axis inside the hole is more than the tube radius from every box.
    centre = np.array([0.30, 0.0, 0.4])
    for box in boxes:
        gap = np.maximum(np.abs(centre - box.center) - box.size / 2, 0)
        assert np.linalg.norm(gap) > 0.04 + 0.02


def test_validation_errors_name_the_field(tmp_path: Path) -> None:
    bad = {
        "obstacles": [
            {
                "type": "wall",
                "axis": "x",
                "center": [0.3, 0, 0.4],
                "width": 0.6,
                "height": 0.6,
                "thickness": 0.02,
                "holes": [{"offset": [0, 0], "size": [0.14, -1]}],
            }
        ]
    }
    with pytest.raises(ValueError, match=r"obstacles\[0\]\.holes\[0\]\.size\[1\]"):
        scene_from_dict(bad, name="bad")
    with pytest.raises(ValueError, match="unknown keys"):
        scene_from_dict({"obstacle": []}, name="typo")
    with pytest.raises(ValueError, match=r"obstacles\[0\]\.type"):
        scene_from_dict({"obstacles": [{"type": "cone"}]}, name="cone")
    with pytest.raises(ValueError, match=r"base\.axis"):
        scene_from_dict({"base": {"axis": [0, 0, 0]}}, name="axis")
    (tmp_path / "broken.json").write_text("{not json", encoding="utf-8")
    with pytest.raises(ValueError, match="not valid JSON"):
        load_scene("broken", tmp_path)
    with pytest.raises(KeyError, match="not found"):
        load_scene("nowhere", tmp_path)
    (tmp_path / "ok.json").write_text(json.dumps({"description": "x"}), encoding="utf-8")
    assert load_scene("ok", tmp_path).obstacles == ()
