"""Scene obstacles in the studio (in-process viser server, no browser)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio

from app.scenes.scene import load_scene
from app.studio.scene_obstacles import (
    COLLISION_COLOUR,
    OBSTACLE_COLOUR,
    canvas_corners,
    wall_outlines,
)
from app.studio.studio import Studio

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(scene_name="wall_two_holes") as studio:
        yield studio


def test_the_chosen_scene_is_drawn_and_the_arm_mounted_there(studio: Studio) -> None:
    obstacles = studio.scene_obstacles
    scene = load_scene("wall_two_holes")
    assert obstacles.n_obstacles == len(scene.obstacles) == 16  # two walls of 8 boxes
    batch = obstacles.obstacle_batches["box"]
    np.testing.assert_allclose(
        batch.batched_positions, [b.center for b in scene.obstacles], atol=1e-6
    )
    np.testing.assert_allclose(studio.T_world_base, scene.T_world_base)
    robot_node = studio.server.scene.get_handle_by_name("/robot")
    assert robot_node is not None
    np.testing.assert_allclose(robot_node.position, [0.0, 0.0, 0.4], atol=1e-9)
    # The gizmo follows: it sits on the target in the world frame of the new mounting.
    target = studio.controller.loop.target.position
    np.testing.assert_allclose(
        studio.gizmo.position, (scene.T_world_base @ np.append(target, 1.0))[:3], atol=1e-9
    )


@pytest.mark.parametrize(
    ("name", "count"),
    [("maze", 4), ("wall_one_hole", 8), ("pick_and_place", 1), ("default", 0)],
)
def test_switching_scenes_redraws_the_right_obstacles(
    studio: Studio, name: str, count: int
) -> None:
    scene = studio.scene_obstacles.show(name)
    assert studio.scene_obstacles.n_obstacles == count == len(scene.obstacles)
    nodes = [
        n for n in ("box", "sphere", "cylinder") if n in studio.scene_obstacles.obstacle_batches
    ]
    assert (
        sum(len(studio.scene_obstacles.obstacle_batches[n].batched_positions) for n in nodes)
        == count
    )
    if name == "maze":
        assert studio.server.scene.get_handle_by_name("/scene/stage/rail") is not None
    if name == "default":  # an empty floor keeps the studio's own mounting
        assert studio.T_world_base[2, 3] == pytest.approx(0.045)


def test_highlight_colours_only_the_colliding_obstacles_red(studio: Studio) -> None:
    obstacles = studio.scene_obstacles
    obstacles.show("wall_two_holes")
    names = obstacles.obstacle_names["box"]
    obstacles.highlight({names[3]})
    colours = np.asarray(obstacles.obstacle_batches["box"].batched_colors)
    assert tuple(colours[3]) == COLLISION_COLOUR
    assert all(tuple(c) == OBSTACLE_COLOUR for i, c in enumerate(colours) if i != 3)
    obstacles.highlight(())
    assert obstacles.highlighted == frozenset()


def test_led_canvas_plane_is_drawn_where_the_scene_says(studio: Studio) -> None:
    scene = studio.scene_obstacles.show("led_canvas")
    assert scene.canvas is not None
    corners = canvas_corners(scene.canvas)
    np.testing.assert_allclose(corners.mean(axis=0), scene.canvas["center"])
    np.testing.assert_allclose(
        (corners - scene.canvas["center"]) @ scene.canvas["normal"], 0, atol=1e-12
    )
    assert studio.server.scene.get_handle_by_name("/scene/canvas/plane") is not None


def test_an_unknown_scene_is_refused_and_the_drawing_kept(studio: Studio) -> None:
    studio.scene_obstacles.show("maze")
    with pytest.raises(KeyError, match="not found"):
        studio.scene_obstacles.show("no_such_scene")
    assert studio.scene_obstacles.n_obstacles == 4


def test_wall_outlines_trace_each_wall_and_hole_on_both_faces() -> None:
    scene = load_scene("wall_two_holes")
    edges = wall_outlines(scene)
    assert edges.shape == (2 * 2 * 2 * 4, 2, 3)  # walls x (outer + hole) x faces x sides
    # wall_b's hole (14 cm square, 5 cm up) has its top edge at z = 0.4 + 0.05 + 0.07.
    on_wall_b = np.isclose(edges[:, :, 0], 0.42 - 0.01) | np.isclose(edges[:, :, 0], 0.43)
    assert np.any(np.isclose(edges[:, :, 2], 0.52) & on_wall_b)
