"""Bodies of the /api/v1/jobs endpoints."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import UTC, datetime
from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, Field, create_model

from app.jobs.kind import JobKind
from app.jobs.store import JobRecord, JobStatus
from app.schemas.base import StrictModel


def job_request_model(kinds: Mapping[str, JobKind]) -> Any:
    """The POST /jobs body: a union of ``{"kind": <name>, "params": <its params>}`` over the
    registered kinds, discriminated by ``kind`` (so the schema documents each kind's params)."""
    variants = [
        create_model(
            f"{''.join(p.title() for p in name.split('_'))}Job",
            __base__=StrictModel,
            __doc__=kind.description,
            kind=(Literal[name], Field(description="Job kind.")),  # type: ignore[valid-type]
            params=(kind.params_model, Field(description=f"Params of a {name} job.")),
            # built now even while the server defers models (app.process.startup): else the first
            # POST /jobs would build every kind's params validator on the event loop
            __cls_kwargs__={"defer_build": False},
        )
        for name, kind in kinds.items()
    ]
    if len(variants) == 1:
        return variants[0]
    return Annotated[Union[tuple(variants)], Field(discriminator="kind")]  # noqa: UP007


def job_result_schema(kinds: Mapping[str, JobKind]) -> dict[str, Any]:
    """OpenAPI content of GET /jobs/{id}/result: JSON (one of the kinds' results), CSV, PNG."""
    return {
        "application/json": {
            "schema": {
                "anyOf": [
                    {"$ref": f"#/components/schemas/{k.result_model.__name__}"}
                    for k in kinds.values()
                ]
            }
        },
        "text/csv": {"schema": {"type": "string"}},
        "image/png": {"schema": {"type": "string", "format": "binary"}},
        "application/octet-stream": {"schema": {"type": "string", "format": "binary"}},
    }


class JobCreated(BaseModel):
    """A job accepted into the queue (already on disk)."""

    id: str = Field(description="Job id.")
    kind: str = Field(description="Job kind.")
    status: JobStatus = Field(description="'queued'.")


def _time(t: float | None) -> datetime | None:
    return None if t is None else datetime.fromtimestamp(t, tz=UTC)


class JobInfo(BaseModel):
    """A job's state."""

    id: str = Field(description="Job id.")
    kind: str = Field(description="Job kind.")
    status: JobStatus = Field(description="queued, running, done, failed or cancelled.")
    progress: float = Field(ge=0, le=1, description="Fraction done, 0..1.")
    chunks_done: int = Field(description="Chunks finished.")
    chunks_total: int | None = Field(description="Chunks planned (null until planned).")
    attempts: int = Field(description="Times a runner picked the job up (> 1 after a restart).")
    created_at: datetime = Field(description="Submission time (UTC).")
    started_at: datetime | None = Field(description="First start (UTC).")
    finished_at: datetime | None = Field(description="End time (UTC).")
    elapsed: float | None = Field(description="Seconds from first start to end (or to now).")
    error: str | None = Field(description="Why the job failed.")
    note: str | None = Field(
        default=None,
        description="What a running job waits for, e.g. 'waiting for the Dask scheduler'.",
    )

    @classmethod
    def from_record(cls, record: JobRecord, *, now: float) -> JobInfo:
        """From the store's record."""
        end = record.finished_at if record.finished_at is not None else now
        return cls(
            id=record.id,
            kind=record.kind,
            status=record.status,
            progress=min(max(record.progress, 0.0), 1.0),
            chunks_done=record.chunks_done,
            chunks_total=record.chunks_total,
            attempts=record.attempts,
            created_at=datetime.fromtimestamp(record.created_at, tz=UTC),
            started_at=_time(record.started_at),
            finished_at=_time(record.finished_at),
            elapsed=None if record.started_at is None else max(end - record.started_at, 0.0),
            error=record.error,
            note=record.note,
        )


class JobList(BaseModel):
    """Jobs, newest first."""

    jobs: list[JobInfo]


ResultFormat = Literal["json", "csv", "png", "npz", "ply"]
