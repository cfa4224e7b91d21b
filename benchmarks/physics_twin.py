"""The MuJoCo physics twin against the constant-curvature (CC) model, all in one run.

1. Consistency: gravity off, no payload, stiff tendons: static tip vs CC FK of the measured
   tendons over random in-bound configurations (K = 16, and the default K = 8).
2. Open loop under gravity: the paper's pick-and-place path played on the twin; tip error
   against CC FK of the measured tendons, 0 g and 50 g payload.
3. Closed loop: the straight-line multi-pose task of benchmarks/feedback_tracking.py, mocap
   (120 Hz, 10 ms, noise) reading the twin's tip; RMS errors open/closed (50 g payload).
4. Grow to shape: the planned insertion of wall_two_holes and maze run on the twin; largest
   contact force and where.
5. Real time: the twin's per-step cost against the CC simulator's, and its real-time factor
   alongside the 30 Hz control loop (the twin as ``serve`` builds it: default scene, floor).
6. Payload: the largest tip payload the twin carries in a few poses (the start pose of the
   studio among them) without folding onto the floor and coming back when it is taken off.

    .venv/bin/python benchmarks/physics_twin.py [--configs 200] [--hold 3]
    .venv/bin/python benchmarks/physics_twin.py --only-realtime | --only-payload
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import socket
import threading
import time

import numpy as np
from numpy.typing import NDArray

from app.devices.mocap import SimulatedMocap
from app.devices.physics import ArmTwin, PhysicsDevice, twin_options
from app.devices.simulator import SimulatorDevice
from app.grow.plan import plan_from_result
from app.grow.service import run_plan
from app.live.controller import START_EXTENSION, StudioController
from app.scenes.scene import load_scene
from app.schemas.grow import InsertionPlanRequest
from core import Robot, Target, solve_ik, solve_trajectory
from core.control import FeedbackGains, encoder_reading, feedback_step, pose_errors
from core.kinematics import forward_kinematics
from core.physics import TwinOptions
from core.presets import pick_and_place_targets

CHUNK = 4
"""Physics steps between two looks at the twin in the closed loop (4 ms)."""
PAYLOAD_HOLD = 10.0
"""Seconds a payload hangs, then as long without it, in the payload search (simulated)."""
PAYLOAD_GRID = 5.0
"""Resolution of the payload search (g): the studio slider's step."""
IMPERFECTION = 1e-3
"""How far tendon 1 of every module is off its pose in the payload search (m), shorter (the
arm leans towards tendon 1) or longer (away from it, between tendons 2 and 3): a perfectly
straight simulated column never buckles, a real one (or one the gizmo has touched) does, and
the two directions are the weakest and the strongest of the three-tendon module."""


def consistency(robot: Robot, *, links: int, configs: int, seed: int) -> NDArray[np.float64]:
    """Tip errors (m) of the settled twin against CC FK over random configurations."""
    physics = dataclasses.replace(robot.physics, links_per_module=links, tendon_stiffness=1e5)
    stiff = dataclasses.replace(robot, physics=physics)
    twin = ArmTwin(stiff, options=TwinOptions(gravity=np.zeros(3)))
    rng = np.random.default_rng(seed)
    errors = []
    for _ in range(configs):
        q = encoder_reading(
            rng.uniform(robot.tendon_lower, robot.tendon_upper),
            metres_per_count=robot.actuation.metres_per_count,
        )
        q = np.clip(q, robot.tendon_lower, robot.tendon_upper)
        twin.reset(q)
        twin.settle(max_time=3.0, speed_tol=5e-5)
        errors.append(np.linalg.norm(twin.tip_pose()[:3, 3] - forward_kinematics(stiff, q)[:3, 3]))
    return np.array(errors)


def play(device: PhysicsDevice, tendons: NDArray[np.float64], *, dt: float) -> NDArray[np.float64]:
    """Play tendon steps at ``dt`` s each; tip error (m) vs CC FK of the measured tendons."""
    robot = device.robot
    steps = max(1, round(dt / device.twin.timestep))
    errors = []
    for q in tendons:
        device.send_tendon_targets(q)
        device.advance(steps)
        measured = np.clip(
            device.read_state().measured_tendons, robot.tendon_lower, robot.tendon_upper
        )
        model = forward_kinematics(robot, measured)
        errors.append(np.linalg.norm(device.measured_tip()[:3, 3] - model[:3, 3]))
    return np.array(errors)


def straight_line_targets(n_poses: int) -> list[Target]:
    """Tip on a 12 cm line at 0.36 m height, tip axis vertical (as feedback_tracking.py)."""
    xs = np.linspace(-0.06, 0.06, n_poses)
    return [Target(position=np.array([x, 0.02, 0.36]), axis=np.array([0.0, 0.0, 1.0])) for x in xs]


