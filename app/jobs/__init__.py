"""Batch jobs: kinds, the SQLite store, the runner (process pool or Dask), the worker entry
points, results in each format (``results``; array results as NPZ: ``array_result``) and the
``python -m app batch`` client.

Names are imported from their own module on first use, so ``python -m app batch`` and a job
worker import only what they run.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.jobs.kind import CHUNK_TARGETS, ArrayJobKind, JobKind, JsonJobKind, single_step_kind
    from app.jobs.registry import JOB_KINDS
    from app.jobs.runner import JobRunner
    from app.jobs.store import JOB_STATUSES, JobRecord, JobStatus, JobStore
    from app.jobs.worker import execute_chunk, warm_up

_MODULE_OF = {
    "CHUNK_TARGETS": "kind",
    "ArrayJobKind": "kind",
    "JobKind": "kind",
    "JsonJobKind": "kind",
    "single_step_kind": "kind",
    "JOB_KINDS": "registry",
    "JobRunner": "runner",
    "JOB_STATUSES": "store",
    "JobRecord": "store",
    "JobStatus": "store",
    "JobStore": "store",
    "execute_chunk": "worker",
    "warm_up": "worker",
}

__all__ = [
    "CHUNK_TARGETS",
    "JOB_KINDS",
    "JOB_STATUSES",
    "ArrayJobKind",
    "JobKind",
    "JobRecord",
    "JobRunner",
    "JobStatus",
    "JobStore",
    "JsonJobKind",
    "execute_chunk",
    "single_step_kind",
    "warm_up",
]


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
