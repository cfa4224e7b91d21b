"""LED paths: "WPI" text -> timed tendon trajectory; smoothness whole vs stepwise Cost 3;
planned and simulated deviation from the path.

Run: ``.venv/bin/python -m benchmarks.led_paths`` (or ``python benchmarks/led_paths.py``).

Figures: wall time text -> timed trajectory (goal <= 1 s, JIT warm-up and the
one-off reachable-region sampling excluded and printed separately); smoothness of the plan vs
stepwise Cost 3 on the same targets in the same run (ratio); max and RMS deviation of the
planned tip (FK of the planned tendons) from the desired path; the same for the simulated
actual tip (first-order motor model with the robot's speed/acceleration limits, commands
streamed at 100 Hz) while the LED is on; duration.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from app.paths.exports import timed_commands
from app.paths.text_strokes import text_strokes
from core import Robot, Target, forward_kinematics, solve_ik
from core.control import MotorState, motor_params, motor_step
from core.paths import (
    DEFAULT_SPACING,
    LedPathPlan,
    default_drawing_plane,
    plan_led_path,
    reachable_region,
)

COMMAND_DT = 0.01
SIM_DT = 0.002


def distance_to_polylines(
    points: NDArray[np.float64], polylines: list[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """Distance (M,) of each point to the nearest segment of any polyline (m)."""
    a = np.vstack([p[:-1] for p in polylines if len(p) > 1])
    b = np.vstack([p[1:] for p in polylines if len(p) > 1])
    ab = b - a
    best = np.full(len(points), np.inf)
    for start in range(0, len(points), 256):
        x = points[start : start + 256, None, :]
        t = np.clip(np.einsum("mkd,kd->mk", x - a, ab) / np.einsum("kd,kd->k", ab, ab), 0, 1)
        d = np.linalg.norm(x - (a + t[..., None] * ab), axis=2)
        best[start : start + 256] = d.min(axis=1)
    return best


def simulate(
    robot: Robot, plan: LedPathPlan, *, led_delay: float | None = None
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Actual tip positions (M, 3) and LED states (M,) when the plan streams to the motors."""
    t_cmd, q_cmd, led_cmd = timed_commands(plan, dt=COMMAND_DT, led_delay=led_delay)
    params = motor_params(robot)
    state = MotorState.at_rest(plan.tendons[0])
    tips, leds = [], []
    steps = round(COMMAND_DT / SIM_DT)
    for k in range(len(t_cmd)):
        for _ in range(steps):
            state = motor_step(
                state,
                q_cmd[k],
                SIM_DT,
                params=params,
                lower=robot.tendon_lower,
                upper=robot.tendon_upper,
            )
        tips.append(forward_kinematics(robot, state.position)[:3, 3])
        leds.append(bool(led_cmd[k]))
    return np.array(tips), np.array(leds)


