"""Why a device is stopped: a reason code a program can test, and a sentence for the user."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

StopCode = Literal[
    "estop",
    "watchdog",
    "module_fault",
    "bridge_stopped",
    "link_lost",
    "disconnected",
    "server_silent",
    "link_process",
    "needs_homing",
]
"""Reason codes, latched ones until the e-stop is reset, the others while the cause persists:

- ``estop``: the e-stop was pressed (latched).
- ``watchdog``: the bridge's watchdog stopped the arm: no valid frame for its timeout (latched).
- ``module_fault``: a module board failed (latched; reset is refused while it is missing).
- ``bridge_stopped``: the bridge reports a stop this server did not ask for (e.g. another
  host's e-stop, or a watchdog stop from before this server connected).
- ``link_lost``: the serial link was lost (or its link process, or the bridge restarted and
  forgot its stops); whatever the bridge did meanwhile, the arm stays stopped until the e-stop
  is reset (latched).
- ``disconnected``: the serial link is down now (reset is refused until it is back).
- ``server_silent``: the server stopped talking to its link process for too long, so the link
  process stopped the arm and let the bridge watchdog trip (latched).
- ``link_process``: no link process answers (it stalled or exited); nothing reaches the
  bridge until the server has started a new one.
- ``needs_homing``: the bridge restarted since the server first connected, so its encoder zero
  may not be the arm's home; the reset is refused until the arm is homed (latched until then).
"""

PERSISTENT_CODES: frozenset[str] = frozenset({"disconnected", "link_process"})
"""Codes whose cause must go away before a reset can succeed (module faults are refused by the
bridge itself, ``needs_homing`` by the homing step)."""


@dataclass(frozen=True)
class StopReason:
    """One reason the device refuses motion.

    Attributes:
        code: What kind of reason (:data:`StopCode`).
        text: One sentence for the user.
    """

    code: StopCode
    text: str

    def to_dict(self) -> dict[str, str]:
        """JSON form: ``{"code": ..., "text": ...}``."""
        return {"code": self.code, "text": self.text}
