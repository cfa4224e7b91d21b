"""What every route needs: the robot, the studio, the job store and runner."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Annotated, Any, Protocol

from fastapi import Depends, HTTPException, Request

from app.http.compute import ComputePool
from app.jobs.kind import JobKind
from app.jobs.registry import JOB_KINDS
from app.jobs.runner import JobRunner
from app.jobs.store import JobStore
from app.live.port import DrawingDesk, StudioPort
from core import Robot

if TYPE_CHECKING:
    from app.schemas.studio_work import StudioWork


class WorkPort(Protocol):
    """The studio's work as the REST API sees it (the studio's work keeper)."""

    def capture(self) -> StudioWork:
        """The work shown now."""
        ...

    def load(self, data: StudioWork) -> list[str]:
        """Show ``data``'s work in place of the current one; what was not taken as it was.

        Raises:
            InvalidInput: a field is wrong (named); nothing changes.
        """
        ...


@dataclass
class ApiContext:
    """Shared state of one API instance (``app.state.context``); every router is built from it."""

    robot: Robot
    store: JobStore
    studio: StudioPort | None = None
    kinds: dict[str, JobKind] = field(default_factory=lambda: dict(JOB_KINDS))
    runner: JobRunner | None = None
    compute: ComputePool = field(default_factory=ComputePool)
    """Runs the CPU-heavy work of requests off the event loop."""
    studio_starting: bool = False
    """The live studio is still being built: its routes answer 503 "starting" meanwhile."""
    drawing_desk: DrawingDesk | None = None
    """The studio's LED paths, in this process: every ``POST /drawings`` shows its strokes
    there at once, and ``POST /studio/led-plan`` plans them there."""
    latest_drawing: dict[str, Any] | None = None
    """The last ``POST /drawings`` response (base frame, m)."""
    studio_work: WorkPort | None = None
    """The studio's work (``/api/v1/studio/work``), once the studio is up."""


async def get_context(request: Request) -> ApiContext:
    """FastAPI dependency: the API's context."""
    return request.app.state.context


async def get_studio(request: Request) -> StudioPort:
    """FastAPI dependency: the live studio, or 503 when this server runs without one or while
    it starts."""
    context: ApiContext = request.app.state.context
    studio = context.studio
    if context.studio_starting:
        raise HTTPException(
            status_code=503,
            detail="the studio is starting: retry in a moment",
            headers={"Retry-After": "1"},
        )
    if studio is None:
        raise HTTPException(
            status_code=503,
            detail="no live studio on this server: start it with 'python -m app serve' to use "
            "/api/v1/studio",
        )
    return studio


async def get_work(request: Request) -> WorkPort:
    """FastAPI dependency: the studio's work; 503 as :func:`get_studio`, 404 for a studio
    that has none (one driven from outside the viser studio)."""
    await get_studio(request)
    work = request.app.state.context.studio_work
    if work is None:
        raise HTTPException(status_code=404, detail="this studio has no work to keep")
    return work


async def get_stop_target(request: Request) -> StudioPort:
    """FastAPI dependency: what an e-stop stops, even while the studio is being built (the
    controller and its device exist before the studio does); 503 only on a server without a
    live studio at all."""
    studio = request.app.state.context.studio
    if studio is None:
        raise HTTPException(
            status_code=503,
            detail="no live studio on this server: there is no arm to stop",
        )
    return studio


Context = Annotated[ApiContext, Depends(get_context)]
"""Route parameter type: the API context."""

Studio = Annotated[StudioPort, Depends(get_studio)]
"""Route parameter type: the live studio (503 without one)."""

Work = Annotated[WorkPort, Depends(get_work)]
"""Route parameter type: the studio's work (503 without a studio)."""

StopTarget = Annotated[StudioPort, Depends(get_stop_target)]
"""Route parameter type of the e-stop routes: the live studio, built or still starting."""
