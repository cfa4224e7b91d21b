"""The FastAPI app under ``/api/v1``: kinematics, the live studio, batch jobs, grow-to-shape,
LED paths and the reachable workspace. Every router is ``build_router(context)`` in
:data:`ROUTERS`."""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import AsyncIterator, Callable, Iterable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from pathlib import Path
from typing import Any

import anyio.to_thread
from fastapi import APIRouter, Depends, FastAPI
from fastapi.exceptions import RequestValidationError
from pydantic import BaseModel
from pydantic.json_schema import JsonSchemaMode, models_json_schema
from starlette.exceptions import HTTPException as StarletteHTTPException

from app.http import (
    routes_device,
    routes_grow,
    routes_jobs,
    routes_kinematics,
    routes_paths,
    routes_robot,
    routes_studio,
    routes_workspace,
)
from app.http.compute import ComputePool
from app.http.context import ApiContext
from app.http.docs_pages import add_docs_pages
from app.http.errors import (
    database_error_handler,
    http_error_handler,
    validation_error_handler,
)
from app.http.front_door import FrontDoor, check_token
from app.http.limits import MAX_BODY_BYTES, BodySizeLimit, bearer_guard
from app.http.login import build_login_router
from app.http.routes_kinematics import warm_up_ik
from app.http.server_limits import BODY_TIMEOUT, BodyDeadline
from app.http.sessions import Sessions
from app.http.studio_proxy import build_studio_proxy_router
from app.http.token_attempts import TokenAttempts
from app.jobs.registry import JOB_KINDS
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from app.live.port import StudioPort
from app.resources import default_job_database
from app.schemas.base import ErrorMessage
from core import Robot
from core.kernel_cache import cache_directory

API_PREFIX = "/api/v1"

RouterFactory = Callable[[ApiContext], APIRouter]

ROUTERS: list[RouterFactory] = [
    routes_robot.build_router,
    routes_kinematics.build_router,
    routes_studio.build_router,
    routes_device.build_router,
    routes_jobs.build_router,
    routes_grow.build_router,
    routes_paths.build_router,
    routes_workspace.build_router,
]
"""Every router of /api/v1, each built from the API context."""

Lifespan = Callable[[FastAPI], AbstractAsyncContextManager[Any]]


