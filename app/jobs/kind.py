"""What a batch job kind is: :class:`JobKind`, and :func:`single_step_kind` for kinds made of one
function.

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
"""A chunk's result as it travels and is stored: JSON text, or NPZ bytes for a kind with
:attr:`JobKind.json_of_arrays`."""


@dataclass(frozen=True)
class JobKind:
    """One kind of batch job.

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
        combine: (robot, params, chunk results in order) -> the job result (JSON-able); for
            kinds of JSON chunks (every kind without ``json_of_arrays``).
        check: (robot, params) -> None, raising ValueError("field: ...") for params that only
            the robot can judge (e.g. tendon bounds); runs at submission.
        render_png: result -> PNG bytes, for kinds with a plot (``/result?format=png``).
        sequential: Chunk i + 1 needs chunk i's result (run one at a time, in order).
        combine_json: Optional fast path for ``combine``: chunk results as JSON texts -> the
            result as JSON text (skips parsing and re-encoding large results).
        exports: Files made from the result besides the PNG plot, by result format (``"npz"``,
            ``"ply"``): (media type, result -> bytes); stored with the result and served at
            ``/result?format=NAME``.
        light: A chunk takes milliseconds and little memory (a bounded number of IK solves),
            so a server whose workers are still warming up may run it itself (see
            :mod:`app.jobs.runner`); other kinds always wait for a worker and its memory cap.
        json_of_arrays: For kinds whose chunks return named arrays, one row per item (see
            :mod:`app.jobs.array_result`): the joined arrays -> the result as JSON-able dict.
            Chunks then travel and are stored as NPZ, the stored chunks are the result (its
            ``npz`` export joins them), ``exports`` are not used, and the kind has no
            ``combine`` or ``combine_json`` and cannot be ``sequential``.
        result_arrays: For kinds with ``json_of_arrays`` whose chunks store less than their
            result shows (values the robot derives, constants): (robot, one stored chunk's
            arrays) -> that chunk's rows of the result (what the ``npz`` export holds and
            ``json_of_arrays`` reads). None: the stored arrays are the result's.
    """

    name: str
    description: str
    params_model: type[BaseModel]
    result_model: type[BaseModel]
    plan: Callable[[Robot, dict[str, Any]], list[Payload]]
    run_chunk: Callable[[Robot, Payload, ChunkResult | None], ChunkResult]
    to_csv: Callable[[dict[str, Any]], str] | None
    combine: Callable[[Robot, dict[str, Any], list[ChunkResult]], dict[str, Any]] | None = None
    check: Callable[[Robot, dict[str, Any]], None] | None = None
    render_png: Callable[[dict[str, Any]], bytes] | None = None
    sequential: bool = False
    combine_json: Callable[[list[str]], str] | None = None
    exports: Mapping[str, tuple[str, Callable[[dict[str, Any]], bytes]]] = field(
        default_factory=dict
    )
    light: bool = False
    json_of_arrays: Callable[[dict[str, Any]], dict[str, Any]] | None = None
    result_arrays: Callable[[Robot, dict[str, Any]], dict[str, Any]] | None = None

    def __post_init__(self) -> None:
        if self.json_of_arrays is None and self.combine is None:
            raise TypeError(f"job kind {self.name!r}: JSON chunks need a combine")
        if self.json_of_arrays is not None and (
            self.combine is not None or self.combine_json is not None or self.sequential
        ):
            raise TypeError(
                f"job kind {self.name!r}: array chunks are the result (no combine, not sequential)"
            )
        if self.result_arrays is not None and self.json_of_arrays is None:
            raise TypeError(f"job kind {self.name!r}: result_arrays needs array chunks")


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
) -> JobKind:
    """A kind that runs as one chunk: ``run(params, progress) -> result`` in a worker.

    ``run`` raises :class:`core.errors.InvalidInput` for bad params (the job fails with that
    message); its progress calls are not reported (the job goes from 0 to 1 when the chunk is done).
    """
    return JobKind(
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
