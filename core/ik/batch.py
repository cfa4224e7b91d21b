"""Many independent IK problems at once, on mapped compiled kernels.

Every problem's whole solve (the single-target solve of :mod:`core.ik._compiled_solve`: its
first start, then the restarts while none has converged) runs in one mapped kernel call per
chunk of problems, so the batch returns what :func:`core.ik.solve.solve_ik` would, bit for
bit, only faster. Without finishing (workspace sampling), problems instead iterate in
lockstep through a mapped SQP step for a short phase and whatever has not converged is
reported unreachable.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.ik._compiled_loop import state_size
from core.ik._solve_context import STATUS_NAMES
from core.ik._solvers import (
    compiled_solve_batch,
    compiled_sqp_step_batch,
    solve_constants,
    target_rotation,
)
from core.ik.first_guess import first_guess_table
from core.ik.types import IKMethod, IKOptions, IKStatus, check_method
from core.robot import Robot
from core.rotations import frames_with_z
from core.targets import Target, TargetKind

MAX_BATCH = 100_000
_LOCKSTEP_ITERATIONS = 40


@dataclass(frozen=True, eq=False)
class BatchSolution:
    """IK results for B targets.

    Attributes:
        tendons: (B, N, 3) (m). tip_transforms: (B, 4, 4) achieved T_base_tip.
        position_errors: (B,) (m). orientation_errors: (B,) (rad).
        statuses: (B,) "converged" | "unreachable" | "failed".
        iterations: (B,) solver iterations.
        solve_time: Wall time of the whole batch (s).
        method: The IK method.
    """

    tendons: NDArray[np.float64]
    tip_transforms: NDArray[np.float64]
    position_errors: NDArray[np.float64]
    orientation_errors: NDArray[np.float64]
    statuses: tuple[IKStatus, ...]
    iterations: NDArray[np.int64]
    solve_time: float
    method: IKMethod


@dataclass(frozen=True, eq=False)
class TargetBatch:
    """B targets of one kind as arrays (base frame, m) — cheaper than B :class:`Target`.

    Attributes:
        positions: (B, 3). axes: (B, 3) unit tip axes or None. rotations: (B, 3, 3) or None.
    """

    positions: NDArray[np.float64]
    axes: NDArray[np.float64] | None = None
    rotations: NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        P = np.asarray(self.positions, dtype=float)
        if P.ndim != 2 or P.shape[1] != 3 or P.shape[0] == 0:
            raise InvalidInput("targets.positions", f"expected shape (B, 3), got {P.shape}")
        if P.shape[0] > MAX_BATCH:
            raise InvalidInput("targets", f"at most {MAX_BATCH} per batch, got {P.shape[0]}")
        if not np.all(np.isfinite(P)):
            raise InvalidInput("targets.positions", "values must be finite (got NaN or inf)")
        object.__setattr__(self, "positions", P)
        if self.rotations is not None:
            R = np.asarray(self.rotations, dtype=float)
            if R.shape != (P.shape[0], 3, 3) or not np.all(np.isfinite(R)):
                raise InvalidInput(
                    "targets.rotations",
                    f"expected finite shape ({P.shape[0]}, 3, 3), got {R.shape}",
                )
            err = np.abs(R.transpose(0, 2, 1) @ R - np.eye(3)).max(axis=(1, 2))
            if np.any(err > 1e-6) or np.any(np.linalg.det(R) < 0):
                i = int(np.argmax((err > 1e-6) | (np.linalg.det(R) < 0)))
                raise InvalidInput(f"targets.rotations[{i}]", "must be a proper rotation matrix")
            object.__setattr__(self, "rotations", R)
            object.__setattr__(self, "axes", R[:, :, 2].copy())
        elif self.axes is not None:
            A = np.asarray(self.axes, dtype=float)
            if A.shape != P.shape or not np.all(np.isfinite(A)):
                raise InvalidInput(
                    "targets.axes", f"expected finite shape {P.shape}, got {A.shape}"
                )
            norms = np.linalg.norm(A, axis=1)
            if np.any(norms < 1e-9):
                raise InvalidInput(f"targets.axes[{int(np.argmin(norms))}]", "must be non-zero")
            object.__setattr__(self, "axes", A / norms[:, None])

    @property
    def kind(self) -> TargetKind:
        """Which task components these targets constrain."""
        if self.rotations is not None:
            return "pose"
        return "position_axis" if self.axes is not None else "position"

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def target(self, i: int) -> Target:
        """The i-th target as a :class:`Target`."""
        return Target(
            position=self.positions[i],
            axis=None if self.axes is None else self.axes[i],
            rotation=None if self.rotations is None else self.rotations[i],
        )

    def rotations_colmajor(self) -> NDArray[np.float64]:
        """(B, 9) column-major rotations whose z column is the target axis (identity if none)."""
        B = len(self)
        if self.rotations is not None:
            return self.rotations.transpose(0, 2, 1).reshape(B, 9)
        R: NDArray[np.float64] = np.tile(np.eye(3), (B, 1, 1))
        if self.axes is not None:
            R = frames_with_z(self.axes)
        return R.transpose(0, 2, 1).reshape(B, 9)

    @classmethod
    def from_targets(cls, targets: Sequence[Target]) -> TargetBatch:
        """Pack :class:`Target` objects (all of one kind)."""
        targets = list(targets)
        if not targets:
            raise InvalidInput("targets", "at least one target is required")
        kinds = {t.kind for t in targets}
        if len(kinds) != 1:
            raise InvalidInput("targets", f"all targets must be of one kind, got {sorted(kinds)}")
        kind = kinds.pop()
        return cls(
            positions=np.stack([t.position for t in targets]),
            axes=np.stack([t.axis for t in targets]) if kind == "position_axis" else None,  # type: ignore[misc]
            rotations=np.stack([t.rotation for t in targets]) if kind == "pose" else None,  # type: ignore[misc]
        )


def _initial_rows(robot: Robot, initial: ArrayLike | None, count: int) -> NDArray[np.float64]:
    n = robot.n_tendons
    if initial is None:
        return np.zeros((count, n))
    arr = np.asarray(initial, dtype=float)
    if arr.shape in ((robot.n_modules, 3), (n,)):
        return np.tile(robot.check_tendons(arr, name="initial").reshape(-1), (count, 1))
    if arr.shape in ((count, robot.n_modules, 3), (count, n)):
        rows = arr.reshape(count, n)
        upper = robot.tendon_upper.reshape(-1)
        bad = ~np.isfinite(rows) | (rows < -1e-9) | (rows > upper + 1e-9)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise InvalidInput(
                f"initial[{i}]",
                f"tendon {j} = {rows[i, j]!r} m is not finite or outside [0, {upper[j]:.6g}] m",
            )
        return np.clip(rows, 0.0, upper)
    raise InvalidInput(
        "initial",
        f"expected shape ({robot.n_modules}, 3) or ({count}, {robot.n_modules}, 3), "
        f"got {arr.shape}",
    )


def _single_rotations(targets: TargetBatch) -> NDArray[np.float64]:
    """(B, 9) column-major target frames exactly as the single-target solver builds them.

    The iteration is sensitive to the last bit of the target frame (redundant arm, active
    bounds): each axis is normalized again as :class:`Target` does (the same dot product,
    :func:`numpy.vecdot`) and framed by :func:`frames_with_z`, row for row what
    :func:`core.ik._solvers.target_rotation` gives.
    """
    B = len(targets)
    if targets.kind == "position":
        return targets.rotations_colmajor()
    if targets.kind == "pose":
        return np.stack([target_rotation(targets.target(i)).ravel(order="F") for i in range(B)])
    assert targets.axes is not None
    A = np.ascontiguousarray(targets.axes)
    R = frames_with_z(A / np.sqrt(np.vecdot(A, A))[:, None])
    return R.transpose(0, 2, 1).reshape(B, 9)


def _solve_whole(
    robot: Robot,
    kind: TargetKind,
    method: IKMethod,
    P: NDArray[np.float64],
    R: NDArray[np.float64],
    Q0: NDArray[np.float64],
    options: IKOptions,
    *,
    first: NDArray[np.float64] | None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Every problem's whole solve (start ``first`` row, else ``Q0`` row; previous = ``Q0``
    row), one mapped call per chunk of problems.

    Returns (the chosen starts' final loop states (B, S) with the total iterations in place
    of the last start's, T_base_tip (B, 4, 4)).
    """
    fn = compiled_solve_batch(robot, kind, method)
    B, n = len(P), robot.n_tendons
    pad = -B % fn.chunk
    active = np.concatenate([np.ones(B), np.zeros(pad)])[:, None]
    per_problem = [Q0 if first is None else first, P, R]
    if method not in ("dls", "dls_fixed"):
        per_problem.insert(1, Q0)
    per_problem = [np.concatenate([x, np.zeros((pad, x.shape[1]))]) for x in per_problem]
    out = fn(active, *per_problem, *solve_constants(robot, method, options))[:B]
    size = state_size(n)
    states = out[:, :size].copy()
    states[:, -1] = out[:, size]
    return states, out[:, size + 1 : size + 17].reshape(B, 4, 4)


