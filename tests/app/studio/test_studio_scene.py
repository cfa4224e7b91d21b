"""The viser studio in-process (no browser): mounting, gizmo frames, per-frame pose updates."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
import viser.transforms as vtf
from origami_testing import RunningStudio

from app.studio.origami_mesh import bone_transforms
from app.studio.studio import Studio
from core import Robot, Target

pytestmark = pytest.mark.processes


@pytest.fixture(params=["upright", "hanging"])
def studio(request: pytest.FixtureRequest, running_studio: RunningStudio) -> Iterator[Studio]:
    with running_studio(robot=Robot(mounting=request.param)) as studio:
        yield studio


def test_mounting_puts_the_base_on_the_ground_or_the_ceiling(studio: Studio) -> None:
    T = studio.T_world_base
    tip_world = T @ np.array([0.0, 0.0, studio.robot.max_reach, 1.0])
    assert tip_world[2] >= 0.0  # the fully extended arm stays above the ground
    if studio.robot.mounting == "hanging":
        assert T[2, 3] > studio.robot.max_reach and T[2, 2] == -1.0  # arm points down
    else:
        assert T[2, 2] == 1.0


def test_gizmo_sits_on_the_target_in_world_coordinates(studio: Studio) -> None:
    target = Target(position=[0.03, -0.02, 0.33], axis=[0.0, 0.0, 1.0])
    studio.controller.set_target(target)
    expected = studio.T_world_base @ np.append(target.position, 1.0)
    np.testing.assert_allclose(studio.gizmo.position, expected[:3], atol=1e-9)
    R_world = vtf.SO3(np.asarray(studio.gizmo.wxyz)).as_matrix()
    np.testing.assert_allclose(
        R_world[:, 2], studio.T_world_base[:3, :3] @ [0.0, 0.0, 1.0], atol=1e-9
    )


def test_a_frame_poses_both_arms_and_flags_unreachable_targets(studio: Studio) -> None:
    controller = studio.controller
    controller.set_target(Target(position=[0.05, 0.0, 0.3], axis=[0.0, 0.0, 1.0]))
    frame = controller.loop.step()  # solves, commands the simulator, pushes the scene
    mesh = studio.ghost.mesh
    expected = bone_transforms(studio.robot, frame.planned, mesh)
    got = np.array([bone.position for bone in studio.ghost.body.bones])
    np.testing.assert_allclose(got, expected[:, :3, 3], atol=1e-6)
    assert studio.marker.color == (40, 190, 90)
    controller.set_target(Target(position=[0.8, 0.0, 0.1], axis=[0.0, 0.0, 1.0]))
    controller.loop.step()
    assert studio.marker.color == (255, 110, 20)
    assert "out of reach" in studio.readout.content
