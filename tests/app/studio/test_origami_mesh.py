"""The drawn arm: closed, outward-facing origami tubes that follow the kinematic arcs."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from app.studio.origami_mesh import (
    base_parts,
    bone_transforms,
    end_plate_mesh,
    module_base_frames,
    origami_arm_mesh,
    ring_frames,
    skin_vertices,
    tendon_segments,
    yoshimura_tube,
)
from core import Robot, arc_parameters, backbone_points, module_frames

BENT = np.array([[0.0, 0.06, 0.09], [0.08, 0.02, 0.0], [0.05, 0.05, 0.01]])


def test_yoshimura_tube_is_closed_with_outward_normals() -> None:
    tube = yoshimura_tube(radius=0.04, length=0.13, sides=6, folds=6)
    assert tube.is_watertight
    assert tube.is_winding_consistent
    assert tube.volume > 0  # outward normals give a positive volume
    # Folded: smaller than the prism through its mountain rings.
    prism = trimesh.creation.cylinder(radius=0.04, height=0.13, sections=6)
    assert tube.volume < prism.volume
    # Triangular facets only, 4 per side per fold, plus two caps.
    assert len(tube.faces) == 4 * 6 * 6 + 2 * 6


def test_arm_mesh_is_closed_per_module_and_skinned() -> None:
    robot = Robot()
    mesh = origami_arm_mesh(robot, sides=6, folds=6)
    body = trimesh.Trimesh(mesh.vertices, mesh.faces, process=False)
    assert len(body.split(only_watertight=True)) == robot.n_modules
    np.testing.assert_allclose(mesh.skin_weights.sum(axis=1), 1.0)
    assert mesh.n_bones == robot.n_modules * 6 + 1


def test_frames_match_core_kinematics() -> None:
    robot = Robot()
    np.testing.assert_allclose(
        module_base_frames(robot, BENT), module_frames(robot, BENT), atol=1e-12
    )
    u = np.linspace(0, 1, 11)
    frames = ring_frames(robot, BENT, fractions=u)
    backbone = backbone_points(robot, BENT, points_per_module=10)
    ours = np.concatenate([frames[i, :-1, :3, 3] for i in range(3)] + [frames[-1, -1:, :3, 3]])
    np.testing.assert_allclose(ours, backbone, atol=1e-12)
    straight = ring_frames(robot, robot.straight_tendons(extension=0.02), fractions=u)
    assert np.all(np.isfinite(straight))


@pytest.mark.parametrize("tendons", [np.zeros((3, 3)), np.full((3, 3), 0.1), BENT])
def test_module_length_matches_the_arc(tendons: np.ndarray) -> None:
    robot = Robot()
    mesh = origami_arm_mesh(robot, folds=6)  # 13 rings per module
    verts = skin_vertices(mesh, bone_transforms(robot, tendons, mesh))
    arcs = arc_parameters(robot, tendons)
    sides = 6
    per_module = (2 * 6 + 1) * sides + 2
    frames = module_frames(robot, tendons)
    for i in range(3):
        block = verts[i * per_module : (i + 1) * per_module]
        centres = block[: 13 * sides].reshape(13, sides, 3).mean(axis=1)
        # The tube starts and ends on the module's frames ...
        np.testing.assert_allclose(centres[0], frames[i][:3, 3], atol=1e-9)
        np.testing.assert_allclose(centres[-1], frames[i + 1][:3, 3], atol=1e-9)
        # ... and its mountain rings are spread evenly along the arc length S.
        mountains = centres[::2]
        chord = np.linalg.norm(np.diff(mountains, axis=0), axis=1).sum()
        S, theta = arcs[i, 0], arcs[i, 1]
        expected = 6 * 2 * (S / theta) * np.sin(theta / 12) if theta > 1e-9 else S
        assert chord == pytest.approx(expected, rel=1e-9)
        assert chord == pytest.approx(S, rel=0.01)


def test_tendons_end_on_their_end_plates() -> None:
    robot = Robot()
    segs = tendon_segments(robot, BENT, points_per_module=8)
    assert segs.shape == ((8 + 16 + 24) * 3, 2, 3)
    frames = module_frames(robot, BENT)
    tip_of_module_0 = frames[1] @ np.array([0.04, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(segs[7, 1], tip_of_module_0[:3], atol=1e-12)


def test_static_parts_are_closed() -> None:
    robot = Robot()
    assert end_plate_mesh(robot).is_watertight
    for part in base_parts(robot).values():
        assert part.volume > 0
        assert part.bounds[1, 2] <= 0.0 + 1e-12  # below the base plane
