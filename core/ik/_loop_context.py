"""One compiled single-start IK loop, ready to run: its own input buffers in one flat array,
with everything that does not change between solves (the fresh loop state's tail, the step
and loop parameters of the options) set once, so a start costs a few slice fills and one
kernel call."""

from __future__ import annotations

import itertools
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledFunction
from core.ik._compiled_loop import LOOP_CAPACITY, STATUS_CONVERGED, STATUS_FAILED, initial_state
from core.ik.types import IKStatus


@dataclass(slots=True)
class SolveRun:
    """One start's (or a whole solve's) best point: tendons q (3N,) (m), errors (m, rad),
    pose [p (3), vec(R) (9) column-major], iterations and status."""

    q: NDArray[np.float64]
    position_error: float
    orientation_error: float
    pose: NDArray[np.float64]  # [p (3), vec(R) (9) column-major]
    iterations: int
    status: IKStatus
    output: NDArray[np.float64] | None = None
    """The whole compiled solve's output that q and pose are views of, when the run is one
    (:mod:`core.ik._compiled_solve`); its last 16 numbers are T_base_tip, row-major."""


ZERO_ONE = np.array([0.0, 1.0])
ZERO_ONE.setflags(write=False)
"""[0, 1]: appended to a pose (12,) for :data:`POSE_TO_TRANSFORM`."""


def _pose_to_transform_index() -> NDArray[np.intp]:
    """Indices (4, 4) into [p (3), vec(R) (9) column-major, 0, 1] that make T_base_tip."""
    index = np.empty((4, 4), dtype=np.intp)
    for i in range(3):
        for j in range(3):
            index[i, j] = 3 + 3 * j + i
        index[i, 3] = i
    index[3, :3] = 12
    index[3, 3] = 13
    return index


POSE_TO_TRANSFORM = _pose_to_transform_index()
"""T_base_tip (4, 4) = ``np.concatenate((pose, [0, 1])).take(POSE_TO_TRANSFORM)``."""


STATUS_NAMES: dict[float, IKStatus] = {
    STATUS_CONVERGED: "converged",
    STATUS_FAILED: "failed",
    0.0: "unreachable",
}
"""The loop state's status codes by name."""


def run_of_state(
    final: NDArray[np.float64],
    n: int,
    size: int,
    output: NDArray[np.float64] | None = None,
) -> SolveRun:
    """The :class:`SolveRun` of a final loop state of ``n`` tendons and length ``size`` at the
    start of ``final`` (its q and pose are views of ``final``)."""
    return SolveRun(
        final[n : 2 * n],
        final.item(2 * n),
        final.item(2 * n + 1),
        final[2 * n + 2 : 2 * n + 14],
        int(final.item(size - 1)),
        STATUS_NAMES[final.item(size - 2)],
        output,
    )


class FlatInputs:
    """A compiled kernel's evaluation buffer bound to one flat input array (inputs in order,
    ``offsets[i]:offsets[i + 1]`` is input i) and one output array (its first output);
    ``evaluate()`` runs the kernel on them in place."""

    def __init__(self, kernel: CompiledFunction) -> None:
        f = kernel.function
        sizes = [f.nnz_in(i) for i in range(f.n_in())]
        self.sizes: list[int] = sizes
        self.offsets: list[int] = np.concatenate(([0], np.cumsum(sizes))).tolist()
        self.flat = np.zeros(self.offsets[-1])
        self.out = np.zeros(f.nnz_out(0))
        self._buffer, self.evaluate = f.buffer()
        for i, (start, stop) in enumerate(itertools.pairwise(self.offsets)):
            self._buffer.set_arg(i, memoryview(self.flat[start:stop]))  # pyright: ignore[reportCallIssue, reportArgumentType]
        self._buffer.set_res(0, memoryview(self.out))  # pyright: ignore[reportCallIssue, reportArgumentType]


class LoopContext:
    """The compiled loop ``kernel`` of one (robot, target kind, method, options).

    Input layout of ``kernel``: (state, [previous for Costs 1-3], p_des, R_des column-major,
    step params, loop params), as :func:`core.ik._compiled_loop.loop_function` builds it.
    """

    def __init__(
        self,
        kernel: CompiledFunction,
        *,
        n_tendons: int,
        with_previous: bool,
        step_params: NDArray[np.float64],
        loop_params: NDArray[np.float64],
        max_iterations: int,
    ) -> None:
        self._inputs = inputs = FlatInputs(kernel)
        self.flat, self.out, self._evaluate = inputs.flat, inputs.out, inputs.evaluate
        offsets = inputs.offsets
        n = n_tendons
        size = inputs.sizes[0]
        self._fresh_tail = initial_state(np.zeros(n))[2 * n :]
        self.flat[:size] = initial_state(np.zeros(n))
        self.flat[offsets[-3] : offsets[-2]] = step_params
        self.flat[offsets[-2] : offsets[-1]] = loop_params
        self._n = n
        self._q_pair = self.flat[: 2 * n].reshape(2, n)
        self._size = size
        self._previous_at = size if with_previous else -1
        self._target_at = size + n if with_previous else size
        self._calls = -(-max_iterations // LOOP_CAPACITY)
        self._done_at = size - 3
        self._tail_dirty = False
        self._lock = threading.Lock()

    def run(
        self,
        q0: NDArray[np.float64],
        previous: NDArray[np.float64],
        position: NDArray[np.float64],
        rotation: Any,
    ) -> SolveRun:
        """One start at ``q0`` (3N,) (m) towards ``position`` (3,) (m) and the frame
        ``rotation`` (9 numbers, column-major); ``previous`` (3N,) for Costs 1-3.

        Returns the start's result; its q and pose are views of a private copy of the final
        loop state.
        """
        flat, out = self.flat, self.out
        t = self._target_at
        with self._lock:
            self._q_pair[...] = q0  # q and best_q
            if self._tail_dirty:
                flat[2 * self._n : self._size] = self._fresh_tail
                self._tail_dirty = False
            if self._previous_at >= 0:
                flat[self._previous_at : t] = previous
            flat[t : t + 3] = position
            flat[t + 3 : t + 12] = rotation
            self._evaluate()
            calls = self._calls
            while calls > 1 and out.item(self._done_at) == 0.0:
                self._tail_dirty = True
                flat[: self._size] = out
                self._evaluate()
                calls -= 1
            final = out.copy()
        return run_of_state(final, self._n, self._size)
