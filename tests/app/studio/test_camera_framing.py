"""Per-scene camera framing: no wall hides the arm's workspace or the goal where a view exists
from which nothing is hidden (the maze: the oblique view hid the corridor)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from origami_testing import RunningStudio

from app.grow.service import scene_collider
from app.studio.camera_framing import VIEW_DIRECTIONS, frame_points, hidden_points
from app.studio.studio import Studio

pytestmark = pytest.mark.processes


@pytest.fixture(scope="module")
def studio(running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio() as studio:
        yield studio


def test_a_thin_wall_between_the_camera_and_a_point_hides_it() -> None:
    def clearance(p: np.ndarray) -> np.ndarray:  # a 2 cm wall at x = 0.5
        return np.abs(p[:, 0] - 0.5) - 0.01

    camera = np.zeros(3)
    points = np.array([[1.0, 0.0, 0.0], [0.4, 0.2, 0.0]])
    assert hidden_points(camera, points, clearance).tolist() == [True, False]


def test_the_maze_is_framed_from_a_view_where_nothing_is_hidden(studio: Studio) -> None:
    studio.grow_panel.select_scene("maze")
    clearance = scene_collider("maze").point_clearance
    obstacles = studio.scene_obstacles
    assert obstacles.scene is not None
    T = obstacles.T_world_stage_base
    reach = studio.robot.max_reach + (obstacles.scene.stage or 0.0)
    points = np.array([(T @ np.array([0.0, 0.0, z, 1.0]))[:3] for z in np.linspace(0, reach, 6)])
    camera = np.asarray(studio.server.initial_camera.position)
    assert not hidden_points(camera, points, clearance).any()
    # The studio's usual oblique view (the first candidate) looks into the corridor's wall.
    oblique, _ = frame_points(points, clearance=None, directions=VIEW_DIRECTIONS[:1])
    assert hidden_points(oblique, points, clearance).any()


def test_the_default_scene_keeps_the_studio_view(studio: Studio) -> None:
    studio.grow_panel.select_scene("default")
    look_at = np.asarray(studio.server.initial_camera.look_at)
    position = np.asarray(studio.server.initial_camera.position)
    np.testing.assert_allclose(position - look_at, [0.42, -0.56, 0.16], atol=1e-9)
