"""What the HTTP layer may ask of the live studio (implemented by the studio controller)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
from numpy.typing import NDArray

from core.targets import Target, TargetKind

if TYPE_CHECKING:
    from core.paths import LedPathPlan


class StudioPort(Protocol):
    """The live studio as seen by the REST API (``/api/v1/studio/...``)."""

    def state(self) -> dict[str, Any]:
        """{"target": {...}, "commanded_tendons": [[...]], "measured_tendons": [[...]],
        "device": {"kind", "connected", "estopped", ...}, "contact": {"clearance",
        "collides", "obstacles"} or None} in SI units."""
        ...

    def set_target(
        self,
        target: Target,
        *,
        kind: TargetKind | None = None,
        refuse_out_of_reach: bool = False,
    ) -> TargetKind:
        """Move the teleop target (the control loop solves IK and drives the device); IK
        meets ``kind`` of it (None: the studio's current target type). Returns the kind used.

        Raises:
            EStopActive: the e-stop is active; nothing changes.
            TargetOutOfReach: ``refuse_out_of_reach`` and the arm cannot put its tip on the
                target (the field names its part); nothing changes.
        """
        ...

    def play(self, tendons: NDArray[np.float64], /, *, dt: float) -> object:
        """Play a tendon trajectory (K, N, 3) (m) at ``dt`` seconds per step; it stops any
        playback before it. Returns the studio's handle of it (the API does not use it).

        Raises:
            EStopActive: the e-stop is active; nothing changes.
        """
        ...

    def stop(self) -> None:
        """E-stop: halt playback and the device at once."""
        ...

    def set_payload(self, grams: float) -> None:
        """Hang ``grams`` at the device's tip (0 removes it).

        Raises:
            NoPayload: the device carries no payload (only the physics twin does).
            InvalidInput: ``grams`` out of range (field ``payload``).
        """
        ...

    def reset_twin(self) -> Any:
        """Put the physics twin back in its start state (body, motors, payload); the plan
        holds there and the target moves to the start tip.

        Raises:
            NoTwin: the device has no start state to return to (only the physics twin has).
            EStopActive: the e-stop is active; nothing changes.
        """
        ...

    def home_device(self) -> None:
        """Confirm the home pose: the stopped arm's pose becomes encoder count 0 and
        ``needs_homing`` clears (the e-stop stays active).

        Raises:
            HomingRefused: no encoders, not connected, not stopped, or the device refused.
        """
        ...

    def reset_estop(self) -> Any:
        """Clear the e-stop without moving (the target snaps to the measured tip).

        Raises:
            ResetRefused: a cause of the stop persists; the arm stays stopped.
        """
        ...


class DrawingDesk(Protocol):
    """The studio's LED paths as the drawing routes see them (implemented by its LED panel):
    ``POST /api/v1/drawings`` shows its strokes there, ``POST /api/v1/studio/led-plan`` plans
    them there."""

    def show_drawing(self, strokes: Sequence[NDArray[np.float64]]) -> None:
        """Show ``strokes`` (K_i, 3) (base frame, m) as the drawing to plan."""
        ...

    def plan_drawing(self) -> LedPathPlan:
        """Plan the strokes shown, as the studio's **Plan** does: the plan becomes the
        studio's, and its Play plays it.

        Raises:
            PlanRefused: nothing was planned (``reason`` says why).
        """
        ...
