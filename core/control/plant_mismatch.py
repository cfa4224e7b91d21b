"""A "real" arm that differs from the model: radius errors, tendon slack, gravity sag.

Used as the plant of the feedback experiment (paper Fig. 6) so open-loop IK has realistic
error. Hand-made origami modules differ from the nominal design (the paper: "small variations
in the manual manufacturing process"); the three effects modelled are

- tendon-circle radius errors per module (r_true = r * radius_scale),
- tendon slack: a tendon extends ``slack`` further than commanded (until it is taut),
- gravity sag: each module bends further by ``sag_compliance`` x the gravity moment of
  everything above (upright) or below (hanging) it, about the module base; first order.

Pure numpy; the model robot is left untouched.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.kinematics import module_frames
from core.robot import Robot

GRAVITY = 9.81


@dataclass(frozen=True, eq=False)
class ModelMismatch:
    """How the real arm differs from the model.

    Attributes:
        radius_scale: True/nominal tendon-circle radius per module, shape (N,).
        tendon_slack: Extra extension per tendon (N, 3) (m), >= 0.
        sag_compliance: Extra bend per unit gravity moment (rad/(N·m)), >= 0.
    """

    radius_scale: NDArray[np.float64]
    tendon_slack: NDArray[np.float64]
    sag_compliance: float = 0.0

    def __post_init__(self) -> None:
        scale = np.asarray(self.radius_scale, dtype=float)
        slack = np.asarray(self.tendon_slack, dtype=float)
        if scale.ndim != 1 or slack.shape != (scale.shape[0], 3):
            raise InvalidInput(
                "mismatch",
                f"radius_scale (N,) and tendon_slack (N, 3) expected, got "
                f"{scale.shape} and {slack.shape}",
            )
        if not np.all(np.isfinite(scale)) or np.any(scale <= 0):
            raise InvalidInput("mismatch", "radius_scale must be finite and > 0")
        if not np.all(np.isfinite(slack)) or np.any(slack < 0):
            raise InvalidInput("mismatch", "tendon_slack must be finite and >= 0")
        if not math.isfinite(self.sag_compliance) or self.sag_compliance < 0:
            raise InvalidInput(
                "mismatch", f"sag_compliance must be >= 0, got {self.sag_compliance}"
            )
        object.__setattr__(self, "radius_scale", scale)
        object.__setattr__(self, "tendon_slack", slack)

    @classmethod
    def none(cls, robot: Robot) -> ModelMismatch:
        """No mismatch: the plant equals the model."""
        n = robot.n_modules
        return cls(radius_scale=np.ones(n), tendon_slack=np.zeros((n, 3)))

    @classmethod
    def random(
        cls,
        robot: Robot,
        *,
        radius_error: float = 0.05,
        max_slack: float = 0.002,
        sag_compliance: float = 0.05,
        seed: int = 0,
    ) -> ModelMismatch:
        """Radius errors uniform in ±``radius_error`` (fraction), slack in [0, ``max_slack``] m."""
        rng = np.random.default_rng(seed)
        n = robot.n_modules
        return cls(
            radius_scale=1.0 + rng.uniform(-radius_error, radius_error, n),
            tendon_slack=rng.uniform(0.0, max_slack, (n, 3)),
            sag_compliance=sag_compliance,
        )


@functools.lru_cache(maxsize=16)
def true_robot(robot: Robot, mismatch: ModelMismatch) -> Robot:
    """The robot with the true module radii (memoized per mismatch object)."""
    if mismatch.radius_scale.shape != (robot.n_modules,):
        raise InvalidInput(
            "mismatch",
            f"built for {mismatch.radius_scale.shape[0]} modules, robot has {robot.n_modules}",
        )
    modules = tuple(
        dataclasses.replace(m, radius=m.radius * float(s))
        for m, s in zip(robot.modules, mismatch.radius_scale, strict=True)
    )
    return dataclasses.replace(robot, modules=modules)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    # np.cross costs ~20x more for 3-vectors; this runs at every plant step.
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def _rotation(axis_angle: NDArray[np.float64]) -> NDArray[np.float64]:
    angle = float(np.linalg.norm(axis_angle))
    if angle < 1e-15:
        return np.eye(3)
    k = axis_angle / angle
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + math.sin(angle) * K + (1.0 - math.cos(angle)) * (K @ K)


def true_tip_transform(
    robot: Robot, mismatch: ModelMismatch, tendons: ArrayLike
) -> NDArray[np.float64]:
    """T_base_tip (4, 4) of the real arm for tendon extensions (N, 3) (m) of the motors."""
    real = true_robot(robot, mismatch)
    effective = np.clip(
        robot.check_tendons(tendons) + mismatch.tendon_slack, robot.tendon_lower, robot.tendon_upper
    )
    frames = module_frames(real, effective)
    T_tip = frames[-1].copy()
    if mismatch.sag_compliance == 0.0:
        return T_tip
    g = np.array([0.0, 0.0, -1.0 if robot.mounting == "upright" else 1.0])
    masses = np.array([m.mass for m in robot.modules])
    midpoints = 0.5 * (frames[:-1, :3, 3] + frames[1:, :3, 3])
    # Apply from the tip module down so each rotation acts on the already-sagged tip.
    for i in reversed(range(robot.n_modules)):
        base = frames[i, :3, 3]
        weights = masses[i:]
        centroid = (weights[:, None] * midpoints[i:]).sum(axis=0) / weights.sum()
        torque = _cross(centroid - base, GRAVITY * weights.sum() * g)
        R = _rotation(mismatch.sag_compliance * torque)
        T_tip[:3, :3] = R @ T_tip[:3, :3]
        T_tip[:3, 3] = base + R @ (T_tip[:3, 3] - base)
    return T_tip
