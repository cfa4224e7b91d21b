"""Every job kind by name: add a kind with one file under ``kinds/`` and one entry here.

Each kind is imported the first time it is looked up, so a process that runs one kind (a
``python -m app batch`` run, a job worker) never imports the others (their models and numerics).
"""

from __future__ import annotations

import importlib
from collections.abc import Iterator, Mapping

from app.jobs.kind import JobKind

KIND_MODULES: dict[str, tuple[str, str]] = {
    "ik_batch": ("app.jobs.kinds.ik_batch", "IK_BATCH"),
    "ik_trajectory": ("app.jobs.kinds.ik_trajectory", "IK_TRAJECTORY"),
    "sweep": ("app.jobs.kinds.ik_sweep", "SWEEP"),
    "grow": ("app.jobs.kinds.grow", "GROW"),
    "grow_sweep": ("app.jobs.kinds.grow_sweep", "GROW_SWEEP"),
    "draw": ("app.jobs.kinds.draw", "DRAW"),
    "workspace": ("app.jobs.kinds.workspace", "WORKSPACE"),
}
"""Kind name -> (module, attribute) of its :class:`~app.jobs.kind.JobKind`."""


class LazyJobKinds(Mapping[str, JobKind]):
    """Job kinds by name, each imported on first lookup (iteration order: ``modules``'s).

    Args:
        modules: Kind name -> (module, attribute) of its :class:`~app.jobs.kind.JobKind`.
    """

    def __init__(self, modules: Mapping[str, tuple[str, str]]) -> None:
        self._modules = dict(modules)
        self._loaded: dict[str, JobKind] = {}

    def __getitem__(self, name: str) -> JobKind:
        kind = self._loaded.get(name)
        if kind is None:
            module, attribute = self._modules[name]  # KeyError: no such kind
            kind = getattr(importlib.import_module(module), attribute)
            assert isinstance(kind, JobKind) and kind.name == name, (module, attribute)
            self._loaded[name] = kind
        return kind

    def __iter__(self) -> Iterator[str]:
        return iter(self._modules)

    def __len__(self) -> int:
        return len(self._modules)


JOB_KINDS: Mapping[str, JobKind] = LazyJobKinds(KIND_MODULES)
"""Every job kind by name (the ``kind`` of ``POST /api/v1/jobs``); imported on first lookup."""