def solve_ik_batch(
    robot: Robot,
    targets: Sequence[Target] | TargetBatch,
    *,
    method: IKMethod = "cost3",
    initial: ArrayLike | None = None,
    options: IKOptions | None = None,
    finish_unconverged: bool = True,
) -> BatchSolution:
    """Solve B independent targets (all of one kind).

    Args:
        robot: The robot.
        targets: The targets (at most 100,000), as :class:`Target` objects or a
            :class:`TargetBatch`.
        method: IK method.
        initial: Start (and Cost 3 "previous") tendons: one (N, 3) for all, or (B, N, 3).
            Default a straight arm.
        options: Solver settings.
        finish_unconverged: Solve every problem as :func:`solve_ik` would (whole loops,
            backtracking, restarts; each start of all problems batched). False (Costs 1-3
            only): a short lockstep phase of SQP steps, and whatever has not converged is
            reported "unreachable" with its last errors (cheap; for callers that only keep
            what converges, e.g. workspace sampling).

    Raises:
        ValueError: bad targets, method or initial tendons.
    """
    check_method(method)
    if not isinstance(targets, TargetBatch):
        targets = list(targets)
        if len(targets) > MAX_BATCH:
            raise InvalidInput("targets", f"at most {MAX_BATCH} per batch, got {len(targets)}")
        targets = TargetBatch.from_targets(targets)
    options = options or IKOptions()
    t0 = time.perf_counter()
    B, n = len(targets), robot.n_tendons
    Q0 = _initial_rows(robot, initial, B)
    if finish_unconverged or method in ("dls", "dls_fixed"):
        # Exactly what solve_ik returns for each problem, every start batched.
        first = None
        if options.first_guess == "table":
            first = first_guess_table(robot).nearest(targets.kind, targets.positions, targets.axes)
        states, transforms = _solve_whole(
            robot,
            targets.kind,
            method,
            targets.positions,
            _single_rotations(targets),
            Q0,
            options,
            first=first,
        )
        return BatchSolution(
            tendons=states[:, n : 2 * n].reshape(B, robot.n_modules, 3),
            tip_transforms=transforms,
            position_errors=states[:, 2 * n].copy(),
            orientation_errors=states[:, 2 * n + 1].copy(),
            statuses=tuple(STATUS_NAMES[float(c)] for c in states[:, -2]),
            iterations=states[:, -1].astype(np.int64),
            solve_time=time.perf_counter() - t0,
            method=method,
        )
    # Lockstep SQP steps; whatever has not converged after them is reported unreachable.
    Q = Q0.copy()
    poses = np.zeros((B, 12))
    pos_err = np.full(B, np.inf)
    ori_err = np.full(B, np.inf)
    iterations = np.zeros(B, dtype=np.int64)
    done = np.zeros(B, dtype=bool)
    step = compiled_sqp_step_batch(robot, targets.kind, method)  # type: ignore[arg-type]
    P = targets.positions
    R = targets.rotations_colmajor()
    params = np.array([options.trust_radius, options.position_weight, options.orientation_weight])
    active = np.arange(B)
    for _ in range(min(_LOCKSTEP_ITERATIONS, options.max_iterations)):
        if active.size == 0:
            break
        out = step(Q[active], Q0[active], P[active], R[active], params)
        pe, oe = out[:, n], out[:, n + 1]
        iterations[active] += 1
        conv = np.hypot(pe * 1e3, np.degrees(oe)) < options.tolerance
        hit = active[conv]
        done[hit] = True
        pos_err[hit], ori_err[hit] = pe[conv], oe[conv]
        poses[hit] = out[conv, n + 2 : n + 14]
        rest = active[~conv]
        Q[rest] = out[~conv, :n]
        pos_err[rest], ori_err[rest] = pe[~conv], oe[~conv]
        poses[rest] = out[~conv, n + 2 : n + 14]
        active = rest
    statuses: list[IKStatus] = ["converged" if d else "unreachable" for d in done]
    return BatchSolution(
        tendons=Q.reshape(B, robot.n_modules, 3),
        tip_transforms=_transforms(poses),
        position_errors=pos_err,
        orientation_errors=ori_err,
        statuses=tuple(statuses),
        iterations=iterations,
        solve_time=time.perf_counter() - t0,
        method=method,
    )


def _transforms(poses: NDArray[np.float64]) -> NDArray[np.float64]:
    """(B, 4, 4) tip transforms from packed poses (B, 12): p, vec(R) column-major."""
    B = poses.shape[0]
    T = np.tile(np.eye(4), (B, 1, 1))
    T[:, :3, 3] = poses[:, :3]
    T[:, :3, :3] = poses[:, 3:].reshape(B, 3, 3).transpose(0, 2, 1)
    return T
