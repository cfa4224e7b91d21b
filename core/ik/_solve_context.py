"""One compiled whole IK solve (:mod:`core.ik._compiled_solve`), ready to run: its input
buffers in one flat array with everything that does not change between solves (the step
and loop parameters of the options, the restart count, the seed table) set once, so a
solve costs four slice fills and one kernel call. A context is shared by the threads that
solve with its (robot, kind, method, options); a lock serializes their calls."""

from __future__ import annotations

import itertools
import threading
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledFunction
from core.ik._compiled_loop import STATUS_CONVERGED, STATUS_FAILED, state_size
from core.ik.types import IKStatus

STATUS_NAMES: dict[float, IKStatus] = {
    STATUS_CONVERGED: "converged",
    STATUS_FAILED: "failed",
    0.0: "unreachable",
}
"""The loop state's status codes by name."""


@dataclass(slots=True)
class SolveRun:
    """A whole solve's chosen start: tendons q (3N,) (m), errors (m, rad), pose [p (3),
    vec(R) (9) column-major], that start's iterations and status; q and pose are views of
    ``output``, the solve's private output, whose last 16 numbers are T_base_tip
    (row-major)."""

    q: NDArray[np.float64]
    position_error: float
    orientation_error: float
    pose: NDArray[np.float64]
    iterations: int
    status: IKStatus
    output: NDArray[np.float64]


class _FlatInputs:
    """A compiled kernel's evaluation buffer bound to one flat input array (inputs in order)
    and one output array (its first output); ``evaluate()`` runs the kernel on them in
    place. ``kernel.function`` changes once when a background build ends (the virtual
    machine's Function, then the compiled one): :meth:`follow` binds the new one."""

    def __init__(self, kernel: CompiledFunction) -> None:
        self._kernel = kernel
        f = kernel.function
        sizes = [f.nnz_in(i) for i in range(f.n_in())]
        self._offsets: list[int] = np.concatenate(([0], np.cumsum(sizes))).tolist()
        self.flat = np.zeros(self._offsets[-1])
        self.out = np.zeros(f.nnz_out(0))
        self._bind(f)

    def _bind(self, function: ca.Function) -> None:
        self.function = function
        self._buffer, self.evaluate = function.buffer()
        for i, (start, stop) in enumerate(itertools.pairwise(self._offsets)):
            self._buffer.set_arg(i, memoryview(self.flat[start:stop]))  # pyright: ignore[reportCallIssue, reportArgumentType]
        self._buffer.set_res(0, memoryview(self.out))  # pyright: ignore[reportCallIssue, reportArgumentType]

    def follow(self) -> bool:
        """Bind the kernel's current function if it changed; whether it did."""
        function = self._kernel.function
        if function is self.function:
            return False
        self._bind(function)
        return True


class SolveContext:
    """The compiled solve ``kernel`` of one (robot, target kind, method, options).

    Input layout of ``kernel``: (q0, [previous for Costs 1-3], p_des, R_des column-major,
    *constant inputs), as :mod:`core.ik._compiled_solve` builds it; ``constants`` are the
    constant inputs, flat and in order.
    """

    def __init__(
        self,
        kernel: CompiledFunction,
        *,
        n_tendons: int,
        with_previous: bool,
        constants: NDArray[np.float64],
    ) -> None:
        self._inputs = inputs = _FlatInputs(kernel)
        self.flat, self.out, self._evaluate = inputs.flat, inputs.out, inputs.evaluate
        n = n_tendons
        t = 2 * n if with_previous else n
        self.flat[t + 12 :] = constants
        # Views of the per-solve inputs, made once (a slice costs a fraction of a microsecond).
        self._q0 = self.flat[:n]
        self._previous = self.flat[n:t] if with_previous else None
        self._position = self.flat[t : t + 3]
        self._rotation = self.flat[t + 3 : t + 12]
        self._n = n
        self._size = state_size(n)
        self._lock = threading.Lock()

    def run(
        self,
        q0: NDArray[np.float64],
        previous: NDArray[np.float64],
        position: NDArray[np.float64],
        rotation: Any,
    ) -> tuple[SolveRun, int]:
        """The whole solve from ``q0`` (3N,) (m) towards ``position`` (3,) (m) and the frame
        ``rotation`` (9 numbers, column-major); ``previous`` (3N,) for Costs 1-3.

        Returns (the chosen start's result, iterations over all starts).
        """
        with self._lock:
            if self._inputs.follow():
                self._evaluate = self._inputs.evaluate
            self._q0[...] = q0
            if self._previous is not None:
                self._previous[...] = previous
            self._position[...] = position
            self._rotation[...] = rotation
            self._evaluate()
            final = self.out.copy()
        n, s = self._n, self._size
        run = SolveRun(
            final[n : 2 * n],
            final.item(2 * n),
            final.item(2 * n + 1),
            final[2 * n + 2 : 2 * n + 14],
            int(final.item(s - 1)),
            STATUS_NAMES[final.item(s - 2)],
            final,
        )
        return run, int(final.item(s))
