"""Why the studio's LED Plan planned nothing: one error the GUI and REST both report."""

from __future__ import annotations

from core.errors import OrigamiError


class PlanRefused(OrigamiError, ValueError):
    """The studio's LED drawing was not planned; ``reason`` says why (for the user), e.g.
    "no strokes to plan" or a refused Tip speed entry."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason
