"""Paper Fig. 6: straight-line multi-pose tracking, end plate parallel to the ground.

The plant is the model with realistic mismatch (core.control.plant_mismatch: radius errors, tendon
slack, gravity sag), its motors follow core.control.motor_model, and its tip is seen by simulated
motion capture (app.devices.mocap.SimulatedMocap: 120 Hz, 10 ms latency, noise). The same
targets run twice in the same process: open-loop IK feed-forward (the baseline) and IK
feed-forward + Jacobian feedback (core.control.pose_feedback). Printed: RMS position/orientation
errors of both, their ratio, and the feedback's convergence time after each pose change.

    .venv/bin/python benchmarks/feedback_tracking.py [--hold 4] [--poses 5] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from app.devices.mocap import SimulatedMocap
from core import Robot, Target, solve_ik
from core.control import (
    FeedbackGains,
    ModelMismatch,
    MotorParams,
    MotorState,
    feedback_step,
    motor_step,
    pose_errors,
    true_tip_transform,
)

SIM_RATE = 240.0


@dataclass
class Trace:
    """Errors of one run against time (true pose, not the noisy measurement)."""

    t: NDArray[np.float64]
    position_error: NDArray[np.float64]
    orientation_error: NDArray[np.float64]
    pose_index: NDArray[np.int64]


def straight_line_targets(n_poses: int) -> list[Target]:
    """Tip on a 12 cm straight line at 0.36 m height, tip axis vertical (plate level)."""
    xs = np.linspace(-0.06, 0.06, n_poses)
    return [Target(position=np.array([x, 0.02, 0.36]), axis=np.array([0.0, 0.0, 1.0])) for x in xs]


def run(
    robot: Robot,
    mismatch: ModelMismatch,
    targets: list[Target],
    feed_forward: list[NDArray[np.float64]],
    *,
    feedback: bool,
    hold: float,
    gains: FeedbackGains,
    seed: int,
) -> Trace:
    """Simulate holding each target for ``hold`` seconds; returns the error trace."""
    dt = 1.0 / SIM_RATE
    params = MotorParams.from_actuation(robot.actuation)
    mocap = SimulatedMocap(seed=seed)
    motors = MotorState.at_rest(feed_forward[0])
    offset = np.zeros_like(feed_forward[0])
    last_capture: float | None = None
    steps = round(hold * len(targets) * SIM_RATE)
    t_out = np.empty(steps)
    e_p, e_o = np.empty(steps), np.empty(steps)
    index = np.empty(steps, dtype=np.int64)
    for k in range(steps):
        t = k * dt
        i = min(int(t / hold), len(targets) - 1)
        if feedback:
            sample = mocap.latest(now=t)
            if sample is not None and (last_capture is None or sample.captured > last_capture):
                step_dt = (
                    1.0 / mocap.rate_hz if last_capture is None else sample.captured - last_capture
                )
                offset = feedback_step(
                    robot,
                    feed_forward=feed_forward[i],
                    offset=offset,
                    T_measured=sample.T_base_tip,
                    target=targets[i],
                    dt=step_dt,
                    gains=gains,
                )
                last_capture = sample.captured
        command = np.clip(feed_forward[i] + offset, robot.tendon_lower, robot.tendon_upper)
        motors = motor_step(
            motors, command, dt, params=params, lower=robot.tendon_lower, upper=robot.tendon_upper
        )
        T_true = true_tip_transform(robot, mismatch, motors.position)
        mocap.observe(T_true, t=t)
        t_out[k], index[k] = t, i
        e_p[k], e_o[k] = pose_errors(T_true, targets[i])
    return Trace(t=t_out, position_error=e_p, orientation_error=e_o, pose_index=index)


def rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x**2)))


def convergence_times(
    trace: Trace, *, hold: float, position_tol: float, orientation_tol: float
) -> list[float]:
    """Per pose: time after the change until both errors stay within tolerance (nan: never)."""
    out = []
    for i in np.unique(trace.pose_index):
        sel = trace.pose_index == i
        t = trace.t[sel] - i * hold
        bad = (trace.position_error[sel] > position_tol) | (
            trace.orientation_error[sel] > orientation_tol
        )
        if bad[-1]:
            out.append(math.nan)
        else:
            last_bad = np.flatnonzero(bad)
            out.append(float(t[last_bad[-1] + 1]) if last_bad.size else 0.0)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--hold", type=float, default=4.0, help="seconds per pose")
    parser.add_argument("--poses", type=int, default=5, help="poses along the line")
    parser.add_argument("--seed", type=int, default=1, help="mismatch and noise seed")
    args = parser.parse_args()
    robot = Robot()
    mismatch = ModelMismatch.random(
        robot, radius_error=0.06, max_slack=0.003, sag_compliance=0.08, seed=args.seed
    )
    targets = straight_line_targets(args.poses)
    feed_forward, previous = [], None
    for target in targets:
        solution = solve_ik(robot, target, previous=previous)
        if solution.status != "converged":
            raise SystemExit(f"IK did not converge for {target.position}: {solution.status}")
        feed_forward.append(solution.tendons)
        previous = solution.tendons
    gains = FeedbackGains()
    print(
        f"plant mismatch: radius x {np.round(mismatch.radius_scale, 3).tolist()}, slack up to "
        f"{mismatch.tendon_slack.max() * 1e3:.1f} mm, sag {mismatch.sag_compliance} rad/(N m)"
    )
    print(
        f"{args.poses} poses on a 12 cm line, {args.hold:g} s each; mocap 120 Hz, 10 ms latency, "
        f"0.2 mm / 0.1 deg noise; gains Kp = Ko = {gains.position_gain:g} 1/s"
    )
    traces = {}
    for name, fb in (("open-loop IK", False), ("IK + feedback", True)):
        t0 = time.perf_counter()
        traces[name] = run(
            robot,
            mismatch,
            targets,
            feed_forward,
            feedback=fb,
            hold=args.hold,
            gains=gains,
            seed=args.seed,
        )
        print(f"  simulated {name} in {time.perf_counter() - t0:.1f} s")
    steady = {
        name: tr.t - tr.pose_index * args.hold >= args.hold - 1.0 for name, tr in traces.items()
    }
    print()
    header = ("RMS pos (mm)", "RMS ori (deg)", "steady pos", "steady ori")
    print(f"{'':16s} {header[0]:>13s} {header[1]:>14s} {header[2]:>11s} {header[3]:>11s}")
    rows = {}
    for name, tr in traces.items():
        rows[name] = (
            rms(tr.position_error) * 1e3,
            math.degrees(rms(tr.orientation_error)),
            rms(tr.position_error[steady[name]]) * 1e3,
            math.degrees(rms(tr.orientation_error[steady[name]])),
        )
        r = rows[name]
        print(f"{name:16s} {r[0]:13.2f} {r[1]:14.3f} {r[2]:11.2f} {r[3]:11.3f}")
    a, b = rows["open-loop IK"], rows["IK + feedback"]
    print(
        f"{'ratio open/fb':16s} {a[0] / b[0]:12.1f}x {a[1] / b[1]:13.1f}x {a[2] / b[2]:10.1f}x "
        f"{a[3] / b[3]:10.1f}x   (paper: ~5x position, ~2.5x orientation)"
    )
    times = convergence_times(
        traces["IK + feedback"],
        hold=args.hold,
        position_tol=1e-3,
        orientation_tol=math.radians(0.25),
    )
    shown = ", ".join("never" if math.isnan(t) else f"{t:.2f}" for t in times)
    print(f"feedback convergence to 1 mm / 0.25 deg after each pose change (s): {shown}")
    print("  (paper: converges within 2 s)")


if __name__ == "__main__":
    main()
