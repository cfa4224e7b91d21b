"""Why a motion was refused: one error type every motion source sees, with one e-stop message."""

from __future__ import annotations

from app.devices.stop_reason import StopReason

ESTOP_MESSAGE = "E-stop active: motion is held. Reset the e-stop first."
"""What every motion source (teleop, playback, growth, LED, REST, feedback) says while stopped."""

HOMING_MESSAGE = (
    "E-stop active: motion is held. The bridge restarted: put the arm at its home pose, "
    "confirm it (Confirm home pose), then reset the e-stop."
)
"""What a refused command says while the arm also needs homing (``needs_homing``)."""


class MotionRefused(ValueError):
    """A motion was not started or a command not sent; ``reason`` says why (for the user).

    A ``ValueError`` so that loops that skip bad commands keep running.
    """

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class EStopActive(MotionRefused):
    """The e-stop is active: nothing may move until it is reset (and, with ``needs_homing``,
    the arm homed first)."""

    def __init__(self, *, needs_homing: bool = False) -> None:
        super().__init__(HOMING_MESSAGE if needs_homing else ESTOP_MESSAGE)


class ResetRefused(MotionRefused):
    """The e-stop could not be reset: a cause of the stop persists (``why`` says which)."""

    def __init__(self, why: tuple[StopReason, ...]) -> None:
        texts = " ".join(reason.text for reason in why) or "the device is still stopped."
        super().__init__(f"E-stop not reset: {texts}")
        self.why = why


class HomingRefused(MotionRefused):
    """The home pose was not confirmed (no encoders, link down, arm not stopped, a module
    missing, or the bridge did not acknowledge); ``needs_homing`` is unchanged."""


class CollisionRefused(MotionRefused):
    """The command would put the arm's body into an obstacle of the loaded scene."""


class NoClearWay(MotionRefused):
    """No way to a pose was found whose every step the collision guard lets through; the
    reason says what each way would hit. Nothing moves."""

    def __init__(self, refusals: str) -> None:
        super().__init__(f"no way there the collision guard lets through: {refusals}")
