"""Fast numeric evaluation of casadi functions: JIT-compiled C behind zero-copy buffers.

Calling a casadi Function from Python with numpy arrays costs ~50 µs of conversions; through
``Function.buffer()`` on a JIT-compiled function a call costs a few µs. Compilation uses the
system C compiler once per function and process; without one we fall back to casadi's
virtual machine (same results, slower).
"""

from __future__ import annotations

import shutil
import threading

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray


class CompiledFunction:
    """A casadi Function with one dense vector output, callable with numpy arrays.

    Calls are serialized by a lock because the input/output buffers are shared.
    """

    def __init__(self, function: ca.Function, *, jit: bool = True) -> None:
        if function.n_out() != 1:
            raise ValueError("CompiledFunction: expected exactly one output")
        if jit and shutil.which("gcc") is not None:
            function = ca.Function(
                function.name() + "_jit",
                function.sx_in(),
                function.call(function.sx_in()),
                {
                    "jit": True,
                    "compiler": "shell",
                    "jit_options": {"flags": ["-O2"], "verbose": False, "compiler": "gcc"},
                },
            )
        self.function = function
        self._inputs = [np.zeros(function.nnz_in(i)) for i in range(function.n_in())]
        self._output = np.zeros(function.nnz_out(0))
        self._buffer, self._evaluate = function.buffer()
        for i, arr in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(arr))
        self._buffer.set_res(0, memoryview(self._output))
        self._lock = threading.Lock()

    def __call__(self, *args: ArrayLike) -> NDArray[np.float64]:
        """Evaluate; matrices are passed in column-major (casadi) order. Returns a copy."""
        with self._lock:
            for buf, arg in zip(self._inputs, args, strict=True):
                a = np.asarray(arg, dtype=float)
                buf[:] = a.ravel(order="F") if a.ndim > 1 else a
            self._evaluate()
            return self._output.copy()
