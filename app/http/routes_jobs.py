"""Batch jobs: POST/GET /api/v1/jobs, GET/DELETE /api/v1/jobs/{id}, GET .../result."""

from __future__ import annotations

import time
from typing import Annotated, Any

from fastapi import APIRouter, Body, HTTPException, Query, Response

from app.http.context import ApiContext, Context
from app.http.errors import invalid
from app.jobs.results import result_file
from app.jobs.schemas import (
    JobCreated,
    JobInfo,
    JobList,
    ResultFormat,
    job_request_model,
    job_result_schema,
)
from app.jobs.store import JOB_STATUSES, JobRecord, JobStatus
from app.schemas.base import ErrorMessage
from core import robot_to_dict
from core.errors import InvalidInput

_STATUS_FILTER = f"Only these statuses ({', '.join(JOB_STATUSES)})."
_FORMAT = (
    "json, csv, png (kinds with a plot, e.g. sweep), npz (workspace, ik_batch) or ply (workspace)."
)
_NOT_FOUND = {"model": ErrorMessage, "description": "No such job."}


def build_router(context: ApiContext) -> APIRouter:
    """The job routes for the context's job kinds."""
    router = APIRouter(prefix="/jobs", tags=["jobs"])
    JobRequest = job_request_model(context.kinds)

    def record_or_404(ctx: ApiContext, job_id: str) -> JobRecord:
        record = ctx.store.get(job_id)
        if record is None:
            raise HTTPException(status_code=404, detail=f"no job with id {job_id!r}")
        return record

    def submit(
        response: Response,
        body: Annotated[Any, Body()],
        ctx: Context,
    ) -> JobCreated:
        """Queue a job; it is on disk when this returns and survives restarts."""
        kind = ctx.kinds[body.kind]
        params: dict[str, Any] = body.params.model_dump(mode="json")
        if kind.check is not None:
            try:
                kind.check(ctx.robot, params)
            except InvalidInput as exc:
                invalid(("body", "params", exc.root), str(exc))
        job_id = ctx.store.submit(kind.name, params, robot_to_dict(ctx.robot))
        if ctx.runner is not None:
            ctx.runner.wake()
        response.headers["Location"] = f"{router.prefix}/{job_id}"
        return JobCreated(id=job_id, kind=kind.name, status="queued")

    # The body type is built at run time from the registered kinds.
    submit.__annotations__["body"] = JobRequest
    router.post("", status_code=202, response_model=JobCreated, summary="Submit a job")(submit)

    @router.get("", response_model=JobList, summary="List jobs")
    def list_jobs(
        ctx: Context,
        status: Annotated[list[JobStatus] | None, Query(description=_STATUS_FILTER)] = None,
        kind: Annotated[str | None, Query(max_length=64, description="Only this kind.")] = None,
        limit: Annotated[int, Query(ge=1, le=1000, description="Most jobs returned.")] = 100,
        offset: Annotated[int, Query(ge=0, le=1_000_000, description="Jobs skipped.")] = 0,
    ) -> JobList:
        """Jobs, newest first."""
        now = time.time()
        records = ctx.store.list_jobs(statuses=status, kind=kind, limit=limit, offset=offset)
        return JobList(jobs=[JobInfo.from_record(r, now=now) for r in records])

    @router.get(
        "/{job_id}",
        response_model=JobInfo,
        responses={404: _NOT_FOUND},
        summary="A job's status and progress",
    )
    def get_job(job_id: str, ctx: Context) -> JobInfo:
        """Status, progress 0..1, timings and error message."""
        return JobInfo.from_record(record_or_404(ctx, job_id), now=time.time())

    @router.delete(
        "/{job_id}",
        response_model=JobInfo,
        responses={
            404: _NOT_FOUND,
            409: {"model": ErrorMessage, "description": "The job has already finished."},
        },
        summary="Cancel a job",
    )
    def cancel_job(job_id: str, ctx: Context) -> JobInfo:
        """Cancel a queued or running job (running chunks finish, nothing more starts)."""
        record = record_or_404(ctx, job_id)
        if not ctx.store.cancel(job_id):
            raise HTTPException(
                status_code=409, detail=f"job {job_id} has already finished ({record.status})"
            )
        if ctx.runner is not None:
            ctx.runner.wake()
        return JobInfo.from_record(record_or_404(ctx, job_id), now=time.time())

    @router.get(
        "/{job_id}/result",
        response_class=Response,
        responses={
            200: {"description": "The result.", "content": job_result_schema(context.kinds)},
            404: _NOT_FOUND,
            409: {"model": ErrorMessage, "description": "The job is not done."},
        },
        summary="A done job's result (JSON, CSV, PNG, NPZ or PLY)",
    )
    def get_result(
        job_id: str,
        ctx: Context,
        format: Annotated[ResultFormat, Query(description=_FORMAT)] = "json",
    ) -> Response:
        """The result as JSON (the kind's result), a CSV table, a PNG plot or an NPZ / PLY file."""
        record = record_or_404(ctx, job_id)
        if record.status != "done":
            raise HTTPException(
                status_code=409,
                detail=f"job {job_id} is {record.status}"
                + (f": {record.error}" if record.error else "")
                + "; a result exists only when it is done",
            )
        try:
            media_type, data = result_file(ctx.store, record, format, kinds=ctx.kinds)
        except InvalidInput as exc:
            invalid(("query", "format"), exc.message)
        headers = (
            {}
            if format in ("json", "png")
            else {
                "Content-Disposition": f'attachment; filename="{record.kind}-{job_id[:8]}.{format}"'
            }
        )
        return Response(content=data, media_type=media_type, headers=headers)

    return router
