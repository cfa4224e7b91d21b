"""One compiled whole IK solve (:mod:`core.ik._compiled_solve`), ready to run: its input
buffers in one flat array with everything that does not change between solves (the step
and loop parameters of the options, the restart count, the seed table) set once, so a
solve costs four slice fills and one kernel call."""

from __future__ import annotations

import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core._compiled import CompiledFunction
from core.ik._compiled_loop import state_size
from core.ik._loop_context import FlatInputs, SolveRun, run_of_state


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
        self._inputs = inputs = FlatInputs(kernel)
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

        Returns (the chosen start's result, iterations over all starts); the result's q and
        pose are views of its ``output``, a private copy of the kernel's output.
        """
        with self._lock:
            self._q0[...] = q0
            if self._previous is not None:
                self._previous[...] = previous
            self._position[...] = position
            self._rotation[...] = rotation
            self._evaluate()
            final = self.out.copy()
        s = self._size
        return run_of_state(final, self._n, s, final), int(final.item(s))
