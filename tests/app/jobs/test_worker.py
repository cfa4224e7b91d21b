"""A job's chunk for a robot this machine has never compiled for: computed with the compiled
kernels, not with casadi's virtual machine that answers single solves meanwhile, so the job's
result does not depend on which worker met the compile first."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.jobs.array_result import arrays_of_npz
from app.jobs.kinds import IK_BATCH
from app.jobs.worker import execute_chunk
from core import Robot, robot_to_dict
from core.kernel_cache import compiling
from core.kinematics import forward_kinematics
from core.robot import ModuleSpec

pytestmark = pytest.mark.processes  # runs gcc


def test_a_chunk_that_meets_a_compile_is_what_the_compiled_kernels_give(
    empty_kernel_cache: Path,
) -> None:
    robot = Robot(name="new-to-this-machine", modules=(ModuleSpec(radius=0.0439),) * 2)
    robot_json = json.dumps(robot_to_dict(robot))
    rng = np.random.default_rng(5)
    targets = []
    for tendons in rng.uniform(0.0, 0.1, (40, 2, 3)):
        T = forward_kinematics(robot, tendons)
        targets.append({"position": T[:3, 3].tolist(), "axis": T[:3, 2].tolist()})
    params = {"targets": targets, "method": "dls", "initial_tendons": None, "options": None}
    (payload,) = IK_BATCH.plan(robot, params)
    first_npz = execute_chunk("ik_batch", robot_json, payload, None)
    assert compiling() == ()  # the chunk waited for its kernels
    again_npz = execute_chunk("ik_batch", robot_json, payload, None)
    assert isinstance(first_npz, bytes) and isinstance(again_npz, bytes)
    first, again = arrays_of_npz(first_npz), arrays_of_npz(again_npz)
    assert set(first) == set(again)
    for name in first:
        if name != "solve_time":
            assert first[name].tobytes() == again[name].tobytes(), name
