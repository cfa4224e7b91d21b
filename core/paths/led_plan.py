"""Plan an LED drawing: strokes on a plane -> a timed, smooth tendon trajectory.

Strokes are resampled by arc length and joined by straight travel moves (LED off) that start
from the arm's current pose; every sample becomes a position + axis target (the LED faces along
the plane normal); the whole-trajectory smooth IK solves them together; the result is timed
under the tip-speed and tendon speed/acceleration limits. Targets the arm cannot reach are
flagged in the plan, so callers can refuse to move before anything is sent to a device.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core._symbolic import kinematic_model
from core.errors import InvalidInput
from core.ik import MAX_TRAJECTORY_STEPS, IKMethod, IKOptions, TrajectorySolution, solve_trajectory
from core.kinematics import forward_kinematics
from core.paths.drawing_plane import DrawingPlane, default_drawing_plane
from core.paths.stroke_resample import resample_stroke
from core.paths.strokes import Stroke, check_strokes
from core.paths.timing import PathTiming, time_parametrize
from core.robot import Robot
from core.targets import Target

IKModeUsed = Literal["whole", "stepwise"]

DEFAULT_SPACING = 0.004
"""Arc-length step of LED-on samples (m). Corners are kept exactly and the tendons are
interpolated linearly between samples, which strays from a straight stroke by ~0.02 mm at this
step (benchmarks/led_paths.py); finer steps cost solve time for no visible gain."""


@dataclass(frozen=True, eq=False)
class LedPathPlan:
    """A timed tendon trajectory that traces strokes with the tip LED.

    Attributes:
        times: Sample times (K,) (s), from 0.
        tendons: Tendon extensions per sample (K, N, 3) (m).
        led: LED on at each sample (K,) bool; on between two consecutive "on" samples.
        stroke_index: Stroke of each sample (K,), -1 on travel moves.
        desired_positions: Desired tip positions (K, 3) (base frame, m).
        tip_positions: Tip positions of the planned tendons, by FK (K, 3) (m).
        tip_axes: Tip z-axes of the planned tendons (K, 3).
        axis: Desired tip axis for the strokes (3,) (the plane normal).
        deviations: |tip - desired| at LED-on samples and at the midpoints (FK of the mean
            tendons) of LED-on segments (m).
        max_deviation: Largest of ``deviations`` (m). rms_deviation: Their RMS (m).
        max_axis_error: Largest angle between tip axis and ``axis`` at LED-on samples (rad).
        smoothness: The paper's smoothness (sum of |tendon change|) of the plan (m).
        stepwise_smoothness: Smoothness of stepwise Cost 3 on the same targets, same run (m),
            or None when not compared.
        smoothness_ratio: smoothness / stepwise_smoothness (None when not compared).
        duration: Total time (s). timing: Peak speeds and accelerations of the timing.
        ik_mode: "whole" or "stepwise" (the whole solver was unavailable or not asked for).
        solve_time: Wall time of the IK solve(s) (s).
        out_of_reach: Sample indices (M,) of LED-on samples the arm cannot reach.
        out_of_reach_positions: Their desired positions (M, 3) (m).
        path_length: Length of the LED-on path (m). travel_length: Of the travel moves (m).
        led_delay: How much later than the tendon commands a player should switch the LED (s):
            the motors' lag, so the light follows where the tip actually is.
    """

    times: NDArray[np.float64]
    tendons: NDArray[np.float64]
    led: NDArray[np.bool_]
    stroke_index: NDArray[np.int64]
    desired_positions: NDArray[np.float64]
    tip_positions: NDArray[np.float64]
    tip_axes: NDArray[np.float64]
    axis: NDArray[np.float64]
    deviations: NDArray[np.float64]
    max_deviation: float
    rms_deviation: float
    max_axis_error: float
    smoothness: float
    stepwise_smoothness: float | None
    smoothness_ratio: float | None
    duration: float
    timing: PathTiming
    ik_mode: IKModeUsed
    solve_time: float
    out_of_reach: NDArray[np.int64]
    out_of_reach_positions: NDArray[np.float64]
    path_length: float
    travel_length: float
    led_delay: float

    @property
    def reachable(self) -> bool:
        """True when every LED-on sample is within reach."""
        return len(self.out_of_reach) == 0


def tip_positions(robot: Robot, tendons: ArrayLike) -> NDArray[np.float64]:
    """Tip positions (M, 3) (m) of tendon samples (M, N, 3), by FK in one batched call."""
    q = np.asarray(tendons, dtype=float).reshape(-1, robot.n_tendons)
    if len(q) == 0:
        return np.zeros((0, 3))
    tip = kinematic_model(robot).tip.map(len(q))
    p, _ = tip(q.T)
    return np.asarray(p.full()).T.reshape(-1, 3)


def _slerp_axes(a: NDArray[np.float64], b: NDArray[np.float64], t: NDArray[np.float64]):
    """Unit vectors from a to b at fractions t (M,), great-circle interpolation."""
    omega = math.acos(float(np.clip(np.dot(a, b), -1.0, 1.0)))
    if omega < 1e-9:
        return np.repeat(a[None, :], len(t), axis=0)
    if omega > math.pi - 1e-6:  # opposite: go through any perpendicular
        mid = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
        mid /= np.linalg.norm(mid)
        first, second = t < 0.5, t >= 0.5
        out = np.empty((len(t), 3))
        out[first] = _slerp_axes(a, mid, 2 * t[first])
        out[second] = _slerp_axes(mid, b, 2 * t[second] - 1)
        return out
    s = math.sin(omega)
    out = (np.sin((1 - t) * omega)[:, None] * a + np.sin(t * omega)[:, None] * b) / s
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _travel(
    p0: NDArray[np.float64], p1: NDArray[np.float64], spacing: float
) -> NDArray[np.float64]:
    """Interior fractions (M,) of a straight move from p0 to p1 at about ``spacing``."""
    count = math.ceil(float(np.linalg.norm(p1 - p0)) / spacing - 1e-9)
    return np.linspace(0.0, 1.0, max(count, 1) + 1)[1:-1]


@dataclass(frozen=True, eq=False)
class _Samples:
    positions: NDArray[np.float64]
    axes: NDArray[np.float64]
    led: NDArray[np.bool_]
    stroke: NDArray[np.int64]


def _assemble(
    strokes: Sequence[NDArray[np.float64]],
    *,
    start: NDArray[np.float64],
    start_axis: NDArray[np.float64],
    axis: NDArray[np.float64],
    spacing: float,
    travel_spacing: float,
) -> _Samples:
    pos: list[NDArray[np.float64]] = []
    axes: list[NDArray[np.float64]] = []
    led: list[NDArray[np.bool_]] = []
    idx: list[NDArray[np.int64]] = []

    def add(p: NDArray[np.float64], a: NDArray[np.float64], on: bool, i: int) -> None:
        pos.append(p)
        axes.append(a)
        led.append(np.full(len(p), on))
        idx.append(np.full(len(p), i, dtype=np.int64))

    here, here_axis = start, start_axis
    for i, stroke in enumerate(strokes):
        pts = resample_stroke(stroke, spacing=spacing)
        if len(pts) == 1:  # a dot: two samples at one place, the LED on while resting there
            pts = np.vstack([pts, pts])
        t = _travel(here, pts[0], travel_spacing)
        if len(t):
            add(here + t[:, None] * (pts[0] - here), _slerp_axes(here_axis, axis, t), False, -1)
        add(pts, np.repeat(axis[None, :], len(pts), axis=0), True, i)
        here, here_axis = pts[-1], axis
    return _Samples(
        positions=np.vstack(pos),
        axes=np.vstack(axes),
        led=np.concatenate(led),
        stroke=np.concatenate(idx),
    )


def _solve(
    robot: Robot,
    targets: list[Target],
    *,
    method: IKMethod,
    mode: Literal["whole", "stepwise"],
    compare_stepwise: bool,
    initial: NDArray[np.float64],
    options: IKOptions | None,
) -> tuple[TrajectorySolution, TrajectorySolution | None, IKModeUsed]:
    stepwise: TrajectorySolution | None = None
    if mode == "stepwise" or compare_stepwise:
        stepwise = solve_trajectory(
            robot, targets, method=method, mode="stepwise", initial=initial, options=options
        )
    if mode == "whole":
        try:
            whole = solve_trajectory(
                robot, targets, method=method, mode="whole", initial=initial, options=options
            )
            return whole, stepwise, "whole"
        except (NotImplementedError, ImportError):  # whole-trajectory IK not available yet
            pass
    if stepwise is None:
        stepwise = solve_trajectory(
            robot, targets, method=method, mode="stepwise", initial=initial, options=options
        )
    return stepwise, stepwise, "stepwise"


@dataclass(frozen=True)
class _Limits:
    """The checked speeds (m/s), steps (m) and times (s) of a plan."""

    tip_speed: float
    travel_speed: float
    spacing: float
    travel_spacing: float
    dot_time: float
    led_delay: float


def _checked_limits(
    robot: Robot,
    *,
    tip_speed: float,
    travel_speed: float | None,
    spacing: float,
    travel_spacing: float | None,
    mode: str,
    dot_time: float,
    led_delay: float | None,
) -> _Limits:
    for name, value in (("tip_speed", tip_speed), ("spacing", spacing)):
        if not (math.isfinite(value) and value > 0):
            raise InvalidInput(name, f"must be a finite number > 0, got {value}")
    if not 0.0002 <= spacing <= 0.05:
        raise InvalidInput("spacing", f"must be in [0.0002, 0.05] m, got {spacing}")
    travel_speed = 2.0 * tip_speed if travel_speed is None else float(travel_speed)
    travel_spacing = 2.0 * spacing if travel_spacing is None else float(travel_spacing)
    if not (math.isfinite(travel_speed) and travel_speed > 0):
        raise InvalidInput("travel_speed", f"must be a finite number > 0, got {travel_speed}")
    if not (math.isfinite(travel_spacing) and travel_spacing >= spacing):
        raise InvalidInput(
            "travel_spacing", f"must be >= spacing ({spacing}), got {travel_spacing}"
        )
    if mode not in ("whole", "stepwise"):
        raise InvalidInput("mode", f"must be 'whole' or 'stepwise', got {mode!r}")
    if not (math.isfinite(dot_time) and 0.0 < dot_time <= 10.0):
        raise InvalidInput("dot_time", f"must be in (0, 10] s, got {dot_time}")
    led_delay = robot.actuation.motor_time_constant if led_delay is None else float(led_delay)
    if not (math.isfinite(led_delay) and 0.0 <= led_delay <= 1.0):
        raise InvalidInput("led_delay", f"must be in [0, 1] s, got {led_delay}")
    return _Limits(tip_speed, travel_speed, spacing, travel_spacing, dot_time, led_delay)


def _strokes_near_the_arm(robot: Robot, strokes: Sequence[ArrayLike]) -> tuple[Stroke, ...]:
    """The checked strokes; a point more than twice the arm's reach from the base is refused
    (strokes in millimetres or in another frame, not merely out of reach)."""
    checked = check_strokes(strokes, dim=3)
    far = 2.0 * robot.max_reach
    for i, s in enumerate(checked):
        d = np.linalg.norm(s, axis=1)
        if d.max() > far:
            j = int(np.argmax(d > far))
            raise InvalidInput(
                f"strokes[{i}][{j}]",
                f"{d[j]:.3g} m from the base, far outside the arm's reach "
                f"({robot.max_reach:.3g} m); strokes are in metres in the robot base frame",
            )
    return checked


@dataclass(frozen=True, eq=False)
class _Tracking:
    """How closely the solved tip follows the strokes (see :class:`LedPathPlan`)."""

    deviations: NDArray[np.float64]
    max_axis_error: float
    out_of_reach: NDArray[np.int64]


def _tracking(
    robot: Robot,
    samples: _Samples,
    solution: TrajectorySolution,
    *,
    on_segment: NDArray[np.bool_],
    normal: NDArray[np.float64],
    reach_tolerance: float,
) -> _Tracking:
    tendons, led = solution.tendons, samples.led
    tips = solution.tip_transforms[:, :3, 3]
    mid_q = 0.5 * (tendons[:-1][on_segment] + tendons[1:][on_segment])
    mid_des = 0.5 * (samples.positions[:-1][on_segment] + samples.positions[1:][on_segment])
    mid_tip = tip_positions(robot, mid_q)
    deviations = np.concatenate(
        [
            np.linalg.norm(tips[led] - samples.positions[led], axis=1),
            np.linalg.norm(mid_tip - mid_des, axis=1),
        ]
    )
    cos = np.clip(solution.tip_transforms[:, :3, 2][led] @ normal, -1.0, 1.0)
    bad = led & (
        (np.array([s != "converged" for s in solution.statuses]))
        | (solution.position_errors > reach_tolerance)
    )
    return _Tracking(
        deviations=deviations,
        max_axis_error=float(np.arccos(cos).max(initial=0.0)),
        out_of_reach=np.flatnonzero(bad).astype(np.int64),
    )


def _timed(
    robot: Robot,
    solution: TrajectorySolution,
    *,
    on_segment: NDArray[np.bool_],
    segment_lengths: NDArray[np.float64],
    limits: _Limits,
) -> PathTiming:
    """Times of the samples: the tip speed on strokes, the travel speed between them, the
    tendon limits everywhere, and a dwell at each dot."""
    dots = np.flatnonzero(on_segment & (segment_lengths == 0.0))
    return time_parametrize(
        solution.tendons,
        solution.tip_transforms[:, :3, 3],
        max_tip_speed=np.where(on_segment, limits.tip_speed, limits.travel_speed),
        max_tendon_speed=robot.actuation.max_tendon_speed,
        max_tendon_acceleration=robot.actuation.max_tendon_acceleration,
        stops=np.concatenate([dots, dots + 1]),
        dwell=np.concatenate([np.full(len(dots), limits.dot_time), np.zeros(len(dots))]),
    )


def plan_led_path(
    robot: Robot,
    strokes: Sequence[ArrayLike],
    *,
    tip_speed: float = 0.02,
    travel_speed: float | None = None,
    plane: DrawingPlane | None = None,
    spacing: float = DEFAULT_SPACING,
    travel_spacing: float | None = None,
    initial: ArrayLike | None = None,
    method: IKMethod = "cost3",
    mode: Literal["whole", "stepwise"] = "whole",
    compare_stepwise: bool = True,
    reach_tolerance: float = 1e-3,
    led_delay: float | None = None,
    dot_time: float = 0.25,
    options: IKOptions | None = None,
) -> LedPathPlan:
    """Plan the tendon trajectory that traces ``strokes`` with the LED.

    Args:
        robot: The robot.
        strokes: Strokes (K_i, 3) in the robot base frame (m), on ``plane``.
        tip_speed: Largest tip speed while the LED is on (m/s).
        travel_speed: Largest tip speed on travel moves (m/s); default ``2 * tip_speed``.
        plane: The drawing plane (its normal is the LED direction); default
            :func:`core.paths.drawing_plane.default_drawing_plane`.
        spacing: Arc-length step of the LED-on samples (m), in [0.0002, 0.05].
        travel_spacing: Step of the travel moves (m); default ``2 * spacing``.
        initial: Tendons at the start (N, 3) (m); default a straight arm. The first travel move
            starts at its tip.
        method: IK method of the stepwise solve (and the warm start of "whole").
        mode: "whole" (smooth whole-trajectory IK) or "stepwise".
        compare_stepwise: Also solve stepwise in the same run to report the smoothness ratio.
        reach_tolerance: An LED-on sample whose solved position misses by more than this (m),
            or whose solve did not converge, is flagged out of reach.
        dot_time: How long the LED stays on at a single-point stroke (a dot) (s).
        led_delay: LED switching delay for players (s); default the motor time constant
            (a first-order lag trails a steady motion by exactly that).
        options: IK solver settings.

    Raises:
        ValueError: empty or malformed strokes, points far outside the arm's reach, a path
            that needs more than 10,000 samples, or bad limits.
    """
    limits = _checked_limits(
        robot,
        tip_speed=tip_speed,
        travel_speed=travel_speed,
        spacing=spacing,
        travel_spacing=travel_spacing,
        mode=mode,
        dot_time=dot_time,
        led_delay=led_delay,
    )
    checked = _strokes_near_the_arm(robot, strokes)
    plane = plane or default_drawing_plane(robot)
    q0 = (
        robot.straight_tendons()
        if initial is None
        else robot.check_tendons(initial, name="initial")
    )
    T0 = forward_kinematics(robot, q0)
    samples = _assemble(
        checked,
        start=T0[:3, 3],
        start_axis=T0[:3, 2],
        axis=plane.normal,
        spacing=limits.spacing,
        travel_spacing=limits.travel_spacing,
    )
    K = len(samples.positions)
    if K > MAX_TRAJECTORY_STEPS:
        raise InvalidInput(
            "strokes",
            f"the path needs {K} samples at spacing {spacing} m, at most "
            f"{MAX_TRAJECTORY_STEPS}; use a larger spacing or a smaller drawing",
        )
    targets = [
        Target(position=p, axis=a) for p, a in zip(samples.positions, samples.axes, strict=True)
    ]
    solution, stepwise, ik_mode = _solve(
        robot,
        targets,
        method=method,
        mode=mode,
        compare_stepwise=compare_stepwise,
        initial=q0,
        options=options,
    )
    solve_time = solution.total_time + (
        stepwise.total_time if stepwise is not None and stepwise is not solution else 0.0
    )
    led = samples.led
    on_segment = led[:-1] & led[1:] & (samples.stroke[:-1] == samples.stroke[1:])
    tracking = _tracking(
        robot,
        samples,
        solution,
        on_segment=on_segment,
        normal=plane.normal,
        reach_tolerance=reach_tolerance,
    )
    segment_lengths = np.linalg.norm(np.diff(samples.positions, axis=0), axis=1)
    timing = _timed(
        robot, solution, on_segment=on_segment, segment_lengths=segment_lengths, limits=limits
    )
    step_s = None
    if stepwise is not None and (stepwise is not solution or compare_stepwise):
        step_s = stepwise.smoothness
    ratio = None if not step_s else solution.smoothness / step_s
    deviations, out = tracking.deviations, tracking.out_of_reach
    return LedPathPlan(
        times=timing.times,
        tendons=solution.tendons,
        led=led.copy(),
        stroke_index=samples.stroke,
        desired_positions=samples.positions,
        tip_positions=solution.tip_transforms[:, :3, 3],
        tip_axes=solution.tip_transforms[:, :3, 2],
        axis=plane.normal.copy(),
        deviations=deviations,
        max_deviation=float(deviations.max(initial=0.0)),
        rms_deviation=float(np.sqrt(np.mean(deviations**2))) if len(deviations) else 0.0,
        max_axis_error=tracking.max_axis_error,
        smoothness=float(solution.smoothness),
        stepwise_smoothness=None if step_s is None else float(step_s),
        smoothness_ratio=ratio,
        duration=timing.duration,
        timing=timing,
        ik_mode=ik_mode,
        solve_time=solve_time,
        out_of_reach=out,
        out_of_reach_positions=samples.positions[out],
        path_length=float(segment_lengths[on_segment].sum()),
        travel_length=float(segment_lengths[~on_segment].sum()),
        led_delay=limits.led_delay,
    )
