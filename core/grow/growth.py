"""Grow-to-shape: follow-the-leader growth of the arm along a path of constant-curvature arcs.

Entry point :func:`grow_to_shape`. The growth order and the step-to-path matching are in
:mod:`core.grow.schedule`; the three methods in :mod:`core.grow.heuristic` (paper A2),
:mod:`core.grow.optimization` (paper eq. 3, "full") and :mod:`core.grow.selective`.
All positions are in the path frame: the base of the stage (or of the arm without a stage),
z along the unbent arm.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidInput
from core.grow.arc_path import ArcPath
from core.grow.heuristic import heuristic_arcs
from core.grow.optimization import (
    LAMBDA_PATH,
    GrowBounds,
    check_bounds,
    compiled_grow_step,
    optimize_step,
)
from core.grow.schedule import GrowthSchedule, desired_backbone, growth_schedule
from core.grow.selective import optimized_modules
from core.kinematics import arc_backbone_points, arc_parameters, clamp_arcs, tendons_from_arcs
from core.robot import Robot

GrowMethod = Literal["heuristic", "full", "selective"]
GROW_METHODS: tuple[GrowMethod, ...] = ("heuristic", "full", "selective")


@dataclass(frozen=True, eq=False)
class GrowthStep:
    """One growth step.

    Attributes:
        arcs: Module arcs (N, 3): S (m), theta (rad), phi (rad).
        tendons: Tendon extensions (N, 3) (m), clipped into the bounds.
        stage: Base stage insertion (m).
        tip_error: Tip distance to the path point it should be at (m).
        path_error: Mean distance of the N*M backbone points to their path points (m).
        solve_time: Time to compute this step's command (s).
        feasible: Whether the module arcs are within the tendon bounds (always true for
            "physical" bounds; "path_arcs" and "free" bounds ignore them).
    """

    arcs: NDArray[np.float64]
    tendons: NDArray[np.float64]
    stage: float
    tip_error: float
    path_error: float
    solve_time: float
    feasible: bool


@dataclass(frozen=True, eq=False)
class GrowthResult:
    """A whole growth, start (compressed arm) to final shape.

    Attributes:
        robot: The robot grown (a hypothetical one when ``min_module_length`` was given).
        path: The desired path.
        method: "heuristic", "full" or "selective".
        bounds: "path_arcs" (the paper's K/Phi bounds), "physical" (tendon bounds) or "free"
            (curvature unbounded).
        schedule: Scheduled stage insertion and module lengths per step.
        steps: The growth steps.
        backbones: Backbone points per step (K, N*M + 1, 3) in the path frame (m).
        desired: Path points matched to them (K, N*M + 1, 3) (m).
    """

    robot: Robot
    path: ArcPath
    method: GrowMethod
    bounds: GrowBounds
    schedule: GrowthSchedule
    steps: tuple[GrowthStep, ...]
    backbones: NDArray[np.float64]
    desired: NDArray[np.float64]

    @property
    def tip_errors(self) -> NDArray[np.float64]:
        """Tip error per step (m), shape (K,)."""
        return np.array([s.tip_error for s in self.steps])

    @property
    def path_errors(self) -> NDArray[np.float64]:
        """Path error per step (m), shape (K,)."""
        return np.array([s.path_error for s in self.steps])

    @property
    def solve_times(self) -> NDArray[np.float64]:
        """Solve time per step (s), shape (K,)."""
        return np.array([s.solve_time for s in self.steps])

    @property
    def tendons(self) -> NDArray[np.float64]:
        """Tendon extensions per step (K, N, 3) (m)."""
        return np.stack([s.tendons for s in self.steps])

    @property
    def arcs(self) -> NDArray[np.float64]:
        """Module arcs per step (K, N, 3)."""
        return np.stack([s.arcs for s in self.steps])

    @property
    def stages(self) -> NDArray[np.float64]:
        """Stage insertion per step (m), shape (K,)."""
        return np.array([s.stage for s in self.steps])


def hypothetical_robot(robot: Robot, min_module_length: float) -> Robot:
    """``robot`` with every module's minimum length L0 replaced (the paper's Fig. 7A study).

    Raises:
        ValueError: the length is not positive or not below every module's maximum length.
    """
    L0 = float(min_module_length)
    if not np.isfinite(L0) or L0 <= 0.0:
        raise InvalidInput("min_module_length", f"must be > 0 m, got {min_module_length}")
    Lmax = min(m.max_length for m in robot.modules)
    if Lmax <= L0:
        raise InvalidInput(
            "min_module_length", f"{L0:.4g} m must be below the module maximum length {Lmax:.4g} m"
        )
    modules = tuple(dataclasses.replace(m, min_length=L0) for m in robot.modules)
    return dataclasses.replace(robot, name=f"{robot.name}-L0={L0:.4g}", modules=modules)


def _variables_of_arcs(
    arcs: NDArray[np.float64],
    bounds: GrowBounds,
    robot: Robot,
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
) -> NDArray[np.float64]:
    if bounds == "path_arcs":
        S = arcs[:, 0]
        K = np.where(S > 0.0, arcs[:, 1] / S, 0.0)
        return np.stack([S, K, arcs[:, 2]], axis=1).ravel()
    if bounds == "free":
        S = arcs[:, 0]
        K = np.where(S > 0.0, arcs[:, 1] / S, 0.0)
        return np.stack([S, K * np.cos(arcs[:, 2]), K * np.sin(arcs[:, 2])], axis=1).ravel()
    return np.minimum(np.maximum(tendons_from_arcs(robot, arcs).ravel(), lower), upper)


def _arcs_of_variables(
    z: NDArray[np.float64], bounds: GrowBounds, robot: Robot
) -> NDArray[np.float64]:
    v = z.reshape(robot.n_modules, 3)
    if bounds == "path_arcs":
        arcs = np.stack([v[:, 0], v[:, 1] * v[:, 0], v[:, 2]], axis=1)
        flip = arcs[:, 1] < 0.0
        arcs[flip, 1] *= -1.0
        arcs[flip, 2] += np.pi
        return arcs
    if bounds == "free":
        K = np.hypot(v[:, 1], v[:, 2])
        return np.stack([v[:, 0], K * v[:, 0], np.arctan2(v[:, 2], v[:, 1])], axis=1)
    return arc_parameters(robot, v)


def _starting_points(
    heuristic: NDArray[np.float64],
    previous: NDArray[np.float64] | None,
    free: NDArray[np.float64],
    lower: NDArray[np.float64],
    upper: NDArray[np.float64],
    bounds: GrowBounds,
) -> NDArray[np.float64]:
    """Candidate starts (c, 3N): heuristic, previous step, and for "path_arcs" bounds the heuristic
    with free directions at mid-range (a planar path makes Phi at its bounds a stationary
    point the local solver cannot leave)."""
    starts = [heuristic]
    if previous is not None:
        starts.append(np.where(free > 0, previous, heuristic))
    if bounds == "path_arcs":
        mid = heuristic.copy()
        phi = np.arange(2, heuristic.size, 3)
        moving = free[phi] > 0
        mid[phi[moving]] = 0.5 * (lower[phi[moving]] + upper[phi[moving]])
        starts.append(mid)
    return np.stack(starts)


def seed_min_curvature(path: ArcPath) -> float:
    """Lower curvature bound of the paper's q_Smin (1/m).

    min{K_i} as printed, except 0 when consecutive arcs bend more than pi/2 apart: the paper's
    own transition (A2.1-A2.2, the pi flip) passes through zero curvature there, and with
    K >= min K > 0 the inverted S could only turn its bending plane out of the plane.
    """
    K, Phi = path.curvatures, path.directions
    flips = np.abs(np.angle(np.exp(1j * np.diff(Phi)))) > np.pi / 2.0
    straight = (K[:-1] <= 0.0) | (K[1:] <= 0.0)
    if np.any(flips & ~straight):
        return 0.0
    return float(K.min())


def _free_bounds(lengths: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of (S, K cos Phi, K sin Phi) per module: S fixed at the scheduled length, the
    curvature unbounded."""
    n = lengths.size
    lower = np.full((n, 3), -np.inf)
    upper = np.full((n, 3), np.inf)
    lower[:, 0] = upper[:, 0] = lengths
    return lower.ravel(), upper.ravel()


