"""Fast numeric evaluation of casadi functions: compiled C behind zero-copy buffers.

Calling a casadi Function from Python with numpy arrays costs ~50 µs of conversions; through
``Function.buffer()`` on a compiled function a call costs a few µs. A batched variant maps
the function over ``chunk`` columns so one call evaluates many problems. Kernels are compiled
with the system C compiler once per machine and stored in the persistent kernel cache
(:mod:`core.kernel_cache`); without a compiler we fall back to casadi's virtual machine
(same results, slower). A kernel the cache does not have yet runs on the virtual machine while
it is compiled in the background, then switches to the compiled code between two calls
(:meth:`CompiledFunction.cached`, :meth:`CompiledBatchFunction.cached`).
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidInput
from core.kernel_cache import load_kernel


def _jit(function: ca.Function) -> ca.Function:
    """``function`` compiled, keyed by its serialized form (the graph is already built)."""
    digest = hashlib.sha256(function.serialize().encode()).hexdigest()
    return load_kernel(_identifier(function.name()), {"serialized": digest}, lambda: function)


def _identifier(name: str) -> str:
    cleaned = "".join(c if c.isalnum() or c == "_" else "_" for c in name)
    return cleaned if cleaned[:1].isalpha() else "k_" + cleaned


def _mapped(function: ca.Function, chunk: int, shared: Sequence[int] = ()) -> ca.Function:
    """``function`` with vector inputs/output, mapped serially over ``chunk`` columns; the
    ``shared`` inputs are given once for all columns."""
    vec_in = [ca.MX.sym(f"x{i}", function.nnz_in(i)) for i in range(function.n_in())]
    args = [ca.reshape(x, function.size_in(i)) for i, x in enumerate(vec_in)]
    vec_fn = ca.Function(function.name() + "_vec", vec_in, [ca.vec(function(*args))])
    if not shared:
        return vec_fn.map(chunk, "serial")
    return vec_fn.map(f"map{chunk}_{vec_fn.name()}", "serial", chunk, list(shared), [])


class CompiledFunction:
    """A casadi Function with one dense vector output, callable with numpy arrays.

    Calls are serialized by a lock because the input/output buffers are shared.
    """

    def __init__(self, function: ca.Function, *, jit: bool = True) -> None:
        if function.n_out() != 1:
            raise InvalidInput("CompiledFunction", "expected exactly one output")
        self._lock = threading.Lock()
        self.function = _jit(function) if jit else function
        self._setup()

    @classmethod
    def cached(
        cls, name: str, spec: Mapping[str, Any], build: Callable[[], ca.Function]
    ) -> CompiledFunction:
        """The kernel ``name`` with structure parameters ``spec`` from the kernel cache.

        ``build`` (returning the casadi Function) is only called when the kernel is not cached.
        """
        self = cls.__new__(cls)
        self._lock = threading.Lock()
        with self._lock:  # a background build that ends at once waits for the setup
            self.function = load_kernel(name, spec, build, when_built=self._use)
            if self.function.n_out() != 1:
                raise InvalidInput("CompiledFunction", "expected exactly one output")
            self._setup()
        return self

    def _setup(self) -> None:
        f = self.function
        self._inputs = [np.zeros(f.nnz_in(i)) for i in range(f.n_in())]
        self._output = np.zeros(f.nnz_out(0))
        self._bind()

    def _bind(self) -> None:
        self._buffer, self._evaluate = self.function.buffer()
        for i, arr in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(arr))  # pyright: ignore[reportCallIssue, reportArgumentType]
        self._buffer.set_res(0, memoryview(self._output))  # pyright: ignore[reportCallIssue, reportArgumentType]

    def _use(self, compiled: ca.Function) -> None:
        """Switch to ``compiled``, the same function built by the background compiler."""
        with self._lock:
            self.function = compiled
            self._bind()

    @property
    def inputs(self) -> list[NDArray[np.float64]]:
        """The flat input buffers (column-major), for callers that fill them in place.

        Fill them, :meth:`evaluate` and read :attr:`output` while holding :attr:`lock`.
        """
        return self._inputs

    @property
    def output(self) -> NDArray[np.float64]:
        """The output buffer :meth:`evaluate` writes (overwritten by the next call)."""
        return self._output

    @property
    def lock(self) -> threading.Lock:
        """Serializes users of the shared buffers."""
        return self._lock

    def evaluate(self) -> None:
        """Run the kernel on the current input buffers (hold :attr:`lock`)."""
        self._evaluate()

    def __call__(self, *args: ArrayLike) -> NDArray[np.float64]:
        """Evaluate; matrices are passed in column-major (casadi) order. Returns a copy."""
        with self._lock:
            for buf, arg in zip(self._inputs, args, strict=True):
                if isinstance(arg, np.ndarray) and arg.ndim > 1:
                    buf[:] = arg.ravel(order="F")
                else:
                    buf[:] = arg
            self._evaluate()
            return self._output.copy()


class CompiledBatchFunction:
    """A casadi Function mapped over ``chunk`` problems per call.

    Each input is given as a (B, d) array of B problems (or a (d,) array, copied to every
    problem; inputs the kernel was mapped with as ``shared`` are one (d,) array the kernel
    reads once); the output is (B, out_dim). Any B works: problems are processed ``chunk`` at a
    time, and rows of a last partial chunk past B hold earlier inputs, whose outputs are
    dropped.
    """

    def __init__(self, function: ca.Function, *, chunk: int = 64, jit: bool = True) -> None:
        if function.n_out() != 1:
            raise InvalidInput("CompiledBatchFunction", "expected exactly one output")
        mapped = _mapped(function, chunk)
        self._lock = threading.Lock()
        self._setup(_jit(mapped) if jit else mapped, chunk, ())

    @classmethod
    def cached(
        cls,
        name: str,
        spec: Mapping[str, Any],
        build: Callable[[], ca.Function],
        *,
        chunk: int = 64,
        shared: Sequence[int] = (),
    ) -> CompiledBatchFunction:
        """The kernel ``name`` (``spec``) mapped over ``chunk`` problems, from the kernel cache.

        ``build`` returns the unmapped casadi Function; it is only called on a cache miss.
        The inputs numbered in ``shared`` are given once for all problems (a (d,) array).
        """
        self = cls.__new__(cls)
        key = {**spec, "mapped_chunk": chunk}
        if shared:
            key["mapped_shared"] = list(shared)
        self._lock = threading.Lock()
        with self._lock:  # a background build that ends at once waits for the setup
            mapped = load_kernel(
                name, key, lambda: _mapped(build(), chunk, shared), when_built=self._use
            )
            if mapped.n_out() != 1:
                raise InvalidInput("CompiledBatchFunction", "expected exactly one output")
            self._setup(mapped, chunk, shared)
        return self

    def _setup(self, mapped: ca.Function, chunk: int, shared: Sequence[int]) -> None:
        self.chunk = chunk
        self.shared = frozenset(shared)
        self.in_dims = [
            mapped.nnz_in(i) if i in self.shared else mapped.nnz_in(i) // chunk
            for i in range(mapped.n_in())
        ]
        self.out_dim = mapped.nnz_out(0) // chunk
        self.function = mapped
        # (chunk, d) C-ordered arrays are (d, chunk) column-major: casadi's layout.
        self._inputs = [
            np.zeros(d) if i in self.shared else np.zeros((chunk, d))
            for i, d in enumerate(self.in_dims)
        ]
        self._output = np.zeros((chunk, self.out_dim))
        self._bind()

    def _bind(self) -> None:
        self._buffer, self._evaluate = self.function.buffer()
        for i, arr in enumerate(self._inputs):
            self._buffer.set_arg(i, memoryview(arr.reshape(-1)))  # pyright: ignore[reportCallIssue, reportArgumentType]
        self._buffer.set_res(0, memoryview(self._output.reshape(-1)))  # pyright: ignore[reportCallIssue, reportArgumentType]

    def _use(self, compiled: ca.Function) -> None:
        """Switch to ``compiled``, the same function built by the background compiler."""
        with self._lock:
            self.function = compiled
            self._bind()

    def __call__(self, *args: ArrayLike) -> NDArray[np.float64]:
        """Evaluate B problems; returns (B, out_dim)."""
        arrays = [np.asarray(a, dtype=float) for a in args]
        for i in self.shared:
            if arrays[i].ndim != 1:
                raise InvalidInput("CompiledBatchFunction", f"input {i} is shared: give one (d,)")
        sizes = {a.shape[0] for a in arrays if a.ndim == 2}
        if len(sizes) > 1:
            raise InvalidInput("CompiledBatchFunction", f"inconsistent batch sizes {sorted(sizes)}")
        B = sizes.pop() if sizes else 1
        out = np.empty((B, self.out_dim))
        with self._lock:
            for i in self.shared:
                self._inputs[i][:] = arrays[i]
            for start in range(0, B, self.chunk):
                stop = min(start + self.chunk, B)
                for i, (buf, a, d) in enumerate(
                    zip(self._inputs, arrays, self.in_dims, strict=True)
                ):
                    if i in self.shared:
                        continue
                    if a.ndim == 2:
                        buf[: stop - start] = a[start:stop].reshape(stop - start, d)
                    else:
                        buf[:] = a.reshape(d)
                self._evaluate()
                out[start:stop] = self._output[: stop - start]
        return out
