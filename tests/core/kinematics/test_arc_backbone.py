import numpy as np

from core import Robot, arc_parameters, backbone_points
from core.kinematics import arc_backbone_points


def test_matches_the_robot_backbone() -> None:
    robot = Robot()
    tendons = np.array([[0.02, 0.05, 0.08], [0.1, 0.0, 0.03], [0.04, 0.04, 0.04]])
    expected = backbone_points(robot, tendons, points_per_module=7)
    got = arc_backbone_points(arc_parameters(robot, tendons), points_per_module=7)
    np.testing.assert_allclose(got, expected, atol=1e-12)
