"""What some devices measure beyond their tendons: the tip pose, and device-specific readouts.

Optional capabilities next to :class:`app.devices.base.Device` (whose interface every device
shares): the physics twin measures its tip, reports contacts and can be reset to its start;
the serial link is homed; others do neither.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from app.scenes import Scene


class NoPayload(Exception):
    """The device carries no payload (only the physics twin does)."""


class NoTwin(Exception):
    """The device has no simulated state to put back to its start (only the physics twin
    has)."""


@runtime_checkable
class MeasuresTip(Protocol):
    """A device that sees its own tip pose."""

    def measured_tip(self) -> NDArray[np.float64]:
        """T_base_tip (4, 4) of the latest measurement, base frame (m)."""
        ...


@runtime_checkable
class ReportsExtras(Protocol):
    """A device with readouts of its own for the studio state (JSON-ready, SI units)."""

    def extra_state(self) -> dict[str, Any]:
        """Device-specific readouts, e.g. contacts and payload."""
        ...


@runtime_checkable
class Homes(Protocol):
    """A device whose encoders count from a home pose the operator confirms (the serial link)."""

    def home(self) -> str:
        """The arm, stopped, stands at its home pose: make that pose count 0 (every tendon at
        extension 0) and clear ``needs_homing``. Returns "" when done, else why not."""
        ...


@runtime_checkable
class CarriesPayload(Protocol):
    """A device whose tip payload can be set (the physics twin)."""

    def set_payload(self, grams: float) -> None:
        """Hang ``grams`` at the tip (0 removes it)."""
        ...


@runtime_checkable
class ResetsTwin(Protocol):
    """A simulator whose whole state can be put back to how it started (the physics twin)."""

    def reset_twin(self) -> NDArray[np.float64]:
        """Body, motors and payload back to the start state; returns the start tendons
        (N, 3) (m), where the motors now stand and are sent."""
        ...


@runtime_checkable
class FollowsScene(Protocol):
    """A device that collides with the studio's scene and rides its base stage."""

    def set_scene(self, scene: Scene | None) -> None:
        """Collide with ``scene``'s obstacles (None: none); the stage goes to 0."""
        ...

    def set_stage(self, insertion: float) -> None:
        """Move the base stage to ``insertion`` (m) along the base axis."""
        ...


def tip_to_dict(T_base_tip: NDArray[np.float64]) -> dict[str, Any]:
    """JSON form of a tip pose: ``position`` (3,) (m) and ``rotation`` (3, 3), base frame."""
    T = np.asarray(T_base_tip, dtype=float)
    return {"position": T[:3, 3].tolist(), "rotation": T[:3, :3].tolist()}