def main() -> None:
    robot = Robot()
    plane = default_drawing_plane(robot)

    t0 = time.perf_counter()
    solve_ik(robot, Target(position=plane.origin, axis=plane.normal))
    jit = time.perf_counter() - t0
    t0 = time.perf_counter()
    region = reachable_region(robot, plane)
    region_time = time.perf_counter() - t0
    u0, u1, v0, v1 = region.rectangle
    print(f"JIT warm-up (first position+axis IK): {jit:.2f} s")
    print(
        f"reachable region of the default plane (one-off, memoized): {region_time:.2f} s; "
        f"largest rectangle {1e3 * (u1 - u0):.0f} x {1e3 * (v1 - v0):.0f} mm"
    )
    # Warm the whole-trajectory solver's compiled functions on a tiny problem.
    t0 = time.perf_counter()
    plan_led_path(robot, text_strokes("I", region, height=0.02), plane=plane, spacing=0.01)
    warm = time.perf_counter() - t0
    print(f"planner warm-up (tiny plan, whole + stepwise): {warm:.2f} s")

    rows = []
    modes: tuple[tuple[str, Literal["whole", "stepwise"], bool, float], ...] = (
        ("stepwise Cost 3", "stepwise", False, DEFAULT_SPACING),
        ("whole", "whole", False, DEFAULT_SPACING),
        ("whole + stepwise comparison", "whole", True, DEFAULT_SPACING),
        ("whole + stepwise comparison", "whole", True, 0.002),
    )
    for label, mode, compare, spacing in modes:
        t0 = time.perf_counter()
        strokes = text_strokes("WPI", region, height=0.08)
        plan = plan_led_path(
            robot, strokes, plane=plane, mode=mode, compare_stepwise=compare, spacing=spacing
        )
        wall = time.perf_counter() - t0
        rows.append((label, plan, wall))
        print(
            f"\n'WPI' (cap height 80 mm, {spacing * 1e3:.0f} mm samples) -> timed "
            f"trajectory, {label}: {wall:.3f} s wall "
            f"(IK {plan.solve_time:.3f} s, mode used {plan.ik_mode}); goal <= 1 s"
        )
        print(
            f"  samples {len(plan.times)}, LED path {plan.path_length * 1e3:.0f} mm, travel "
            f"{plan.travel_length * 1e3:.0f} mm, duration {plan.duration:.1f} s at 20 mm/s"
        )
        print(
            f"  planned deviation: max {plan.max_deviation * 1e3:.4f} mm, RMS "
            f"{plan.rms_deviation * 1e3:.4f} mm; axis error max "
            f"{np.degrees(plan.max_axis_error):.4f} deg; out of reach {len(plan.out_of_reach)}"
        )
        print(
            f"  peaks: tendon speed {plan.timing.peak_tendon_speed * 1e3:.1f} mm/s "
            f"(limit {robot.actuation.max_tendon_speed * 1e3:.0f}), tendon accel "
            f"{plan.timing.peak_tendon_acceleration:.3f} m/s^2 "
            f"(limit {robot.actuation.max_tendon_acceleration}), smoothness "
            f"{plan.smoothness:.4f} m"
        )
    stepwise_plan, whole_plan = rows[0][1], rows[2][1]
    ratio = whole_plan.smoothness_ratio
    print(
        f"\nsmoothness (sum |tendon change|): whole {whole_plan.smoothness:.4f} m vs stepwise "
        f"Cost 3 {whole_plan.stepwise_smoothness:.4f} m -> ratio "
        f"{'n/a' if ratio is None else f'{ratio:.4f}'} (ik_mode {whole_plan.ik_mode})"
    )
    print(f"wall-time ratio whole / stepwise: {rows[1][2] / rows[0][2]:.2f}")

    runs = (
        ("stepwise", stepwise_plan, None),
        ("whole", whole_plan, None),
        ("whole, LED not delayed", whole_plan, 0.0),
    )
    for label, plan, delay in runs:
        t0 = time.perf_counter()
        tips, led = simulate(robot, plan, led_delay=delay)
        sim_time = time.perf_counter() - t0
        desired = [
            plan.desired_positions[(plan.stroke_index == i) & plan.led]
            for i in np.unique(plan.stroke_index[plan.led])
        ]
        d = distance_to_polylines(tips[led], desired)
        print(
            f"simulated actual-vs-desired path deviation ({label}, LED on, motor model tau "
            f"{robot.actuation.motor_time_constant * 1e3:.0f} ms, {1 / COMMAND_DT:.0f} Hz "
            f"commands, LED delay {plan.led_delay if delay is None else delay:.3f} s): "
            f"RMS {np.sqrt(np.mean(d**2)) * 1e3:.3f} mm, max {d.max() * 1e3:.3f} mm "
            f"over {len(d)} samples (goal <= 1 mm RMS) [{sim_time:.1f} s to simulate]"
        )


if __name__ == "__main__":
    main()
