"""Insertion planner: a collision-free path of constant-curvature arcs to a goal, then growth.

The paper assumes the path "is predetermined by some other path-planning algorithm"; this is
one. The path is a straight stage insertion d (when the scene has a base linear stage) followed
by one arc per module, parametrized by the module tendon extensions, so every arc is within
the module limits (curvature, length range) by construction. Obstacles come in as a clearance
function (points (M, 3) in the robot base frame -> signed distance to the nearest obstacle
(M,), m, negative inside), so core needs no geometry library.

Search: deterministic random starts in (d, tendons), the most promising refined by a damped
Gauss-Newton on [goal residual; approach residual; hinge max(0, r + margin - clearance)] at
sampled path points (clearance gradients by finite differences in point space). A candidate
is accepted when it reaches the goal, its path keeps the tube clear by the margin, and the
grow-to-shape along it keeps the body clear at every growth step.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.grow.arc_path import ArcPath
from core.grow.growth import GrowMethod, GrowthResult, grow_to_shape
from core.kinematics import arc_parameters
from core.robot import Robot

ClearanceFunction = Callable[[NDArray[np.float64]], NDArray[np.float64]]
PlanStatus = Literal["ok", "collision", "unreachable"]


@dataclass(frozen=True)
class PlannerOptions:
    """Planner settings.

    Attributes:
        margin: Clearance required between the tube surface and obstacles (m).
        points_per_module: Path samples per module for the clearance check.
        stage_points: Path samples along the stage insertion.
        goal_tolerance: Largest accepted tip distance to the goal (m).
        approach_tolerance: Largest accepted tip-axis angle to the approach direction (rad).
        starts: Random starts scored.
        refine: Best starts refined.
        iterations: Gauss-Newton iterations per refinement.
        growth_method: Grow-to-shape method used to check the growth.
        growth_steps: Growth steps checked.
        seed: Random seed (plans are deterministic).
        time_budget: Stop refining new candidates after this long (s); the best so far wins.
    """

    margin: float = 0.01
    points_per_module: int = 6
    stage_points: int = 6
    goal_tolerance: float = 0.005
    approach_tolerance: float = 0.15
    starts: int = 48
    refine: int = 8
    iterations: int = 40
    growth_method: GrowMethod = "full"
    growth_steps: int = 30
    seed: int = 0
    time_budget: float = 5.0


@dataclass(frozen=True, eq=False)
class InsertionPlan:
    """A planned insertion.

    Attributes:
        status: "ok" (reached, collision-free path and growth), "collision" (the best
            candidate touches an obstacle on its path or during growth) or "unreachable".
        path: Desired path: stage straight (if any) then one arc per module.
        stage: Stage insertion of the final shape (m).
        tendons: Final tendon extensions (N, 3) (m).
        tip_error: Final tip distance to the goal (m).
        approach_error: Final tip-axis angle to the approach direction (rad; 0 if none).
        path_points: Sampled path points (P, 3) (m).
        path_clearance: Tube-surface clearance at them (P,) (m).
        growth: The grow-to-shape along the path.
        growth_clearance: Smallest tube-surface clearance per growth step (K,) (m).
        candidates: Candidates refined.
        solve_time: Planning time including the growth check (s).
    """

    status: PlanStatus
    path: ArcPath
    stage: float
    tendons: NDArray[np.float64]
    tip_error: float
    approach_error: float
    path_points: NDArray[np.float64]
    path_clearance: NDArray[np.float64]
    growth: GrowthResult
    growth_clearance: NDArray[np.float64]
    candidates: int
    solve_time: float

    @property
    def min_clearance(self) -> float:
        """Smallest tube clearance along the path and over the growth (m)."""
        return float(min(self.path_clearance.min(), self.growth_clearance.min()))


@dataclass
class _Problem:
    robot: Robot
    clearance: ClearanceFunction
    goal: NDArray[np.float64]
    approach: NDArray[np.float64] | None
    max_stage: float
    options: PlannerOptions
    radius: float

    @property
    def n_vars(self) -> int:
        return 1 + self.robot.n_tendons

    def lower(self) -> NDArray[np.float64]:
        return np.concatenate([[0.0], self.robot.tendon_lower.ravel()])

    def upper(self) -> NDArray[np.float64]:
        return np.concatenate([[self.max_stage], self.robot.tendon_upper.ravel()])

    def path(self, x: NDArray[np.float64]) -> ArcPath:
        arcs = arc_parameters(self.robot, np.clip(x[1:], self.lower()[1:], self.upper()[1:]))
        K = np.where(arcs[:, 0] > 0, arcs[:, 1] / arcs[:, 0], 0.0)
        rows = np.stack([arcs[:, 0], K, arcs[:, 2]], axis=1)
        if x[0] > 1e-9:
            rows = np.vstack([[x[0], 0.0, 0.0], rows])
        return ArcPath.from_rows(rows)

    def samples(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        d = float(x[0])
        S = arc_parameters(self.robot, np.clip(x[1:], self.lower()[1:], self.upper()[1:]))[:, 0]
        M = self.options.points_per_module
        s = [np.linspace(0.0, d, self.options.stage_points)] if d > 1e-9 else [[0.0]]
        start = d
        for length in S:
            s.append(start + length * np.arange(1, M + 1) / M)
            start += length
        return np.concatenate(s)

    def geometry(self, x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(sampled points (P, 3), tip frame (4, 4))."""
        path = self.path(x)
        s = np.minimum(self.samples(x), path.total_length)
        frames = path.frames_at(s)
        return frames[:, :3, 3], frames[-1]

    def task_residual(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        points, tip = self.geometry(x)
        r = [10.0 * (tip[:3, 3] - self.goal)]
        if self.approach is not None:
            r.append(0.3 * (tip[:3, 2] - self.approach))
        return np.concatenate(r), points

    def hinge(self, c: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.maximum(self.radius + self.options.margin - c, 0.0)


def _clearance(fn: ClearanceFunction, points: NDArray[np.float64]) -> NDArray[np.float64]:
    c = np.asarray(fn(points), dtype=float)
    if c.shape != (points.shape[0],):
        raise InvalidInput(
            "clearance",
            f"expected {points.shape[0]} distances for {points.shape[0]} points, "
            f"got shape {c.shape}",
        )
    return c


def _cost(problem: _Problem, x: NDArray[np.float64]) -> float:
    r, points = problem.task_residual(x)
    h = problem.hinge(_clearance(problem.clearance, points))
    return float(r @ r + 30.0 * h @ h)


def _refine(problem: _Problem, x0: NDArray[np.float64]) -> NDArray[np.float64]:
    lo, hi = problem.lower(), problem.upper()
    x = np.clip(x0, lo, hi)
    mu = 1e-3
    fd = 1e-6
    hp = 1e-4
    w_c = np.sqrt(30.0)
    cost = _cost(problem, x)
    for _ in range(problem.options.iterations):
        r, points = problem.task_residual(x)
        c = _clearance(problem.clearance, points)
        h = problem.hinge(c)
        active = h > 0.0
        n = problem.n_vars
        Jr = np.empty((r.size, n))
        Jp = np.empty((points.size, n))
        for j in range(n):
            if hi[j] - lo[j] < 1e-12:
                Jr[:, j] = 0.0
                Jp[:, j] = 0.0
                continue
            xp = x.copy()
            step = fd if x[j] + fd <= hi[j] else -fd
            xp[j] += step
            rp, pp = problem.task_residual(xp)
            Jr[:, j] = (rp - r) / step
            Jp[:, j] = (pp - points).ravel() / step
        rows = [Jr]
        res = [r]
        if np.any(active):
            grad = np.empty((points.shape[0], 3))
            for a in range(3):
                shifted = points.copy()
                shifted[:, a] += hp
                grad[:, a] = (_clearance(problem.clearance, shifted) - c) / hp
            Jp3 = Jp.reshape(points.shape[0], 3, n)
            Jh = -w_c * np.einsum("ka,kan->kn", grad[active], Jp3[active])
            rows.append(Jh)
            res.append(w_c * h[active])
        J = np.vstack(rows)
        e = np.concatenate(res)
        H = J.T @ J
        g = J.T @ e
        improved = False
        for _ in range(6):
            dx = -np.linalg.solve(H + mu * (np.diag(np.diag(H)) + 1e-9 * np.eye(n)), g)
            x_new = np.clip(x + dx, lo, hi)
            new_cost = _cost(problem, x_new)
            if new_cost < cost:
                improved = cost - new_cost > 1e-12
                x, cost = x_new, new_cost
                mu = max(mu * 0.3, 1e-9)
                break
            mu *= 10.0
        if not improved:
            break
    return x


def _goal_errors(problem: _Problem, x: NDArray[np.float64]) -> tuple[float, float]:
    _, tip = problem.geometry(x)
    tip_error = float(np.linalg.norm(tip[:3, 3] - problem.goal))
    if problem.approach is None:
        return tip_error, 0.0
    cos = float(np.clip(tip[:3, 2] @ problem.approach, -1.0, 1.0))
    return tip_error, float(np.arccos(cos))


def plan_insertion(
    robot: Robot,
    clearance: ClearanceFunction,
    goal: ArrayLike,
    *,
    approach: ArrayLike | None = None,
    max_stage: float = 0.0,
    options: PlannerOptions | None = None,
) -> InsertionPlan:
    """Plan a collision-free insertion of ``robot`` to ``goal`` and grow along it.

    Args:
        robot: The robot (the tube radius is its module radius).
        clearance: Signed distance to obstacles of points (M, 3) in the base frame (m).
        goal: Tip goal (3,) in the base frame (m).
        approach: Optional tip axis at the goal (3,), normalized here.
        max_stage: Largest base-stage insertion along +z (m); 0 for an arm without a stage.
        options: Planner settings.

    Raises:
        ValueError: bad goal, approach, stage or a clearance function returning the wrong shape.
    """
    t0 = time.perf_counter()
    options = PlannerOptions() if options is None else options
    g = np.asarray(goal, dtype=float)
    if g.shape != (3,) or not np.all(np.isfinite(g)):
        raise InvalidInput("goal", f"expected a finite 3-vector (m), got shape {g.shape}")
    a: NDArray[np.float64] | None = None
    if approach is not None:
        a = np.asarray(approach, dtype=float)
        if a.shape != (3,) or not np.all(np.isfinite(a)) or np.linalg.norm(a) < 1e-9:
            raise InvalidInput("approach", "expected a finite non-zero 3-vector")
        a = a / np.linalg.norm(a)
    if not np.isfinite(max_stage) or max_stage < 0.0:
        raise InvalidInput("max_stage", f"must be >= 0 m, got {max_stage}")
    problem = _Problem(
        robot=robot,
        clearance=clearance,
        goal=g,
        approach=a,
        max_stage=float(max_stage),
        options=options,
        radius=float(robot.radii.max()),
    )
    rng = np.random.default_rng(options.seed)
    lo, hi = problem.lower(), problem.upper()
    starts = [0.5 * (lo + hi)] + [rng.uniform(lo, hi) for _ in range(options.starts - 1)]
    scored = sorted(starts, key=lambda x: _cost(problem, x))
    best: tuple[tuple[int, float], InsertionPlan] | None = None
    tried = 0
    for x0 in scored[: options.refine]:
        tried += 1
        x = _refine(problem, x0)
        plan = _assemble(problem, x, tried, t0)
        rank = (
            {"ok": 0, "collision": 1, "unreachable": 2}[plan.status],
            -plan.min_clearance + plan.tip_error,
        )
        if best is None or rank < best[0]:
            best = (rank, plan)
        if plan.status == "ok" or time.perf_counter() - t0 > options.time_budget:
            break
    assert best is not None
    plan = best[1]
    return _replace_time(plan, tried, time.perf_counter() - t0)


def _assemble(problem: _Problem, x: NDArray[np.float64], tried: int, t0: float) -> InsertionPlan:
    options = problem.options
    points, _ = problem.geometry(x)
    path_clear = _clearance(problem.clearance, points) - problem.radius
    tip_error, approach_error = _goal_errors(problem, x)
    path = problem.path(x)
    stage = float(x[0]) if x[0] > 1e-9 else 0.0
    growth = grow_to_shape(
        problem.robot,
        path,
        method=options.growth_method,
        steps=options.growth_steps,
        base_stage=stage if stage > 0.0 else None,
    )
    growth_clear = np.array(
        [(_clearance(problem.clearance, b[1:]) - problem.radius).min() for b in growth.backbones]
    )
    reached = tip_error <= options.goal_tolerance and (
        problem.approach is None or approach_error <= options.approach_tolerance
    )
    if not reached:
        status: PlanStatus = "unreachable"
    elif path_clear.min() < 0.0 or growth_clear.min() < 0.0:
        status = "collision"
    else:
        status = "ok"
    return InsertionPlan(
        status=status,
        path=path,
        stage=stage,
        tendons=np.clip(x[1:], problem.lower()[1:], problem.upper()[1:]).reshape(-1, 3),
        tip_error=tip_error,
        approach_error=approach_error,
        path_points=points,
        path_clearance=path_clear,
        growth=growth,
        growth_clearance=growth_clear,
        candidates=tried,
        solve_time=time.perf_counter() - t0,
    )


def _replace_time(plan: InsertionPlan, tried: int, elapsed: float) -> InsertionPlan:
    return dataclasses.replace(plan, candidates=tried, solve_time=elapsed)
