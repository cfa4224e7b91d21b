"""The way the arm is driven to a pose, checked against the scene before it plays.

Two ways are tried, in this order: retracting to the compressed arm tip module first
(:func:`core.grow.retraction`: the modules behind keep their arcs meanwhile, so an arm threaded
through a hole withdraws instead of swinging into the wall), then on to the pose; and the
straight line in tendon space.
The first whose every played step the collision guard lets through is the way; each is timed
within the tendon speed and acceleration limits and sampled every :data:`WAY_DT` seconds, as
the control loop plays it.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numpy.typing import NDArray

from app.devices.motion_refused import NoClearWay
from app.live.collision_guard import CollisionGuard, GuardVerdict
from core.grow import retraction
from core.kinematics import forward_kinematics
from core.paths import time_parametrize, uniform_samples
from core.robot import Robot

WAY_DT = 0.05
"""Time between the way's samples (s)."""
SPEED_MARGIN = 0.9
"""Fraction of the tendon speed limit a way uses (the device keeps up)."""
WAY_TIP_SPEED = 0.08
"""Tip speed limit of a way (m/s)."""
AT_POSE = 1e-6
"""Largest tendon distance (m) at which the arm already is at the pose: no way is needed."""


@dataclass(frozen=True, eq=False)
class Way:
    """A way to a pose, as the control loop plays it.

    Attributes:
        how: "retracting tip first", "straight in tendon space" or "already there".
        tendons: Samples (K, N, 3) (m), every :attr:`dt` seconds, from where the arm is to the
            pose.
        dt: Seconds per sample.
    """

    how: str
    tendons: NDArray[np.float64]
    dt: float


def _timed(
    robot: Robot, states: NDArray[np.float64], *, max_tendon_speed: float
) -> NDArray[np.float64]:
    """``states`` (K, N, 3) sampled every :data:`WAY_DT` within the limits, rest to rest."""
    keep = np.concatenate([[True], np.abs(np.diff(states, axis=0)).max(axis=(1, 2)) > 0.0])
    states = states[keep]
    if len(states) == 1:
        return states
    tips = np.array([forward_kinematics(robot, q)[:3, 3] for q in states])
    timing = time_parametrize(
        states,
        tips,
        max_tip_speed=WAY_TIP_SPEED,
        max_tendon_speed=SPEED_MARGIN * max_tendon_speed,
        max_tendon_acceleration=robot.actuation.max_tendon_acceleration,
    )
    _, samples = uniform_samples(timing.times, states, dt=WAY_DT)
    return samples


def first_refusal(
    guard: CollisionGuard | None, samples: NDArray[np.float64]
) -> GuardVerdict | None:
    """The guard's first refusal of the steps of ``samples`` (K, N, 3), or None."""
    if guard is None:
        return None
    for before, after in pairwise(samples):
        verdict = guard.verdict(after, before)
        if verdict is not None:
            return verdict
    return None


def way_to_pose(
    robot: Robot,
    start: NDArray[np.float64],
    pose: NDArray[np.float64],
    *,
    guard: CollisionGuard | None,
    max_tendon_speed: float,
) -> Way:
    """The way from ``start`` to ``pose`` (tendons (N, 3), m) that ``guard`` lets through.

    Args:
        robot: The robot.
        start: Where the arm is (measured).
        pose: Where it is to go.
        guard: The collision guard of the scene shown (None: every way passes).
        max_tendon_speed: The safety layer's tendon speed limit (m/s).

    Raises:
        NoClearWay: the guard refuses a step of every way; the reason names what it would hit.
    """
    start = np.clip(start, robot.tendon_lower, robot.tendon_upper)
    pose = robot.check_tendons(pose, name="pose")
    if np.abs(start - pose).max() <= AT_POSE:
        return Way("already there", start[None].copy(), WAY_DT)
    retracted = retraction(robot, start)
    onwards = np.linspace(retracted[-1], pose, 10)[1:]
    candidates = {
        "retracting tip first": np.concatenate([retracted, onwards]),
        "straight in tendon space": np.stack([start, pose]),
    }
    refusals: list[str] = []
    for how, states in candidates.items():
        samples = _timed(robot, states, max_tendon_speed=max_tendon_speed)
        verdict = first_refusal(guard, samples)
        if verdict is None:
            return Way(how, samples, WAY_DT)
        refusals.append(f"{how}, it {verdict.hit}")
    raise NoClearWay("; ".join(refusals))
