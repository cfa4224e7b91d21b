"""Job params and lookups the job tests share (importable as ``job_testing``)."""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from app.jobs.results import result_json
from app.jobs.store import JobRecord, JobStore
from core import Robot, pick_and_place_targets


def pick_and_place_target_dicts(robot: Robot, *, steps: int) -> list[dict[str, Any]]:
    """The pick-and-place targets of ``robot`` as job params (base frame, metres)."""
    return [
        {"position": t.position.tolist(), "axis": t.axis.tolist()}  # type: ignore[union-attr]
        for t in pick_and_place_targets(robot, steps=steps)
    ]


def slow_ik_batch(count: int, *, stall_iterations: int = 1000) -> dict[str, Any]:
    """``ik_batch`` params whose chained solves take many milliseconds each, however fast IK is.

    The ``count`` targets lie out of the default robot's reach (z = 0.6 m), so every solve runs
    until ``stall_iterations`` pass without progress and then tries its restarts: about 38 ms per
    target at 1000 and 5 ms at 100 (warm, 2-core machine). A chunk of 1000 of them runs for
    seconds to tens of seconds: long enough to cancel, kill or restart things in its middle.
    """
    xy = np.random.default_rng(7).uniform(-0.3, 0.3, (count, 2))
    return {
        "targets": [{"position": [x, y, 0.6], "axis": [0.0, 0.0, 1.0]} for x, y in xy.tolist()],
        "method": "cost3",
        "warm_start": "previous",
        "options": {"stall_iterations": stall_iterations, "max_iterations": 5000},
    }


def job_record(store: JobStore, job_id: str) -> JobRecord:
    """The stored record of ``job_id`` (which must exist)."""
    record = store.get(job_id)
    assert record is not None, f"no job {job_id}"
    return record


def job_result(store: JobStore, job_id: str) -> Any:
    """The decoded JSON result of the done job ``job_id``, as ``GET .../result`` returns it."""
    return json.loads(result_json(store, job_record(store, job_id)))
