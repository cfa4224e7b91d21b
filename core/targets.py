"""IK targets: full pose, position + tip axis (5-DOF), or position only (base frame, SI)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput

TargetKind = Literal["pose", "position_axis", "position"]

TASK_DOF: dict[TargetKind, int] = {"pose": 6, "position_axis": 5, "position": 3}


def _vector3(value: Any, name: str) -> NDArray[np.float64]:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise InvalidInput(name, f"expected 3 numbers, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidInput(name, "values must be finite (got NaN or inf)")
    return arr


@dataclass(frozen=True, eq=False, init=False)
class Target:
    """A desired tip pose in the robot base frame.

    Attributes:
        position: Desired tip position (3,) (m).
        axis: Desired tip z-axis (3,), unit (5-DOF "end plate" target), or None.
        rotation: Desired tip rotation (3, 3), or None. When given, ``axis`` is its z column.
    """

    position: NDArray[np.float64]
    axis: NDArray[np.float64] | None
    rotation: NDArray[np.float64] | None

    def __init__(
        self,
        position: ArrayLike,
        axis: ArrayLike | None = None,
        rotation: ArrayLike | None = None,
    ) -> None:
        """Validate and store a target (raises ValueError naming the bad field)."""
        object.__setattr__(self, "position", _vector3(position, "target.position"))
        object.__setattr__(self, "axis", None)
        object.__setattr__(self, "rotation", None)
        if rotation is not None:
            R = np.asarray(rotation, dtype=float)
            if R.shape != (3, 3):
                raise InvalidInput("target.rotation", f"expected a 3x3 matrix, got shape {R.shape}")
            if not np.all(np.isfinite(R)):
                raise InvalidInput("target.rotation", "values must be finite (got NaN or inf)")
            if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
                raise InvalidInput(
                    "target.rotation", "must be a proper rotation matrix (R^T R = I)"
                )
            u, _, vt = np.linalg.svd(R)
            R = u @ vt
            object.__setattr__(self, "rotation", R)
            object.__setattr__(self, "axis", R[:, 2].copy())
        elif axis is not None:
            a = _vector3(axis, "target.axis")
            n = float(np.linalg.norm(a))
            if n < 1e-9:
                raise InvalidInput("target.axis", "must be a non-zero vector")
            object.__setattr__(self, "axis", a / n)

    @property
    def kind(self) -> TargetKind:
        """Which task components this target constrains."""
        if self.rotation is not None:
            return "pose"
        if self.axis is not None:
            return "position_axis"
        return "position"

    @classmethod
    def from_transform(cls, T_base_target: ArrayLike) -> Target:
        """A full-pose target from a 4x4 transform."""
        T = np.asarray(T_base_target, dtype=float)
        if T.shape != (4, 4):
            raise InvalidInput("target", f"expected a 4x4 transform, got shape {T.shape}")
        return cls(position=T[:3, 3], rotation=T[:3, :3])

    def with_kind(self, kind: TargetKind) -> Target:
        """The same target reduced to ``kind`` (e.g. a pose used as position + axis)."""
        if kind == "position":
            return Target(position=self.position)
        if kind == "position_axis":
            if self.axis is None:
                raise InvalidInput("target", "a position-only target has no axis")
            return Target(position=self.position, axis=self.axis)
        if self.rotation is None:
            raise InvalidInput("target", "this target has no rotation")
        return self
