"""A done job's result in the format asked for (what ``GET .../result`` and ``python -m app
batch`` return): JSON, a CSV table, or a stored file (PNG plot, NPZ or PLY export)."""

from __future__ import annotations

import gc
import json
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any, TypeVar

from app.jobs.array_result import NPZ_MEDIA_TYPE, arrays_of_npz, joined_arrays, npz_bytes
from app.jobs.kind import ArrayJobKind, JobKind
from app.jobs.registry import JOB_KINDS
from app.jobs.store import JobRecord, JobStore
from app.jobs.worker import encode_json
from app.process.warm_up import robot_from_json
from core.errors import InvalidInput

STORED_FORMATS = ("png", "npz", "ply")
"""Result formats served from files stored with the result (or, for NPZ, made from arrays)."""


T = TypeVar("T")


class JobResultError(RuntimeError):
    """A done job's stored result cannot be read (a damaged database)."""


def result_json(
    store: JobStore, record: JobRecord, *, kinds: Mapping[str, JobKind] = JOB_KINDS
) -> str:
    """The result of the done job ``record`` as JSON text: as stored, or made from its arrays
    (an :class:`ArrayJobKind`)."""
    text = _from_arrays(store, record, kinds.get(record.kind), encode_json)
    return text if text is not None else store.result_json(record.id) or "null"


def _from_arrays(
    store: JobStore,
    record: JobRecord,
    kind: JobKind | None,
    make: Callable[[dict[str, Any]], T],
) -> T | None:
    """``make`` of the result (as the kind's JSON) made from the job's arrays; None for a kind
    without array results, or a job done before its kind kept arrays."""
    chunks = _npz_chunks(store, record, kind)
    if not isinstance(kind, ArrayJobKind) or not chunks:
        return None
    arrays = _result_arrays(store, record, kind, chunks)
    with _collections_paused():
        return make(kind.json_of_arrays(arrays))


def _result_arrays(
    store: JobStore, record: JobRecord, kind: ArrayJobKind, chunks: list[bytes]
) -> dict[str, Any]:
    """The result's arrays from a job's stored NPZ chunks (each shown by the kind's
    ``result_arrays``, if it has one, before they are joined)."""
    parts: list[dict[str, Any]] = [arrays_of_npz(c) for c in chunks]
    if kind.result_arrays is not None:
        robot_json = store.robot_json(record.id)
        if robot_json is None:
            raise JobResultError(f"job {record.id}: its robot is not stored")
        robot = robot_from_json(robot_json)
        parts = [kind.result_arrays(robot, p) for p in parts]
    return joined_arrays(parts)


@contextmanager
def _collections_paused() -> Iterator[None]:
    # The JSON view of 10,000 IK results is about a million new lists and floats, freed by
    # reference counting: collections run meanwhile would walk the server's heap many times
    # (2-3x the build's time) without finding a cycle.
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _npz_chunks(store: JobStore, record: JobRecord, kind: JobKind | None) -> list[bytes]:
    """The NPZ chunks that are the result of a kind with array results (none for other kinds,
    and for a job done before its kind kept arrays: its result is JSON text)."""
    if not isinstance(kind, ArrayJobKind):
        return []
    chunks = store.chunk_results(record.id)
    blobs = [c for c in chunks if isinstance(c, bytes)]
    if len(blobs) != len(chunks):
        raise JobResultError(f"job {record.id}: its stored chunks are not all NPZ arrays")
    return blobs


def result_file(
    store: JobStore,
    record: JobRecord,
    fmt: str,
    *,
    kinds: Mapping[str, JobKind] = JOB_KINDS,
) -> tuple[str, bytes]:
    """(media type, bytes) of the done job ``record``'s result as ``fmt``: json, csv, png,
    npz or ply.

    Raises:
        InvalidInput: the job's kind has no such format (field ``format``).
    """
    kind = kinds.get(record.kind)
    if (
        fmt == "npz"
        and isinstance(kind, ArrayJobKind)
        and (chunks := _npz_chunks(store, record, kind))
    ):
        return NPZ_MEDIA_TYPE, npz_bytes(_result_arrays(store, record, kind, chunks))
    if fmt in STORED_FORMATS:
        stored = store.artifact(record.id, fmt)
        if stored is None:
            what = "plot" if fmt == "png" else "export"
            raise InvalidInput(
                "format", f"a {record.kind} job has no {fmt} {what}; use json or csv"
            )
        return stored
    if fmt not in ("json", "csv"):
        raise InvalidInput("format", f"unknown result format {fmt!r}")
    if fmt == "json":
        return "application/json", result_json(store, record, kinds=kinds).encode()
    if kind is None or kind.to_csv is None:
        raise InvalidInput("format", f"a {record.kind} job has no csv export; use json")
    to_csv = kind.to_csv
    table = _from_arrays(store, record, kind, to_csv)  # without a round trip through JSON text
    if table is None:
        table = to_csv(json.loads(store.result_json(record.id) or "null"))
    return "text/csv", table.encode()
