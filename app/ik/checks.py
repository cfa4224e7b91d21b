"""Checks of IK requests that only the robot can judge, or that span several targets (the
field named), shared by the REST API and the batch jobs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from app.schemas.ik_results import target_from_dict
from core import Robot, Target
from core.errors import InvalidInput


def check_initial_tendons(robot: Robot, params: Mapping[str, Any]) -> None:
    """Refuse ``initial_tendons`` outside the robot's tendon bounds (field ``initial_tendons``)."""
    if params.get("initial_tendons") is not None:
        robot.check_tendons(params["initial_tendons"], name="initial_tendons")


def check_one_target_kind(targets: Sequence[Mapping[str, Any]], *, name: str = "targets") -> None:
    """Refuse a mix of target kinds (full pose, position + axis, position only)."""
    check_targets_of_one_kind([target_from_dict(t) for t in targets], name=name)


def check_targets_of_one_kind(targets: Sequence[Target], *, name: str = "targets") -> None:
    """:func:`check_one_target_kind` of core targets."""
    kinds = {t.kind for t in targets}
    if len(kinds) > 1:
        raise InvalidInput(name, f"all targets must be of one kind, got {sorted(kinds)}")


def check_trajectory(robot: Robot, params: dict[str, Any]) -> None:
    """Robot-dependent checks of a trajectory request (initial tendons, one target kind)."""
    check_initial_tendons(robot, params)
    check_one_target_kind(params["targets"])
