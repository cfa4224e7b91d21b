"""Every job kind by name: add a kind with one file under ``kinds/`` and one entry here."""

from __future__ import annotations

from app.jobs.kind import JobKind
from app.jobs.kinds import DRAW, GROW, GROW_SWEEP, IK_BATCH, IK_TRAJECTORY, SWEEP, WORKSPACE

JOB_KINDS: dict[str, JobKind] = {
    kind.name: kind for kind in (IK_BATCH, IK_TRAJECTORY, SWEEP, GROW, GROW_SWEEP, DRAW, WORKSPACE)
}
"""Every job kind by name (the ``kind`` of ``POST /api/v1/jobs``)."""
