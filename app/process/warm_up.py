"""A worker's warm-up: the robot's IK kernels loaded and the heap frozen before the first task,
shared by the job workers (local and Dask) and the REST compute workers."""

from __future__ import annotations

import functools
import gc
import json
from collections.abc import Sequence

from core import IKMethod, Robot, Target, forward_kinematics, robot_from_dict, solve_ik

DEFAULT_WARM_UP: tuple[tuple[str, IKMethod], ...] = (("position_axis", "cost3"),)
"""(target kind, method) pairs a worker loads at start: what ``/ik`` and ``ik_batch`` use by
default."""


@functools.lru_cache(maxsize=8)
def robot_from_json(robot_json: str) -> Robot:
    """The robot of robot-file JSON, memoized per process: the warm-up and every later task of
    the same robot share one object, and with it the solver's ready-to-run kernels."""
    return robot_from_dict(json.loads(robot_json))


def warm_up(robot_json: str, combos: Sequence[tuple[str, IKMethod]] = DEFAULT_WARM_UP) -> None:
    """Load the IK kernels of (target kind, method) pairs into this process, so the first task
    does not pay for it: from the shared kernel cache (milliseconds; workers inherit
    ``ORIGAMI_KERNEL_CACHE``), else compiled here (~1-2 s each); then freeze the heap so that
    full garbage collections never walk what start-up loaded."""
    robot = robot_from_json(robot_json)
    T = forward_kinematics(robot, robot.straight_tendons(extension=0.03))
    full = Target.from_transform(T)
    for kind, method in combos:
        solve_ik(robot, full.with_kind(kind), method=method)  # type: ignore[arg-type]
    # Full collections would walk every object loaded so far (numpy, casadi, pydantic, the
    # kernels) in the middle of a request: frozen, they are never walked again.
    gc.collect()
    gc.freeze()
