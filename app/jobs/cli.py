"""``python -m app batch FILE.json``: submit a job file, show progress until done, write the result.

The job file is ``{"kind": "ik_batch" | "ik_trajectory" | "sweep" | ..., "params": {...}}`` as for
``POST /api/v1/jobs``. Without ``--server`` the job runs in this process on the job database
(``--db``); with ``--server URL`` it goes to a running server.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from pydantic import TypeAdapter, ValidationError

from app.jobs.db_lock import DatabaseInUseError
from app.jobs.registry import JOB_KINDS
from app.jobs.results import result_file
from app.jobs.runner import JobRunner
from app.jobs.schemas import job_request_model
from app.jobs.store import JobStore
from app.resources import default_job_database
from app.scenes.robots import DEFAULT_ROBOT_FILE, load_robot
from app.schemas.base import field_path
from core import Robot, robot_to_dict
from core.errors import InvalidInput

if TYPE_CHECKING:
    import httpx

_FINAL = ("done", "failed", "cancelled")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app batch", description="Run a batch job file and write its result."
    )
    parser.add_argument("file", type=Path, help="job file: {'kind': ..., 'params': {...}}")
    parser.add_argument("--server", help="URL of a running server, e.g. http://127.0.0.1:8000")
    parser.add_argument(
        "--db",
        type=Path,
        default=None,
        metavar="PATH",
        help="job database (in-process; default: the server's, studio.db in "
        "$XDG_DATA_HOME/origami-studio, else ~/.local/share/origami-studio)",
    )
    parser.add_argument("--robot", type=Path, default=DEFAULT_ROBOT_FILE, help="robot file")
    parser.add_argument("--dask-scheduler", help="tcp://HOST:PORT of a Dask cluster (in-process)")
    parser.add_argument("--api-token", help="bearer token of the server")
    parser.add_argument(
        "--out",
        type=Path,
        help="result file (default FILE.result.json; .csv, .png, .npz, .ply by suffix)",
    )
    parser.add_argument("--format", choices=("json", "csv", "png", "npz", "ply"), default=None)
    parser.add_argument(
        "--poll", type=float, default=None, help="seconds between polls (default 0.2; 0.02 local)"
    )
    return parser


def _bar(info: dict[str, Any], width: int = 30) -> str:
    progress = float(info.get("progress") or 0.0)
    filled = round(progress * width)
    return f"\r[{'#' * filled}{'.' * (width - filled)}] {100 * progress:5.1f}%  {info['status']:<9}"


def _format_of(args: argparse.Namespace) -> str:
    if args.format:
        return args.format
    if args.out is not None and args.out.suffix.lower() in (".csv", ".png", ".npz", ".ply"):
        return args.out.suffix.lower()[1:]
    return "json"


class _Backend(Protocol):
    def submit(self, job: Any) -> str: ...
    def status(self, job_id: str) -> dict[str, Any]: ...
    def result(self, job_id: str, fmt: str) -> bytes: ...


class _RejectedError(Exception):
    pass


class _HttpBackend:
    """A running server."""

    def __init__(self, client: httpx.Client) -> None:
        self.client = client

    def submit(self, job: Any) -> str:
        response = self.client.post("/api/v1/jobs", json=job)
        if response.status_code != 202:
            try:
                body = response.json()
                message = body.get("message") or body.get("detail")
            except ValueError:
                message = response.text
            raise _RejectedError(f"job rejected ({response.status_code}): {message}")
        return response.json()["id"]

    def status(self, job_id: str) -> dict[str, Any]:
        response = self.client.get(f"/api/v1/jobs/{job_id}")
        response.raise_for_status()
        return response.json()

    def result(self, job_id: str, fmt: str) -> bytes:
        response = self.client.get(f"/api/v1/jobs/{job_id}/result", params={"format": fmt})
        if response.status_code != 200:
            raise _RejectedError(f"result unavailable ({response.status_code}): {response.text}")
        return response.content


class _LocalBackend:
    """The job store and a runner in this process, validated exactly as the API does."""

    def __init__(self, store: JobStore, robot: Robot) -> None:
        self.store = store
        self.robot = robot
        self.chunk_counts: dict[str, int] = {}
        """Chunks each job submitted here plans into."""

    def submit(self, job: Any) -> str:
        # Only the job's own kind is imported and its model built (when the kind is known).
        name = job.get("kind") if isinstance(job, dict) else None
        kinds = (
            {name: JOB_KINDS[name]} if isinstance(name, str) and name in JOB_KINDS else JOB_KINDS
        )
        try:
            body = TypeAdapter(job_request_model(kinds)).validate_python(job)
        except ValidationError as exc:
            lines = [f"{field_path(e['loc'])}: {e['msg']}" for e in exc.errors()[:3]]
            raise _RejectedError("invalid job file: " + "; ".join(lines)) from exc
        kind = JOB_KINDS[body.kind]
        params = body.params.model_dump(mode="json")
        if kind.check is not None:
            try:
                kind.check(self.robot, params)
            except ValueError as exc:
                raise _RejectedError(f"invalid job file: params.{exc}") from exc
        job_id = self.store.submit(kind.name, params, robot_to_dict(self.robot))
        self.chunk_counts[job_id] = len(kind.plan(self.robot, params))
        return job_id

    def status(self, job_id: str) -> dict[str, Any]:
        record = self.store.get(job_id)
        assert record is not None
        return {
            "status": record.status,
            "progress": record.progress,
            "error": record.error,
            "elapsed": None
            if record.started_at is None
            else (record.finished_at or time.time()) - record.started_at,
        }

    def result(self, job_id: str, fmt: str) -> bytes:
        record = self.store.get(job_id)
        assert record is not None
        try:
            return result_file(self.store, record, fmt)[1]
        except InvalidInput as exc:
            raise _RejectedError(exc.message) from exc


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code (0 done, 1 failed or cancelled, 2 bad input)."""
    args = _parser().parse_args(argv)
    try:
        job = json.loads(args.file.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        print(f"error: cannot read job file {args.file}: {exc}", file=sys.stderr)
        return 2
    fmt = _format_of(args)
    out = args.out or args.file.with_suffix(f".result.{fmt}")
    if args.server:
        import httpx  # only for a server: a local run starts faster without it

        headers = {"Authorization": f"Bearer {args.api_token}"} if args.api_token else {}
        with httpx.Client(base_url=args.server.rstrip("/"), headers=headers, timeout=60) as client:
            poll = 0.2 if args.poll is None else args.poll
            return _run(_HttpBackend(client), job, out=out, fmt=fmt, poll=poll)
    try:
        robot = load_robot(args.robot)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    store = JobStore(args.db if args.db is not None else default_job_database())
    backend = _LocalBackend(store, robot)
    try:
        job_id = backend.submit(job)  # validate before paying for the worker pool
    except _RejectedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    # A job of one chunk would get one pool worker anyway: run it here, without spawning
    # (and warming up) worker processes.
    in_process = args.dask_scheduler is None and backend.chunk_counts[job_id] == 1
    poll = 0.02 if args.poll is None else args.poll
    runner = JobRunner(
        store, robot=robot, dask_scheduler=args.dask_scheduler, in_process=in_process
    )
    try:
        runner.start()
    except DatabaseInUseError as exc:
        print(f"error: {exc}; or submit to it with --server URL", file=sys.stderr)
        return 2
    with runner:
        runner.wake()
        return _run(backend, job, out=out, fmt=fmt, poll=poll, job_id=job_id)


def _run(
    backend: _Backend,
    job: Any,
    *,
    out: Path,
    fmt: str,
    poll: float,
    job_id: str | None = None,
) -> int:
    try:
        job_id = job_id or backend.submit(job)
    except _RejectedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"job {job_id} ({job.get('kind')}) queued", file=sys.stderr)
    while True:
        info = backend.status(job_id)
        print(_bar(info), end="", file=sys.stderr, flush=True)
        if info["status"] in _FINAL:
            break
        time.sleep(poll)
    print(file=sys.stderr)
    if info["status"] != "done":
        print(f"job {info['status']}: {info.get('error') or ''}", file=sys.stderr)
        return 1
    try:
        data = backend.result(job_id, fmt)
    except _RejectedError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_bytes(data)
    print(f"result written to {out} ({info.get('elapsed') or 0:.2f} s)", file=sys.stderr)
    return 0
