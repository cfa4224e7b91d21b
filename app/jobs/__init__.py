"""Batch jobs: kinds, the SQLite store, the runner (process pool or Dask), the worker entry
points and the ``python -m app batch`` client."""

from app.jobs.kind import CHUNK_TARGETS, JobKind, single_step_kind
from app.jobs.registry import JOB_KINDS
from app.jobs.runner import JobRunner
from app.jobs.store import JOB_STATUSES, JobRecord, JobStatus, JobStore
from app.jobs.worker import execute_chunk, warm_up

__all__ = [
    "CHUNK_TARGETS",
    "JOB_KINDS",
    "JOB_STATUSES",
    "JobKind",
    "JobRecord",
    "JobRunner",
    "JobStatus",
    "JobStore",
    "execute_chunk",
    "single_step_kind",
    "warm_up",
]
