"""The studio's device: /api/v1/device (state, stop reasons, link), /device/stop, /device/reset,
/device/home.

The same state the studio shows (both read the controller's device block). ``/device/stop``
is answered while the studio is still starting too (:mod:`app.http.stop_requests`).
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException

from app.devices.motion_refused import MotionRefused
from app.http.context import ApiContext, StopTarget, Studio
from app.http.stop_requests import stop_and_read, stop_threads
from app.schemas.base import ErrorMessage
from app.schemas.device import DeviceOut

_NO_STUDIO: dict[int | str, dict[str, Any]] = {
    503: {"model": ErrorMessage, "description": "This server runs without a live studio."}
}
_RESET_REFUSED: dict[int | str, dict[str, Any]] = {
    409: {
        "model": ErrorMessage,
        "description": "Reset refused: a cause of the stop persists (the reason is given).",
    }
}


def build_router(context: ApiContext) -> APIRouter:
    """The device routes."""
    del context
    router = APIRouter(prefix="/device", tags=["device"], responses=_NO_STUDIO)
    threads = stop_threads()

    def current(studio: Studio) -> DeviceOut:
        return DeviceOut.from_block(studio.state().get("device") or {})

    @router.get("", response_model=DeviceOut, summary="The arm's device")
    def get_device(studio: Studio) -> DeviceOut:
        """Kind, connection, e-stop and why (reason codes and text), firmware, module
        boards and link counters."""
        return current(studio)

    @router.post("/stop", response_model=DeviceOut, summary="E-stop")
    async def stop(studio: StopTarget) -> DeviceOut:
        """Halt playback and the arm at once; motion is refused until a reset. Answered while
        the studio starts too (the arm then stays stopped once it is up), never rate-limited
        nor turned away for lack of room."""
        state = await stop_and_read(studio, threads=threads)
        return DeviceOut.from_block(state.get("device") or {})

    @router.post(
        "/reset", response_model=DeviceOut, summary="Reset the e-stop", responses=_RESET_REFUSED
    )
    def reset(studio: Studio) -> DeviceOut:
        """Clear the e-stop without moving (the target snaps to the measured tip). 409 with
        the reason while a cause persists (link down, module missing)."""
        try:
            studio.reset_estop()
        except MotionRefused as exc:
            raise HTTPException(status_code=409, detail=str(exc)) from None
        return current(studio)

    @router.post(
        "/home",
        response_model=DeviceOut,
        summary="Confirm the home pose",
        responses={
            409: {
                "model": ErrorMessage,
                "description": "Homing refused (no encoders, not connected, not stopped, a "
                "module missing); the reason is given.",
            }
        },
    )
    def home(studio: Studio) -> DeviceOut:
        """With the arm stopped and standing at its home pose (straight, fully compressed:
        every tendon at extension 0), make that pose encoder count 0 and clear
        ``needs_homing``; then reset the e-stop to move again. Needed after the bridge
        restarted. 409 with the reason when refused."""
        try:
            studio.home_device()
        except MotionRefused as exc:
            raise HTTPException(status_code=409, detail=str(exc)) from None
        return current(studio)

    return router
