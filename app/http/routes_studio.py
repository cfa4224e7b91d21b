"""The live studio: /api/v1/studio/state, /target, /play, /led-plan, /payload, /twin/reset,
/stop, /work
(503 without a studio)."""

from __future__ import annotations

from typing import Any

import anyio.to_thread
import numpy as np
from fastapi import APIRouter, HTTPException
from fastapi.responses import Response

from app.devices.measurements import NoPayload, NoTwin
from app.devices.motion_refused import MotionRefused
from app.http.context import ApiContext, Context, StopTarget, Studio, Work
from app.http.errors import invalid, invalid_input, motion_refused
from app.http.stop_requests import stop_and_read, stop_threads
from app.live.target_reach import TargetOutOfReach
from app.paths.exports import plan_to_dict
from app.paths.plan_refused import PlanRefused
from app.schemas.base import ErrorMessage
from app.schemas.ik import TargetIn
from app.schemas.studio import PayloadRequest, PlayRequest, StudioAck, StudioState
from app.schemas.studio_work import StudioWork, WorkLoaded, work_to_json
from core.errors import InvalidInput

_NO_STUDIO: dict[int | str, dict[str, Any]] = {
    503: {"model": ErrorMessage, "description": "This server runs without a live studio."}
}
_REFUSED: dict[int | str, dict[str, Any]] = {
    409: {"model": ErrorMessage, "description": "Motion refused: the e-stop is active."}
}
_NO_WORK: dict[int | str, dict[str, Any]] = {
    404: {"model": ErrorMessage, "description": "This studio has no work to keep."}
}