def _seed_bounds(
    path: ArcPath, lengths: NDArray[np.float64], K_lo: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounds of (S, K, Phi) per module: S fixed at the scheduled length, paper's K/Phi ranges."""
    n = lengths.size
    lower = np.empty((n, 3))
    upper = np.empty((n, 3))
    lower[:, 0] = upper[:, 0] = lengths
    lower[:, 1], upper[:, 1] = K_lo, path.curvatures.max()
    lower[:, 2], upper[:, 2] = path.directions.min(), path.directions.max()
    return lower.ravel(), upper.ravel()


def grow_to_shape(
    robot: Robot,
    path: ArcPath,
    *,
    method: GrowMethod = "heuristic",
    bounds: GrowBounds = "physical",
    min_module_length: float | None = None,
    steps: int = 50,
    base_stage: float | None = None,
    points_per_module: int = 10,
    lambda_path: float = LAMBDA_PATH,
) -> GrowthResult:
    """Grow the arm along ``path``, base module first.

    Args:
        robot: The robot.
        path: Desired path (its frame is the stage base, z along the unbent arm).
        method: "heuristic" (paper A2), "full" (paper eq. 3 on every module) or "selective"
            (eq. 3 only on modules straddling two desired arcs, the rest heuristic).
        bounds: "physical" (tendon bounds: every command is executable), "path_arcs" (the
            paper's K/Phi ranges of the path; arcs may need tendons outside the bounds) or "free"
            (curvature unbounded, module lengths as scheduled; a simulation study).
        min_module_length: Grow a hypothetical robot with this L0 (m) instead (Fig. 7A).
        steps: Number of growth states K >= 2 (start and final shape included).
        base_stage: Largest insertion (m) of a base linear stage along the path's leading
            straight part; None for no stage.
        points_per_module: M backbone points per module matched to the path.
        lambda_path: Weight of the path error (the tip gets 1 - lambda_path).

    Raises:
        ValueError: bad options, or a path the arm cannot cover (too short or too long).
    """
    if method not in GROW_METHODS:
        raise InvalidInput("method", f"must be one of {list(GROW_METHODS)}, got {method!r}")
    bounds = check_bounds(bounds)
    if not 0.0 <= lambda_path <= 1.0:
        raise InvalidInput("lambda_path", f"must be in [0, 1], got {lambda_path}")
    if isinstance(points_per_module, bool) or not 1 <= int(points_per_module) <= 100:
        raise InvalidInput("points_per_module", f"must be in [1, 100], got {points_per_module}")
    if min_module_length is not None:
        robot = hypothetical_robot(robot, min_module_length)
    schedule = growth_schedule(robot, path, steps=steps, base_stage=base_stage)
    N, M = robot.n_modules, int(points_per_module)
    kernel = compiled_grow_step(N, M, bounds) if method != "heuristic" else None
    params = np.concatenate([robot.min_lengths, robot.radii])
    tendon_bounds = (robot.tendon_lower.ravel(), robot.tendon_upper.ravel())
    K_lo = seed_min_curvature(path)
    previous: NDArray[np.float64] | None = None
    out_steps: list[GrowthStep] = []
    backbones = np.empty((schedule.n_steps, N * M + 1, 3))
    desired_all = np.empty_like(backbones)
    for k in range(schedule.n_steps):
        stage, lengths = float(schedule.stage[k]), schedule.lengths[k]
        t0 = time.perf_counter()
        desired_world = None
        arcs = heuristic_arcs(path, stage, lengths)
        clamped = np.zeros(N, dtype=bool)
        if bounds == "physical" and method != "full":
            # Full optimization starts from the clipped tendons instead; no need to clamp.
            wanted = arcs
            arcs = clamp_arcs(robot, arcs)
            clamped = np.abs(arcs[:, 1] - wanted[:, 1]) > 1e-9
        if kernel is not None:
            free_modules = optimized_modules(path, stage, lengths, selective=method == "selective")
            if bounds == "physical":
                # A module the heuristic had to clamp is off its arc too: optimize it as well.
                free_modules = free_modules | clamped
            if free_modules.any():
                desired_world = desired_backbone(path, stage, lengths, points_per_module=M)
                desired = desired_world - np.array([0.0, 0.0, stage])
                if bounds == "physical":
                    lower, upper = tendon_bounds
                elif bounds == "free":
                    lower, upper = _free_bounds(lengths)
                else:
                    lower, upper = _seed_bounds(path, lengths, K_lo)
                initial = _variables_of_arcs(arcs, bounds, robot, lower, upper)
                free = np.repeat(free_modules, 3).astype(float)
                initial = _starting_points(initial, previous, free, lower, upper, bounds)
                optimum = optimize_step(
                    kernel,
                    initial,
                    lower,
                    upper,
                    desired,
                    params,
                    free=free,
                    lambda_path=lambda_path,
                    # Tendon coordinates are Cartesian in the bend: no Phi-bound stationary
                    # points to escape, so the better start is enough.
                    scout_iterations=4 if bounds == "path_arcs" else 0,
                )
                previous = optimum.variables
                arcs = _arcs_of_variables(optimum.variables, bounds, robot)
        solve_time = time.perf_counter() - t0
        raw_tendons = tendons_from_arcs(robot, arcs)
        tendons = np.clip(raw_tendons, robot.tendon_lower, robot.tendon_upper)
        feasible = bool(np.all(np.abs(raw_tendons - tendons) < 1e-9))
        backbone = arc_backbone_points(arcs, points_per_module=M)
        backbone[:, 2] += stage
        if desired_world is None:
            desired_world = desired_backbone(path, stage, lengths, points_per_module=M)
        backbones[k], desired_all[k] = backbone, desired_world
        dist = np.linalg.norm(backbone - desired_world, axis=1)
        out_steps.append(
            GrowthStep(
                arcs=arcs,
                tendons=tendons,
                stage=stage,
                tip_error=float(dist[-1]),
                path_error=float(dist[1:].mean()),
                solve_time=solve_time,
                feasible=feasible,
            )
        )
    return GrowthResult(
        robot=robot,
        path=path,
        method=method,
        bounds=bounds,
        schedule=schedule,
        steps=tuple(out_steps),
        backbones=backbones,
        desired=desired_all,
    )
