"""A robot this machine has never compiled for solves its first IK at once on casadi's virtual
machine; once the background build is done, the compiled kernel gives the same answer (to the
last bits of rounding: the compiled C and the virtual machine order a few operations
differently)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core import Robot, Target, solve_ik
from core.ik import _solvers
from core.kernel_cache import wait_for_builds
from core.robot import ModuleSpec

pytestmark = pytest.mark.processes  # runs gcc


def test_a_new_robot_solves_before_its_kernel_is_compiled_and_the_same_after(
    empty_kernel_cache: Path,
) -> None:
    robot = Robot(name="never-seen", modules=(ModuleSpec(radius=0.0437),) * 2)
    targets = [
        Target(position=np.array([0.02, 0.01, 0.3]), axis=np.array([0.0, 0.0, 1.0])),
        Target(position=np.array([-0.05, 0.04, 0.25])),
    ]
    first = [solve_ik(robot, t, method="dls") for t in targets]
    kernel = _solvers.compiled_dls_solve(robot, "position_axis", fixed=False)
    assert [s.status for s in first] == ["converged", "converged"]
    assert wait_for_builds(600.0)
    assert kernel.function.class_name() not in ("SXFunction", "MXFunction")  # compiled now
    again = [solve_ik(robot, t, method="dls") for t in targets]
    for before, after in zip(first, again, strict=True):
        np.testing.assert_allclose(after.tendons, before.tendons, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(after.T_base_tip, before.T_base_tip, rtol=0.0, atol=1e-12)
        assert after.status == before.status
