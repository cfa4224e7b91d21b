"""Which compiled kernels a robot needs: every IK method x target kind (whole solves,
restarts included, single and mapped over batches; SQP steps mapped over batches for the
workspace's lockstep phase), the trajectory residuals, the arc backbone, the grow steps of
the studio/REST and the workspace's batched tip kernel."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import get_args

from core.grow import compiled_grow_step
from core.grow.optimization import GrowBounds
from core.ik._solvers import (
    compiled_dls_solve,
    compiled_residual_batch,
    compiled_solve_batch,
    compiled_sqp_solve,
    compiled_sqp_step_batch,
)
from core.ik._sqp_step import OptimizationCost
from core.ik.types import IK_METHODS
from core.kinematics.arc_backbone import arc_backbone_function
from core.kinematics.tip_batch import compiled_tip_batch
from core.robot import Robot
from core.targets import TargetKind

GROW_POINTS_PER_MODULE = 10
"""Backbone points per module of grow-to-shape in the studio and the REST API (their default)."""


@dataclass(frozen=True)
class KernelEntry:
    """One kernel of a robot.

    Attributes:
        label: Human-readable name, e.g. "ik sqp_step cost3 position_axis".
        load: Loads the kernel into this process (from the cache, or builds and stores it).
    """

    label: str
    load: Callable[[], object]


def default_kernels(robot: Robot) -> list[KernelEntry]:
    """The kernels ``robot`` needs in the studio, the REST API and the jobs."""
    kinds: tuple[TargetKind, ...] = get_args(TargetKind)
    costs: tuple[OptimizationCost, ...] = ("cost1", "cost2", "cost3")
    entries: list[KernelEntry] = []
    for kind in kinds:
        for fixed in (False, True):
            method = "dls_fixed" if fixed else "dls"
            entries.append(
                KernelEntry(
                    f"ik {method} solve {kind}",
                    lambda kind=kind, fixed=fixed: compiled_dls_solve(robot, kind, fixed=fixed),
                )
            )
        for cost in costs:
            entries.append(
                KernelEntry(
                    f"ik {cost} solve {kind}",
                    lambda kind=kind, cost=cost: compiled_sqp_solve(robot, kind, cost),
                )
            )
    for kind in kinds:
        for method in IK_METHODS:
            entries.append(
                KernelEntry(
                    f"ik batch {method} solve {kind}",
                    lambda kind=kind, method=method: compiled_solve_batch(robot, kind, method),
                )
            )
        for cost in costs:
            entries.append(
                KernelEntry(
                    f"ik batch {cost} {kind}",
                    lambda kind=kind, cost=cost: compiled_sqp_step_batch(robot, kind, cost),
                )
            )
        entries.append(
            KernelEntry(
                f"ik trajectory residual {kind}",
                lambda kind=kind: compiled_residual_batch(robot, kind),
            )
        )
    n, M = robot.n_modules, GROW_POINTS_PER_MODULE
    entries.append(KernelEntry(f"arc backbone N={n} M={M}", lambda: arc_backbone_function(n, M)))
    entries.append(KernelEntry("workspace tip batch", lambda: compiled_tip_batch(robot)))
    bounds_kinds: tuple[GrowBounds, ...] = get_args(GrowBounds)
    for bounds in bounds_kinds:
        entries.append(
            KernelEntry(
                f"grow step N={n} M={M} {bounds}",
                lambda bounds=bounds: compiled_grow_step(n, M, bounds),
            )
        )
    return entries
