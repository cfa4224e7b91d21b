"""Tendon motor model: first-order position loop with speed and acceleration limits.

One step function advances every tendon motor of an arm by ``dt``. Each motor's local
position loop behaves like a first-order lag of time constant tau towards its target
(discretized exactly, so it never overshoots on its own for any ``dt``); the resulting velocity
is then limited in acceleration and in speed, and the position is stopped at the mechanical
limits. Encoders report the position quantized to whole counts of the spool encoder.

Pure numpy: the simulator device and the hardware emulator both step this model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.robot import Actuation, Robot


@dataclass(frozen=True)
class MotorParams:
    """Limits and dynamics shared by every tendon motor.

    Attributes:
        max_speed: Tendon speed limit (m/s).
        max_acceleration: Tendon acceleration limit (m/s²).
        time_constant: First-order lag tau of the position loop (s).
        metres_per_count: Tendon travel per encoder count (m).
    """

    max_speed: float
    max_acceleration: float
    time_constant: float
    metres_per_count: float

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_acceleration", "time_constant", "metres_per_count"):
            value = getattr(self, name)
            if not math.isfinite(value) or value <= 0:
                raise InvalidInput(
                    "motor params", f"{name} must be a finite number > 0, got {value}"
                )

    @classmethod
    def from_actuation(cls, actuation: Actuation) -> MotorParams:
        """The parameters of a robot file's ``actuation`` block."""
        return cls(
            max_speed=actuation.max_tendon_speed,
            max_acceleration=actuation.max_tendon_acceleration,
            time_constant=actuation.motor_time_constant,
            metres_per_count=actuation.metres_per_count,
        )


@dataclass(frozen=True, eq=False)
class MotorState:
    """True (unquantized) state of every tendon motor.

    Attributes:
        position: Tendon extensions (N, 3) (m).
        velocity: Tendon velocities (N, 3) (m/s).
    """

    position: NDArray[np.float64]
    velocity: NDArray[np.float64]

    @classmethod
    def at_rest(cls, position: ArrayLike) -> MotorState:
        """Motors standing still at ``position`` (N, 3) (m)."""
        p = np.array(position, dtype=float)
        return cls(position=p, velocity=np.zeros_like(p))


def motor_step(
    state: MotorState,
    target: ArrayLike,
    dt: float,
    *,
    params: MotorParams,
    lower: ArrayLike | None = None,
    upper: ArrayLike | None = None,
) -> MotorState:
    """Advance every motor by ``dt`` seconds towards ``target``.

    Args:
        state: Current motor state, arrays of one shape (typically (N, 3)).
        target: Target tendon extensions, same shape as ``state.position`` (m).
        dt: Time step (s), >= 0.
        params: Motor limits and dynamics.
        lower: Mechanical lower stop, broadcastable to the state (m); none if omitted.
        upper: Mechanical upper stop, broadcastable to the state (m); none if omitted.

    Returns:
        The new state. A motor that hits a stop halts there (velocity 0).

    Raises:
        ValueError: shape mismatch, non-finite target or negative/non-finite ``dt``.
    """
    goal = np.asarray(target, dtype=float)
    if goal.shape != state.position.shape:
        raise InvalidInput(
            "motor_step", f"target shape {goal.shape} does not match state {state.position.shape}"
        )
    if not np.all(np.isfinite(goal)):
        raise InvalidInput("motor_step", "target must be finite (got NaN or inf)")
    if not math.isfinite(dt) or dt < 0:
        raise InvalidInput("motor_step", f"dt must be a finite number >= 0, got {dt}")
    if dt == 0:
        return state
    # Exact first-order lag over dt: p -> goal + (p - goal) exp(-dt / tau).
    gain = -math.expm1(-dt / params.time_constant)
    v_lag = (goal - state.position) * (gain / dt)
    dv_max = params.max_acceleration * dt
    velocity = state.velocity + np.clip(v_lag - state.velocity, -dv_max, dv_max)
    velocity = np.clip(velocity, -params.max_speed, params.max_speed)
    position = state.position + velocity * dt
    if lower is not None or upper is not None:
        lo = -np.inf if lower is None else np.asarray(lower, dtype=float)
        hi = np.inf if upper is None else np.asarray(upper, dtype=float)
        clipped = np.clip(position, lo, hi)
        velocity = np.where(clipped != position, 0.0, velocity)
        position = clipped
    return MotorState(position=position, velocity=velocity)


def encoder_reading(position: ArrayLike, *, metres_per_count: float) -> NDArray[np.float64]:
    """What the spool encoders report for true ``position`` (m): whole counts, back in metres."""
    p = np.asarray(position, dtype=float)
    return np.round(p / metres_per_count) * metres_per_count


def motor_params(robot: Robot) -> MotorParams:
    """Motor parameters of ``robot`` (from its actuation block)."""
    return MotorParams.from_actuation(robot.actuation)
