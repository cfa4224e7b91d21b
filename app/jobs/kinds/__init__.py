"""The job kinds, one file each: IK batches, trajectories and sweeps; grow-to-shape and its
sweep; LED drawings; the reachable workspace.

Names are imported from their own file on first use (``from app.jobs.kinds import IK_BATCH``
imports only ``ik_batch``).
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.jobs.kinds.draw import DRAW
    from app.jobs.kinds.grow import GROW
    from app.jobs.kinds.grow_sweep import GROW_SWEEP
    from app.jobs.kinds.ik_batch import IK_BATCH, IkBatchParams
    from app.jobs.kinds.ik_sweep import SWEEP, SweepParams
    from app.jobs.kinds.ik_trajectory import IK_TRAJECTORY
    from app.jobs.kinds.workspace import WORKSPACE

_MODULE_OF = {
    "DRAW": "draw",
    "GROW": "grow",
    "GROW_SWEEP": "grow_sweep",
    "IK_BATCH": "ik_batch",
    "IkBatchParams": "ik_batch",
    "SWEEP": "ik_sweep",
    "SweepParams": "ik_sweep",
    "IK_TRAJECTORY": "ik_trajectory",
    "WORKSPACE": "workspace",
}

__all__ = [
    "DRAW",
    "GROW",
    "GROW_SWEEP",
    "IK_BATCH",
    "IK_TRAJECTORY",
    "SWEEP",
    "WORKSPACE",
    "IkBatchParams",
    "SweepParams",
]


def __getattr__(name: str) -> Any:
    module = _MODULE_OF.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)