def create_api(
    *,
    robot: Robot,
    studio: StudioPort | None = None,
    db_path: Path | None = None,
    dask_scheduler: str | None = None,
    api_token: str | None = None,
    trusted_hosts: Iterable[str] | None = None,
    lifespan: Lifespan | None = None,
    max_workers: int | None = None,
    compute: ComputePool | None = None,
    body_timeout: float = BODY_TIMEOUT,
    token_attempts: TokenAttempts | None = None,
    sessions: Sessions | None = None,
    workers_after: threading.Event | None = None,
) -> FastAPI:
    """The FastAPI app. Its lifespan runs the job runner (and ``lifespan``, inside it).

    While the kernel cache is on, heavy requests and job chunks that come before the first
    worker is warm run in this process (:class:`~app.http.compute.ComputePool`,
    :class:`~app.jobs.runner.JobRunner`).

    Args:
        robot: The robot every request plans for.
        studio: The live studio, or None (then /api/v1/studio answers 503).
        db_path: SQLite job database (created if missing); None:
            :func:`app.resources.default_job_database`.
        dask_scheduler: "tcp://HOST:PORT" to run jobs on a Dask cluster; None for local
            processes.
        api_token: If set (at least
            :data:`~app.http.front_door.MIN_TOKEN_LENGTH` characters), every route but the
            login page requires ``Authorization: Bearer <token>`` or a session cookie
            ``POST /login`` sets.
        trusted_hosts: ``Host`` header values accepted (e.g.
            :func:`app.http.front_door.loopback_hosts`); None accepts any.
        lifespan: Optional factory app -> async context manager entered after the job runner
            starts and left before it stops (e.g. the viser studio).
        max_workers: Local process-pool size; default the number of cores.
        compute: The pool running CPU-heavy requests; default one process per core (kernels of
            ``robot`` warm), 30 s timeout.
        body_timeout: Seconds a request may take to send its body (then 408).
        token_attempts: Failed token attempts per client address, which earn a growing wait
            (429); default :class:`~app.http.token_attempts.TokenAttempts` (5 free, then 1 s
            doubling to 300 s).
        sessions: The browser sessions ``POST /login`` opens; default
            :class:`~app.http.sessions.Sessions` (12 h each, in memory).
        workers_after: The compute and job worker processes spawn once this is set
            (``serve``: once the studio is up), a task needs one, or after 10 s, while heavy
            requests and light job chunks can run in this process meanwhile; None: at start.

    Raises:
        InvalidInput: ``api_token`` is too short (field ``api_token``).
    """
    if api_token is not None:
        check_token(api_token, option="api_token")
    attempts = token_attempts if token_attempts is not None else TokenAttempts()
    sessions = sessions if sessions is not None else Sessions()
    compute = compute or ComputePool()
    if compute.robot is None:
        compute.robot = robot  # its workers warm up this robot's kernels
    compute.warm_up_in_server(warm_up_ik)  # and so does this process, until a worker is ready
    if workers_after is not None:
        compute.defer_workers(workers_after)
    store = JobStore(db_path if db_path is not None else default_job_database())
    context = ApiContext(robot=robot, store=store, studio=studio, compute=compute)
    context.kinds = dict(JOB_KINDS)

    @asynccontextmanager
    async def app_lifespan(app: FastAPI) -> AsyncIterator[None]:
        runner = JobRunner(
            context.store,
            robot=robot,
            dask_scheduler=dask_scheduler,
            max_workers=max_workers,
            # as the compute pool: a job submitted at start runs here until a worker is warm
            in_server_until_ready=cache_directory() is not None,
            workers_after=workers_after,
        )
        await anyio.to_thread.run_sync(runner.start)
        context.runner = runner
        compute.start()  # workers spawn and warm up in the background
        try:
            if lifespan is None:
                yield
            else:
                async with lifespan(app):
                    yield
        finally:
            context.runner = None
            await anyio.to_thread.run_sync(runner.stop)
            context.compute.shutdown()

    app = FastAPI(
        title="Origami Studio API",
        version="1",
        summary="Kinematics, inverse kinematics, the live studio and batch jobs for the "
        "origami continuum robot (SI units: m, rad, s).",
        lifespan=app_lifespan,
        docs_url=None,  # served offline by add_docs_pages
        redoc_url=None,
        # FastAPI's OpenTelemetry layer found a logger provider and ran on every request (~10%
        # of the event loop's time per request); nothing here exports telemetry.
        telemetry={"tracing": False, "metrics": False, "logs": False, "operation_spans": False},
    )
    app.state.context = context
    app.add_middleware(BodySizeLimit, max_bytes=MAX_BODY_BYTES)
    app.add_middleware(BodyDeadline, timeout=body_timeout)
    # Outermost (added last): Host, Origin, credentials and content type before any body.
    app.add_middleware(
        FrontDoor,
        token=api_token,
        sessions=sessions,
        trusted_hosts=trusted_hosts,
        attempts=attempts,
    )
    app.add_exception_handler(RequestValidationError, validation_error_handler)
    app.add_exception_handler(sqlite3.Error, database_error_handler)
    app.add_exception_handler(StarletteHTTPException, http_error_handler)
    guards = [Depends(bearer_guard(api_token, sessions=sessions))] if api_token else []
    responses: dict[int | str, dict[str, Any]] = {
        403: {"model": ErrorMessage, "description": "Another origin, or an unknown Host."},
        413: {"model": ErrorMessage, "description": "Request body too large."},
        415: {"model": ErrorMessage, "description": "A body that is not JSON."},
    }
    if api_token:
        responses[401] = {"model": ErrorMessage, "description": "Missing or wrong API token."}
        responses[429] = {
            "model": ErrorMessage,
            "description": "Too many wrong API tokens from this address: wait Retry-After s.",
        }
    for build in ROUTERS:
        app.include_router(
            build(context), prefix=API_PREFIX, dependencies=guards, responses=responses
        )
    app.include_router(routes_paths.build_pages_router(context))  # GET /draw
    app.include_router(build_studio_proxy_router())  # /studio/: the page and its websocket
    if api_token:
        login = build_login_router(api_token, attempts=attempts, sessions=sessions)
        app.include_router(login)  # /login, /logout
    add_docs_pages(app, api_prefix=API_PREFIX)  # /, /api/v1, /docs and /redoc, offline
    _document_job_results(app, context)
    return app


def _document_job_results(app: FastAPI, context: ApiContext) -> None:
    """Add the job kinds' result models to the OpenAPI components (GET .../result refers
    to them)."""
    base_openapi = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is not None:
            return app.openapi_schema
        schema = base_openapi()
        models: list[tuple[type[BaseModel], JsonSchemaMode]] = [
            (k.result_model, "serialization") for k in context.kinds.values()
        ]
        bodies: list[tuple[type[BaseModel], JsonSchemaMode]] = [
            (m, "validation") for m in routes_kinematics.BODY_MODELS
        ]  # read from the raw body in a compute worker: no route parameter documents them
        models += bodies
        _, defs = models_json_schema(models, ref_template="#/components/schemas/{model}")
        components = schema.setdefault("components", {}).setdefault("schemas", {})
        for name, definition in defs.get("$defs", {}).items():
            components.setdefault(name, definition)
        app.openapi_schema = schema
        return schema

    app.openapi = openapi  # type: ignore[method-assign]
