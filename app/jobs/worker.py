"""Worker-side entry point of the jobs (module-level so it pickles by reference): run a chunk.
Workers warm up with :func:`app.process.warm_up.warm_up`."""

from __future__ import annotations

import json
from typing import Any

import orjson

from app.jobs.array_result import npz_bytes
from app.jobs.kind import ArrayJobKind, Payload
from app.jobs.registry import JOB_KINDS
from app.process.warm_up import robot_from_json
from core.kernel_cache import kernels_built, wait_for_builds


def encode_json(value: Any) -> str:
    """Compact JSON text (orjson: fast for large float arrays; NaN/inf become null)."""
    return orjson.dumps(value, option=orjson.OPT_SERIALIZE_NUMPY).decode()


def execute_chunk(
    kind: str, robot_json: str, payload: Payload, carry_json: str | None
) -> str | bytes:
    """Run one chunk of a job of ``kind`` and return its result encoded in the worker, in
    parallel: NPZ bytes for a kind with array results, else JSON text. The function executors
    ship to their workers.

    A chunk runs on compiled kernels only: one that met a kernel still compiling (a robot new
    to this machine runs on casadi's virtual machine meanwhile, whose last bits may differ) is
    computed again once the build is done, so a job's result never depends on which worker
    compiled first."""
    job_kind = JOB_KINDS[kind]
    robot = robot_from_json(robot_json)

    def run() -> Any:
        carry = None if carry_json is None else json.loads(carry_json)
        return job_kind.run_chunk(robot, payload, carry)

    wait_for_builds()
    built = kernels_built()
    result = run()
    if kernels_built() != built:
        wait_for_builds()
        result = run()
    if isinstance(job_kind, ArrayJobKind):
        return npz_bytes(result)
    return encode_json(result)
