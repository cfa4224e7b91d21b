"""Tips of many configurations in one compiled call: the same tips and axes as forward
kinematics one by one, the same dexterity as the SVD of the position Jacobian."""

from __future__ import annotations

import numpy as np
import pytest

from core import Robot, forward_kinematics, jacobian
from core.errors import InvalidInput
from core.kinematics import tip_batch

ROBOT = Robot()


def configurations(count: int) -> np.ndarray:
    rng = np.random.default_rng(3)
    return ROBOT.tendon_lower + rng.uniform(size=(count, ROBOT.n_modules, 3)) * (
        ROBOT.tendon_upper - ROBOT.tendon_lower
    )


def test_tips_and_axes_are_the_forward_kinematics_of_each_configuration() -> None:
    tendons = configurations(300)  # more than one kernel chunk
    tips = tip_batch(ROBOT, tendons)
    for k in range(0, 300, 37):
        T_base_tip = forward_kinematics(ROBOT, tendons[k])
        np.testing.assert_allclose(tips.positions[k], T_base_tip[:3, 3], atol=1e-12)
        np.testing.assert_allclose(tips.axes[k], T_base_tip[:3, 2], atol=1e-12)
        Jv = jacobian(ROBOT, tendons[k])[:3]
        assert tips.dexterity[k] == pytest.approx(np.linalg.svd(Jv, compute_uv=False).min())


def test_flat_tendon_vectors_give_the_same_tips() -> None:
    tendons = configurations(5)
    flat = tip_batch(ROBOT, tendons.reshape(5, -1))
    np.testing.assert_array_equal(flat.positions, tip_batch(ROBOT, tendons).positions)


@pytest.mark.parametrize("shape", [(0, 3, 3), (4, 2, 3), (9,)])
def test_tendons_of_the_wrong_shape_name_tendons(shape: tuple[int, ...]) -> None:
    with pytest.raises(InvalidInput) as info:
        tip_batch(ROBOT, np.zeros(shape))
    assert info.value.field == "tendons"
