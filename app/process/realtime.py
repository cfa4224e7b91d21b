"""Real-time scheduling for the processes whose timing the arm's safety depends on."""

from __future__ import annotations

import os

LINK_PRIORITY = 10
"""SCHED_RR priority (1..99) of the serial link process: above every normal process, far
below the kernel's own real-time threads. The process sleeps almost all the time."""


def request_realtime(priority: int = LINK_PRIORITY) -> str:
    """Put the calling thread (and the threads it starts afterwards) under round-robin
    real-time scheduling at ``priority``, so a loaded machine cannot delay it by hundreds of
    milliseconds; the kernel's real-time throttling still leaves the rest of the machine 5 %.

    Needs root, ``CAP_SYS_NICE`` or an ``RLIMIT_RTPRIO`` of at least ``priority`` (e.g.
    ``@dialout - rtprio 10`` in ``/etc/security/limits.conf``).

    Returns:
        "" if granted, else why not (the thread keeps its normal priority).
    """
    if not hasattr(os, "sched_setscheduler"):
        return "real-time scheduling is not available on this system"
    try:
        os.sched_setscheduler(0, os.SCHED_RR, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        return (
            f"real-time priority {priority} refused ({exc.strerror or exc}); grant CAP_SYS_NICE "
            f"or an rtprio limit of {priority} to keep heartbeats on time under load"
        )
    return ""
