"""Worker-side entry points of the jobs (module-level so they pickle by reference): run a chunk,
warm up the compiled kernels."""

from __future__ import annotations

import functools
import gc
import json
from collections.abc import Sequence
from typing import Any

import orjson

from app.jobs.array_result import npz_bytes
from app.jobs.kind import ArrayJobKind, Payload
from app.jobs.registry import JOB_KINDS
from core import (
    IKMethod,
    Robot,
    Target,
    forward_kinematics,
    robot_from_dict,
    solve_ik,
)


@functools.lru_cache(maxsize=8)
def robot_from_json(robot_json: str) -> Robot:
    """The robot of a job (memoized per process so compiled kernels are reused)."""
    return robot_from_dict(json.loads(robot_json))


def encode_json(value: Any) -> str:
    """Compact JSON text (orjson: fast for large float arrays; NaN/inf become null)."""
    return orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def execute_chunk(
    kind: str, robot_json: str, payload: Payload, carry_json: str | None
) -> str | bytes:
    """Run one chunk of a job of ``kind`` and return its result encoded in the worker, in
    parallel: NPZ bytes for a kind with array results, else JSON text. The function executors
    ship to their workers."""
    carry = None if carry_json is None else json.loads(carry_json)
    job_kind = JOB_KINDS[kind]
    result = job_kind.run_chunk(robot_from_json(robot_json), payload, carry)
    if isinstance(job_kind, ArrayJobKind):
        return npz_bytes(result)
    return encode_json(result)


DEFAULT_WARM_UP: tuple[tuple[str, IKMethod], ...] = (("position_axis", "cost3"),)


def warm_up(robot_json: str, combos: Sequence[tuple[str, IKMethod]] = DEFAULT_WARM_UP) -> None:
    """Load the IK kernels of (target kind, method) pairs into this process, so the first chunk
    a worker runs does not pay for it: from the shared kernel cache (milliseconds; workers
    inherit ``ORIGAMI_KERNEL_CACHE``), else compiled here (~1-2 s each); then freeze the heap
    so that full garbage collections never walk what start-up loaded."""
    robot = robot_from_json(robot_json)
    T = forward_kinematics(robot, robot.straight_tendons(extension=0.03))
    full = Target.from_transform(T)
    for kind, method in combos:
        solve_ik(robot, full.with_kind(kind), method=method)  # type: ignore[arg-type]
    # Full collections would walk every object loaded so far (numpy, casadi, pydantic, the
    # kernels) in the middle of a request: frozen, they are never walked again.
    gc.collect()
    gc.freeze()
