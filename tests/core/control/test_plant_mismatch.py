"""The mismatched plant: equals the model without mismatch, sags under gravity, validates."""

import numpy as np
import pytest

from core import Robot, forward_kinematics
from core.control import ModelMismatch, true_tip_transform
from core.robot import ModuleSpec

ROBOT = Robot()
BENT = np.array([[0.0, 0.08, 0.08], [0.0, 0.08, 0.08], [0.05, 0.05, 0.05]])


def test_no_mismatch_is_the_model() -> None:
    assert np.allclose(
        true_tip_transform(ROBOT, ModelMismatch.none(ROBOT), BENT), forward_kinematics(ROBOT, BENT)
    )


def test_gravity_sag_lowers_a_bent_upright_arm_and_lifts_nothing_when_straight() -> None:
    none = ModelMismatch.none(ROBOT)
    sag = ModelMismatch(radius_scale=np.ones(3), tendon_slack=np.zeros((3, 3)), sag_compliance=0.1)
    assert (
        true_tip_transform(ROBOT, sag, BENT)[2, 3]
        < true_tip_transform(ROBOT, none, BENT)[2, 3] - 1e-3
    )
    straight = ROBOT.straight_tendons(extension=0.05)
    assert np.allclose(
        true_tip_transform(ROBOT, sag, straight), forward_kinematics(ROBOT, straight)
    )


def test_slack_extends_and_radius_error_changes_the_bend() -> None:
    slack = ModelMismatch(radius_scale=np.ones(3), tendon_slack=np.full((3, 3), 0.002))
    straight = ROBOT.straight_tendons(extension=0.05)
    assert true_tip_transform(ROBOT, slack, straight)[2, 3] == pytest.approx(
        forward_kinematics(ROBOT, straight)[2, 3] + 3 * 0.002
    )
    wide = ModelMismatch(radius_scale=np.full(3, 1.1), tendon_slack=np.zeros((3, 3)))
    assert not np.allclose(true_tip_transform(ROBOT, wide, BENT), forward_kinematics(ROBOT, BENT))


def test_invalid_mismatch_is_refused() -> None:
    with pytest.raises(ValueError, match="radius_scale"):
        ModelMismatch(radius_scale=np.array([1.0, -1.0, 1.0]), tendon_slack=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="tendon_slack"):
        ModelMismatch(radius_scale=np.ones(3), tendon_slack=np.full((3, 3), -0.001))
    with pytest.raises(ValueError, match="expected"):
        ModelMismatch(radius_scale=np.ones(3), tendon_slack=np.zeros((2, 3)))
    two = Robot(modules=(ModuleSpec(),) * 2)
    with pytest.raises(ValueError, match="modules"):
        true_tip_transform(two, ModelMismatch.none(ROBOT), np.zeros((2, 3)))