def build_router(context: ApiContext) -> APIRouter:
    """The studio routes."""
    router = APIRouter(prefix="/studio", tags=["studio"], responses=_NO_STUDIO)
    threads = stop_threads()

    @router.get("/state", response_model=StudioState, summary="Live studio state")
    def state(studio: Studio) -> dict[str, Any]:
        """Teleop target, commanded and measured tendons, device status and the measured
        arm's clearance to the scene (SI units)."""
        raw = studio.state()
        return {
            "target": raw.get("target"),
            "commanded_tendons": raw.get("commanded_tendons"),
            "measured_tendons": raw.get("measured_tendons"),
            "device": raw.get("device") or {},
            "contact": raw.get("contact"),
            "led_drawing": raw.get("led_drawing"),
        }

    @router.post(
        "/target",
        response_model=StudioAck,
        summary="Move the teleop target",
        responses=_REFUSED,
    )
    def set_target(body: TargetIn, studio: Studio) -> StudioAck:
        """The control loop solves IK towards the new target and drives the device.

        The request decides what IK meets: a rotation makes it a full pose, an axis a
        position + axis target, neither a position; ``target_kind`` in the answer says which
        was used (the studio's "Target type" follows). 409 while the e-stop is active; 422
        naming ``position`` (or ``axis``, ``rotation``) when the arm cannot put its tip on
        the target, with the nearest point it reaches in the message; nothing moves then.
        """
        target = body.to_core()
        try:
            kind = studio.set_target(target, kind=target.kind, refuse_out_of_reach=True)
        except MotionRefused as exc:
            motion_refused(exc)
        except TargetOutOfReach as exc:
            invalid_input(exc)
        return StudioAck(status="ok", target_kind=kind)

    @router.post(
        "/play", response_model=StudioAck, summary="Play a tendon trajectory", responses=_REFUSED
    )
    def play(
        body: PlayRequest,
        studio: Studio,
        ctx: Context,
    ) -> StudioAck:
        """Play tendons (K, N, 3) (m) at dt seconds per step on the studio's device (409 while
        the e-stop is active)."""
        robot = ctx.robot
        steps = []
        for k, step in enumerate(body.tendons):
            try:
                steps.append(robot.check_tendons(step, name=f"tendons[{k}]"))
            except ValueError as exc:
                invalid(("body", "tendons", k), str(exc))
        try:
            studio.play(np.stack(steps), dt=body.dt)
        except MotionRefused as exc:
            motion_refused(exc)
        return StudioAck(status="playing", steps=len(steps), duration=len(steps) * body.dt)

    @router.post(
        "/led-plan",
        summary="Plan the studio's LED drawing",
        responses={
            409: {"model": ErrorMessage, "description": "Nothing planned: the reason."},
        },
    )
    async def led_plan(studio: Studio, ctx: Context) -> dict[str, Any]:
        """Plan the strokes the studio's LED paths show (a drawing from ``POST /drawings``,
        text, ...) as its **Plan** does: on its plane, at its tip speed, from the arm where it
        is. The plan becomes the studio's, so its **Play LED path** plays it at once (unless
        out of reach); the answer is the plan, as ``POST /paths/plan`` gives one. 409 with the
        reason when nothing was planned (no strokes, a refused Tip speed entry, ...)."""
        desk = ctx.drawing_desk
        if desk is None:  # a studio without its GUI (a bare controller)
            raise HTTPException(status_code=409, detail="this studio shows no LED paths")
        try:
            plan = await anyio.to_thread.run_sync(desk.plan_drawing)
        except PlanRefused as exc:
            raise HTTPException(status_code=409, detail=exc.reason) from exc
        return plan_to_dict(plan)

    @router.post(
        "/payload",
        response_model=StudioAck,
        summary="Set the tip payload",
        responses={409: {"model": ErrorMessage, "description": "The device has no payload."}},
    )
    def set_payload(body: PayloadRequest, studio: Studio) -> StudioAck:
        """Hang ``grams`` at the tip of the physics twin from its next step (0 removes it);
        409 for a device that carries none."""
        try:
            studio.set_payload(body.grams)
        except NoPayload as exc:
            raise HTTPException(status_code=409, detail=str(exc)) from exc
        except InvalidInput as exc:
            invalid_input(exc, known=("grams",), default="grams")
        return StudioAck(status="ok")

    @router.post(
        "/twin/reset",
        response_model=StudioAck,
        summary="Reset the physics twin",
        responses={
            409: {
                "model": ErrorMessage,
                "description": "The device has no twin to reset, or the e-stop is active.",
            }
        },
    )
    def reset_twin(studio: Studio) -> StudioAck:
        """Put the physics twin back in its start state: its body at rest in the start shape,
        its motors there, the start payload; the plan holds there, any playback is dropped and
        the target moves to the start tip. 409 for a device without a twin or while the e-stop
        is active."""
        try:
            studio.reset_twin()
        except NoTwin as exc:
            raise HTTPException(status_code=409, detail=str(exc)) from exc
        except MotionRefused as exc:
            motion_refused(exc)
        return StudioAck(status="ok")

    @router.get("/work", response_model=StudioWork, summary="The studio's work", responses=_NO_WORK)
    def get_work(work: Work) -> Response:
        """What the user made in the studio: the chosen scene, the grow goal and plan, the
        LED text, strokes, plan and trail, the curve's waypoints and growth. The same
        document as the studio's "Save session…" file (kept across restarts)."""
        return Response(work_to_json(work.capture()), media_type="application/json")

    @router.put(
        "/work",
        response_model=WorkLoaded,
        summary="Load work into the studio",
        responses=_NO_WORK,
    )
    def put_work(body: StudioWork, work: Work) -> WorkLoaded:
        """Show a document's work in the studio in place of the current one, as the studio's
        "Load session…" does; the arm does not move. A kept plan that now collides with the
        scene is shown but cannot be played (``notes`` says so)."""
        try:
            notes = work.load(body)
        except InvalidInput as exc:
            invalid_input(exc)
        return WorkLoaded(notes=notes)

    @router.post("/stop", response_model=StudioAck, summary="E-stop")
    async def stop(studio: StopTarget) -> StudioAck:
        """Halt playback and the device at once (as ``POST /device/stop``: answered while the
        studio starts too)."""
        await stop_and_read(studio, threads=threads)
        return StudioAck(status="stopped")

    return router
