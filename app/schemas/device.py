"""The device contract: what the arm's device reports, and why it is stopped."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, Field

StopCodeOut = Literal[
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


class StopReasonOut(BaseModel):
    """One reason the device refuses motion."""

    code: StopCodeOut = Field(
        description="estop, watchdog, module_fault, bridge_stopped, link_lost, server_silent "
        "(latched until reset); disconnected, link_process (reset refused while they last); "
        "needs_homing (reset refused until the arm is homed: POST /api/v1/device/home)."
    )
    text: str = Field(description="One sentence for the user.")


class LinkStatsOut(BaseModel):
    """Counters of the serial link since the server started."""

    requests: int = Field(description="Requests sent (retries included).")
    replies: int = Field(description="Valid replies matched to a request.")
    retries: int = Field(description="Requests re-sent after a reply timeout.")
    bad_frames: int = Field(description="Received frames refused (CRC, COBS, length, value).")
    stale_replies: int = Field(description="Replies to an earlier request, discarded.")
    link_losses: int = Field(description="Times the link was dropped.")
    reconnects: int = Field(description="Successful (re)connections.")
    unanswered: int = Field(description="Requests with no valid reply after every attempt.")
    process_restarts: int = Field(
        default=0, description="Link processes replaced after they stalled or exited."
    )


class DeviceOut(BaseModel):
    """GET /api/v1/device: the studio's device, as the studio shows it."""

    kind: str = Field(description="'sim', 'physics' or 'serial'.")
    connected: bool
    estopped: bool = Field(description="Whether motion is refused (then ``why`` says why).")
    why: list[StopReasonOut] = Field(description="Reasons motion is refused; empty when not.")
    needs_homing: bool = Field(
        default=False,
        description="The bridge restarted since the server connected, so its encoders may not "
        "count from the arm's home pose: stop the arm, put it at its home pose and POST "
        "/api/v1/device/home before the reset re-arms it.",
    )
    led: bool = Field(default=False, description="Tip LED state.")
    faults: list[str] = Field(default_factory=list, description="Fault log, newest last.")
    port: str | None = Field(default=None, description="Serial port (serial devices).")
    firmware: str | None = Field(default=None, description="Bridge firmware 'major.minor'.")
    protocol_version: int | None = Field(default=None, description="Link protocol version.")
    watchdog_ms: int | None = Field(default=None, description="Bridge watchdog timeout (ms).")
    modules: list[str] | None = Field(
        default=None, description="I2C addresses of the module boards, base first ('0x10')."
    )
    link: LinkStatsOut | None = Field(default=None, description="Serial link counters.")
    link_pid: int | None = Field(
        default=None,
        description="Process id of the serial link process (None while it is being replaced).",
    )

    @classmethod
    def from_block(cls, block: dict[str, Any]) -> DeviceOut:
        """From the ``device`` block of the studio state (extra keys ignored)."""
        fields = {k: v for k, v in block.items() if k in cls.model_fields}
        fields.setdefault("why", [])
        return cls.model_validate(fields)
