"""What a batch job kind is: :class:`JobKind`, whose chunks make the result as JSON
(:class:`JsonJobKind`) or as arrays (:class:`ArrayJobKind`), and :func:`single_step_kind` for
kinds made of one function.

Chunks are planned from the params alone (never from the executor), so a job gives the same
result on the local pool, on Dask, and after a restart that resumes it half-way.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from pydantic import BaseModel, RootModel

from core import (
    Robot,
    robot_to_dict,
)

CHUNK_TARGETS = 1000
"""Targets per chunk of an ik_batch or ik_trajectory job (progress and cancel granularity)."""

Payload = dict[str, Any]
ChunkResult = dict[str, Any]
EncodedChunk = str | bytes
"""A chunk's result as it travels and is stored: JSON text, or NPZ bytes for an
:class:`ArrayJobKind`."""


@dataclass(frozen=True, kw_only=True)
class JobKind:
    """One kind of batch job: what every kind has (:class:`JsonJobKind` and
    :class:`ArrayJobKind` say how its chunks make the result).

    Attributes:
        name: The ``kind`` of ``POST /api/v1/jobs``.
        description: One line for the API docs.
        params_model: Pydantic model of ``params`` (validated at submission).
        result_model: Pydantic model of the result (documents ``/result``).
        plan: (robot, params) -> chunk payloads (picklable: they travel to worker processes
            or Dask workers); deterministic in the params.
        run_chunk: (robot, payload, carry) -> chunk result; runs in a worker process. ``carry``
            is the previous chunk's result for sequential kinds, else None.
        to_csv: result -> CSV text, or None (no CSV export).
        check: (robot, params) -> None, raising ValueError("field: ...") for params that only
            the robot can judge (e.g. tendon bounds); runs at submission.
        render_png: result -> PNG bytes, for kinds with a plot (``/result?format=png``).
        light: A chunk takes milliseconds and little memory (a bounded number of IK solves),
            so a server whose workers are still warming up may run it itself (see
            :mod:`app.jobs.runner`); other kinds always wait for a worker and its memory cap.
    """

    name: str
    description: str
    params_model: type[BaseModel]
    result_model: type[BaseModel]
    plan: Callable[[Robot, dict[str, Any]], list[Payload]]
    run_chunk: Callable[[Robot, Payload, ChunkResult | None], ChunkResult]
    to_csv: Callable[[dict[str, Any]], str] | None = None
    check: Callable[[Robot, dict[str, Any]], None] | None = None
    render_png: Callable[[dict[str, Any]], bytes] | None = None
    light: bool = False


@dataclass(frozen=True, kw_only=True)
class JsonJobKind(JobKind):
    """A kind whose chunks return JSON, combined into the result once all are done.

    Attributes:
        combine: (robot, params, chunk results in order) -> the job result (JSON-able).
        combine_json: Optional fast path for ``combine``: chunk results as JSON texts -> the
            result as JSON text (skips parsing and re-encoding large results).
        sequential: Chunk i + 1 needs chunk i's result (run one at a time, in order).
        exports: Files made from the result besides the PNG plot, by result format (``"npz"``,
            ``"ply"``): (media type, result -> bytes); stored with the result and served at
            ``/result?format=NAME``.
    """

    combine: Callable[[Robot, dict[str, Any], list[ChunkResult]], dict[str, Any]]
    combine_json: Callable[[list[str]], str] | None = None
    sequential: bool = False
    exports: Mapping[str, tuple[str, Callable[[dict[str, Any]], bytes]]] = field(
        default_factory=dict
    )


@dataclass(frozen=True, kw_only=True)
class ArrayJobKind(JobKind):
    """A kind whose chunks return named arrays, one row per item (see
    :mod:`app.jobs.array_result`). Chunks travel and are stored as NPZ, the stored chunks are
    the result (its ``npz`` export joins them); chunks are independent (never sequential).

    Attributes:
        json_of_arrays: The joined arrays -> the result as a JSON-able dict.
        result_arrays: For kinds whose chunks store less than their result shows (values the
            robot derives, constants): (robot, one stored chunk's arrays) -> that chunk's rows
            of the result (what the ``npz`` export holds and ``json_of_arrays`` reads). None:
            the stored arrays are the result's.
    """

    json_of_arrays: Callable[[dict[str, Any]], dict[str, Any]]
    result_arrays: Callable[[Robot, dict[str, Any]], dict[str, Any]] | None = None


Progress = Callable[[float], None]


class ObjectParams(RootModel[dict[str, Any]]):
    """Params as a JSON object, validated by the kind's own function."""


class ObjectResult(RootModel[dict[str, Any]]):
    """A result as a JSON object."""


def single_step_kind(
    *,
    name: str,
    description: str,
    run: Callable[[dict[str, Any], Progress], dict[str, Any]],
    params_model: type[BaseModel] = ObjectParams,
    result_model: type[BaseModel] = ObjectResult,
    check: Callable[[Robot, dict[str, Any]], None] | None = None,
    to_csv: Callable[[dict[str, Any]], str] | None = None,
    render_png: Callable[[dict[str, Any]], bytes] | None = None,
) -> JsonJobKind:
    """A kind that runs as one chunk: ``run(params, progress) -> result`` in a worker.

    ``run`` raises :class:`core.errors.InvalidInput` for bad params (the job fails with that
    message); its progress calls are not reported (the job goes from 0 to 1 when the chunk is done).
    """
    return JsonJobKind(
        name=name,
        description=description,
        params_model=params_model,
        result_model=result_model,
        plan=lambda robot, params: [{"params": params}],
        # The job runs for the server's robot unless its params name another.
        run_chunk=lambda robot, payload, carry: run(
            {**payload["params"], "robot": payload["params"].get("robot") or robot_to_dict(robot)},
            lambda fraction: None,
        ),
        combine=lambda robot, params, chunks: chunks[0],
        to_csv=to_csv,
        check=check,
        render_png=render_png,
    )


def split_chunks(items: Sequence[Any], size: int) -> list[list[Any]]:
    """``items`` in consecutive chunks of at most ``size``."""
    return [list(items[i : i + size]) for i in range(0, len(items), size)]