def track(
    robot: Robot, payload: float, *, feedback: bool, hold: float, seed: int
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hold each line target ``hold`` s on the twin; true position/orientation errors."""
    targets = straight_line_targets(5)
    feed_forward, previous = [], None
    for target in targets:
        solution = solve_ik(robot, target, previous=previous)
        feed_forward.append(solution.tendons)
        previous = solution.tendons
    device = PhysicsDevice(
        robot, options=twin_options(robot, None, payload_grams=payload), initial=feed_forward[0]
    )
    mocap = SimulatedMocap(seed=seed)
    gains = FeedbackGains()
    offset = np.zeros_like(feed_forward[0])
    last: float | None = None
    dt = CHUNK * device.twin.timestep
    e_p, e_o = [], []
    for k in range(round(hold * len(targets) / dt)):
        t = k * dt
        i = min(int(t / hold), len(targets) - 1)
        sample = mocap.latest(now=t)
        if feedback and sample is not None and (last is None or sample.captured > last):
            step_dt = 1.0 / mocap.rate_hz if last is None else sample.captured - last
            offset = feedback_step(
                robot,
                feed_forward=feed_forward[i],
                offset=offset,
                T_measured=sample.T_base_tip,
                target=targets[i],
                dt=step_dt,
                gains=gains,
            )
            last = sample.captured
        command = np.clip(feed_forward[i] + offset, robot.tendon_lower, robot.tendon_upper)
        device.send_tendon_targets(command)
        device.advance(CHUNK)
        T_true = device.measured_tip()
        mocap.observe(T_true, t=t)
        p, o = pose_errors(T_true, targets[i])
        e_p.append(p)
        e_o.append(o)
    return np.array(e_p), np.array(e_o)


def rms(x: NDArray[np.float64]) -> float:
    return float(np.sqrt(np.mean(x**2)))


def grow(robot: Robot, scene_name: str) -> str:
    """Run the scene's planned insertion on the twin; the largest contact force and where."""
    scene = load_scene(scene_name)
    result = run_plan(robot, InsertionPlanRequest(scene=scene_name))
    plan = plan_from_result(result, scene=scene_name, method="full", status=result["status"])
    tendons, steps = plan.timeline(robot.actuation.max_tendon_speed)
    device = PhysicsDevice(robot, options=twin_options(robot, scene), initial=tendons[0])
    per_sample = round(0.05 / device.twin.timestep)
    worst, where, touching = 0.0, "nowhere", 0
    for q, step in zip(tendons, steps, strict=True):
        device.set_stage(plan.stage_at(float(step)))
        device.send_tendon_targets(q)
        device.advance(per_sample)
        contacts = device.snapshot().contacts
        touching += bool(contacts)
        for c in contacts:
            if c.force > worst:
                worst = c.force
                p = np.round(np.array(c.position) * 1e3).astype(int).tolist()
                where = f"{c.obstacle}, module {c.module + 1} link {c.link + 1}, at {p} mm (base)"
    model_tip = forward_kinematics(robot, tendons[-1])[:3, 3]
    model_tip[2] += plan.stage_at(float(steps[-1]))  # the twin's world is the stage base
    tip_gap = np.linalg.norm(device.measured_tip()[:3, 3] - model_tip)
    return (
        f"{scene_name:15s} plan {result['status']}, {len(tendons)} samples; in contact "
        f"{touching}/{len(tendons)}; max force {worst:.2f} N on {where}; final tip vs CC "
        f"{tip_gap * 1e3:.1f} mm"
    )


def shipped_options(robot: Robot) -> TwinOptions:
    """The twin's options as ``python -m app serve --device physics`` builds them (its default
    scene: upright on the floor)."""
    return twin_options(robot, load_scene("default"))


def imperfect(robot: Robot, tendons: NDArray[np.float64], lean: float) -> NDArray[np.float64]:
    """``tendons`` (N, 3) with tendon 1 of every module ``lean`` longer (m); where that leaves
    the bounds, the other tendons of the module ``lean`` shorter instead (the same lean)."""
    q = np.array(tendons, dtype=float)
    moved = q[:, 0] + lean
    inside = (moved >= robot.tendon_lower[:, 0]) & (moved <= robot.tendon_upper[:, 0])
    q[inside, 0] = moved[inside]
    q[~inside, 1:] -= lean
    return np.clip(q, robot.tendon_lower, robot.tendon_upper)


def carries(robot: Robot, pose: NDArray[np.float64], grams: float) -> tuple[bool, str]:
    """Whether the twin at ``pose`` (N, 3) (m) carries ``grams`` hung at once: for
    ``PAYLOAD_HOLD`` s it stays within what the arm can hold (not folded onto the floor, sagging
    less than a quarter of its length), and without the payload it is back (2 mm)."""
    device = PhysicsDevice(robot, options=shipped_options(robot), initial=pose)
    rest = device.measured_tip()[:3, 3]
    device.set_payload(grams)
    look = 50  # steps between two looks
    worst = 0.0
    for _ in range(round(PAYLOAD_HOLD / (look * device.twin.timestep))):
        device.advance(look)
        hold = device.holding()
        worst = max(worst, hold.sag)
        if hold.fold_clearance is not None:
            return False, "folds onto the floor"
        if not hold.holds:
            return False, f"sags {hold.sag * 1e3:.0f} mm (limit {hold.sag_limit * 1e3:.0f} mm)"
    device.set_payload(0.0)
    device.advance(round(PAYLOAD_HOLD / device.twin.timestep))
    back = float(np.linalg.norm(device.measured_tip()[:3, 3] - rest))
    if back >= 2e-3:
        return False, f"stays {back * 1e3:.0f} mm off once unloaded"
    return True, f"sag up to {worst * 1e3:.1f} mm, back within {back * 1e3:.2f} mm"


def payload_limit(robot: Robot, pose: NDArray[np.float64], *, top: float = 2000.0) -> str:
    """The largest payload (g, on the slider's grid) the twin carries at ``pose``: 100 g steps,
    then halving between the last carried and the first not carried."""
    seen: dict[float, tuple[bool, str]] = {}

    def trial(grams: float) -> bool:
        seen[grams] = carries(robot, pose, grams)
        return seen[grams][0]

    if not trial(0.0):
        return f"beyond what it can hold with no payload: it {seen[0.0][1]}"
    held, grams = 0.0, 100.0  # the heaviest payload carried so far, the next to try (g)
    while grams <= top and trial(grams):
        held, grams = grams, grams + 100.0
    if grams > top:
        return f"carries {top:.0f} g and more"
    failed = grams
    while failed - held > PAYLOAD_GRID:
        mid = round((held + failed) / 2 / PAYLOAD_GRID) * PAYLOAD_GRID
        held, failed = (mid, failed) if trial(mid) else (held, mid)
    return f"carries {held:.0f} g ({seen[held][1]}); at {failed:.0f} g it {seen[failed][1]}"


def payloads(robot: Robot) -> None:
    """Section 6: the largest payload the twin carries, pose by pose."""
    print(
        f"\n6. payload the twin carries (hung at once, {PAYLOAD_HOLD:g} s on, {PAYLOAD_HOLD:g} s "
        f"off; tendon 1 of each module {IMPERFECTION * 1e3:g} mm off; default scene, floor)"
    )
    poses = {
        f"start (straight, {START_EXTENSION * 1e3:g} mm)": robot.straight_tendons(
            extension=START_EXTENSION
        ),
        "compressed (straight, 0 mm)": robot.straight_tendons(extension=0.0),
        "extended (straight, 100 mm)": robot.straight_tendons(extension=0.1),
        "bent (0, 20, 20 mm per module)": np.array([[0.0, 0.02, 0.02]] * robot.n_modules),
    }
    for name, pose in poses.items():
        for lean, towards in ((-IMPERFECTION, "towards tendon 1"), (IMPERFECTION, "away")):
            t0 = time.perf_counter()
            limit = payload_limit(robot, imperfect(robot, pose, lean))
            took = time.perf_counter() - t0
            print(f"   {name:30s} leaning {towards:16s} {limit} ({took:.0f} s)", flush=True)


def step_costs(robot: Robot, *, steps: int = 2000) -> tuple[float, float]:
    """CPU time of one 1 ms step: the CC simulator's and the twin's (motor model included)."""
    sim = SimulatorDevice(robot)
    sim.send_tendon_targets(robot.straight_tendons(extension=0.05))
    t0 = time.process_time()
    for _ in range(steps):
        sim.step(0.001)
    cc = (time.process_time() - t0) / steps
    twin = PhysicsDevice(
        robot, options=shipped_options(robot), initial=robot.straight_tendons(extension=0.04)
    )
    twin.send_tendon_targets(robot.straight_tendons(extension=0.05))
    t0 = time.process_time()
    twin.advance(steps)
    return cc, (time.process_time() - t0) / steps


def real_time_factor(robot: Robot, *, seconds: float) -> tuple[float, float]:
    """The twin's real-time factor while the 30 Hz control loop plays pick-and-place and the
    studio (its viser server, drawing the twin every frame) runs in the same process: since
    connect (planning the path in the same process included) and over the last 2 s."""
    from app.studio.studio import Studio

    device = PhysicsDevice(
        robot, options=shipped_options(robot), initial=robot.straight_tendons(extension=0.05)
    )
    controller = StudioController(robot, device)
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    studio = Studio(controller, port=port)
    controller.start()  # as ``serve`` does: the device connects once the studio is built
    try:
        tendons, _ = controller.pick_and_place()
        controller.play(tendons, dt=0.05)
        threading.Event().wait(seconds)
        snap = device.snapshot()
    finally:
        studio.feedback_panel.close()
        controller.close()
        studio.stop()
    return snap.real_time_factor, snap.recent_real_time_factor


def main() -> None:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--configs", type=int, default=200, help="random configurations")
    parser.add_argument("--hold", type=float, default=3.0, help="seconds per line pose")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--realtime-seconds", type=float, default=6.0, help="seconds of the real-time run"
    )
    parser.add_argument(
        "--only-realtime", action="store_true", help="run section 5 (real time) only"
    )
    parser.add_argument("--only-payload", action="store_true", help="run section 6 (payload) only")
    args = parser.parse_args()
    robot = Robot()
    print(f"robot: the paper's 3 modules; twin K = {robot.physics.links_per_module} links/module")

    if args.only_realtime:
        realtime(robot, args)
        return
    if args.only_payload:
        payloads(robot)
        return
    print(f"\n1. consistency, gravity off, stiff tendons, {args.configs} random configurations")
    for links in (16, 8):
        t0 = time.perf_counter()
        e = consistency(robot, links=links, configs=args.configs, seed=args.seed) * 1e3
        print(
            f"   K = {links:2d}: tip vs CC FK max {e.max():.3f} mm, median {np.median(e):.3f} mm, "
            f"p95 {np.percentile(e, 95):.3f} mm, <= 1 mm: {np.mean(e <= 1.0) * 100:.0f}% "
            f"({time.perf_counter() - t0:.0f} s)"
        )

    print("\n2. open loop under gravity: pick-and-place (100 steps, 0.1 s each)")
    path = solve_trajectory(robot, pick_and_place_targets(robot), method="cost3").tendons
    for grams in (0.0, 50.0):
        device = PhysicsDevice(
            robot, options=twin_options(robot, None, payload_grams=grams), initial=path[0]
        )
        e = play(device, path, dt=0.1) * 1e3
        print(
            f"   {grams:4.0f} g: tip vs CC FK of measured tendons RMS {rms(e):.2f} mm, "
            f"max {e.max():.2f} mm"
        )

    print(f"\n3. mocap feedback on the twin (50 g payload), 5 poses x {args.hold:g} s")
    rows = {}
    for name, fb in (("open-loop IK", False), ("IK + feedback", True)):
        e_p, e_o = track(robot, 50.0, feedback=fb, hold=args.hold, seed=args.seed)
        t = np.arange(len(e_p)) * CHUNK * 1e-3
        steady = (t % args.hold) >= args.hold - 1.0  # the last second of every pose
        rows[name] = (
            rms(e_p) * 1e3,
            math.degrees(rms(e_o)),
            rms(e_p[steady]) * 1e3,
            math.degrees(rms(e_o[steady])),
        )
        r = rows[name]
        print(
            f"   {name:14s} RMS position {r[0]:7.2f} mm, orientation {r[1]:6.3f} deg; "
            f"steady (last 1 s per pose) {r[2]:6.2f} mm, {r[3]:6.3f} deg"
        )
    a, b = rows["open-loop IK"], rows["IK + feedback"]
    print(
        f"   ratio open/closed: position {a[0] / b[0]:.1f}x, orientation {a[1] / b[1]:.1f}x; "
        f"steady {a[2] / b[2]:.1f}x, {a[3] / b[3]:.1f}x (paper, hardware: ~5x and ~2.5x)"
    )

    print("\n4. grow to shape on the twin (planned insertion, gravity across the arm)")
    for name in ("wall_two_holes", "maze"):
        print("   " + grow(robot, name))

    realtime(robot, args)
    payloads(robot)


def realtime(robot: Robot, args: argparse.Namespace) -> None:
    """Section 5: per-step cost against the CC simulator, and the real-time factor."""
    print("\n5. real time")
    cc, twin = step_costs(robot)
    print(
        f"   per 1 ms step (CPU): CC simulator {cc * 1e6:.0f} us, twin {twin * 1e6:.0f} us "
        f"({twin / cc:.0f}x the CC simulator), {twin / 1e-3 * 100:.0f}% of real time"
    )
    rtf, recent = real_time_factor(robot, seconds=args.realtime_seconds)
    print(
        f"   real-time factor with the studio and the 30 Hz control loop playing pick-and-place: "
        f"{rtf:.2f}x since connect (path planning included), {recent:.2f}x over the last 2 s; "
        f"machine load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )


if __name__ == "__main__":
    main()
