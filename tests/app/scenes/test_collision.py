import numpy as np
import pytest

from app.scenes.collision import SceneCollider
from app.scenes.scene import load_scene, scene_from_dict


def test_point_and_body_clearance_against_a_box() -> None:
    scene = scene_from_dict(
        {"obstacles": [{"type": "box", "center": [0.3, 0, 0], "size": [0.2, 0.2, 0.2]}]}, name="b"
    )
    col = SceneCollider(scene)
    d = col.point_clearance(np.array([[0.0, 0, 0], [0.3, 0, 0]]))
    assert d[0] == pytest.approx(0.2, abs=1e-6)
    assert d[1] < 0  # inside: negative (penetration depth)
    line = np.stack([np.linspace(0.0, 0.1, 5), np.zeros(5), np.zeros(5)], axis=1)
    check = col.check_body(line, 0.04)
    # The tube ends flat at its end plate (x = 0.1), 0.1 m short of the box face.
    assert check.min_clearance == pytest.approx(0.2 - 0.1, abs=1e-6)
    assert not check.collides
    into = np.stack([np.linspace(0.0, 0.25, 6), np.zeros(6), np.zeros(6)], axis=1)
    hit = col.check_body(into, 0.04)
    assert hit.collides and hit.colliding_segments.size > 0


def test_straight_arm_through_the_hole_is_clear_but_beside_it_collides() -> None:
    col = SceneCollider(load_scene("wall_one_hole"))
    axis = np.stack([np.zeros(20), np.zeros(20), np.linspace(0, 0.45, 20)], axis=1)
    through = col.check_body_base(axis, 0.04)
    assert not through.collides and through.min_clearance > 0.02
    beside = col.check_body_base(axis + np.array([0.1, 0.0, 0.0]), 0.04)
    assert beside.collides
    assert beside.nearest_obstacle[beside.colliding_segments[0]].startswith("wall/")


def test_bad_backbone_shape() -> None:
    col = SceneCollider(load_scene("default"))
    with pytest.raises(ValueError, match="backbone"):
        col.check_body(np.zeros((1, 3)), 0.04)
    line = np.array([[0, 0, 0], [0, 0, 0.1], [0, 0, 0.2]], dtype=float)
    assert col.check_body(line, 0.04).min_clearance == np.inf
