"""The compiled convergence measure is Python's, bit for bit, where the C library's hypot
is not."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from core._compiled import CompiledBatchFunction
from core.ik._error_norm import error_norm_function
from core.ik.types import error_norm


def errors(count: int) -> tuple[np.ndarray, np.ndarray]:
    """Position (m) and orientation (rad) errors over many magnitudes, near-equal pairs,
    zeros and infinities (a start that failed at once reports inf)."""
    rng = np.random.default_rng(5)
    pe = rng.random(count) * 10.0 ** rng.uniform(-10, 0, count)
    oe = rng.random(count) * 10.0 ** rng.uniform(-10, 0, count)
    near = slice(0, count // 3)
    oe[near] = pe[near] * 1e3 / math.degrees(1.0) * rng.uniform(0.5, 2.0, count // 3)
    pe[count // 3 : count // 3 + 50] = 0.0
    oe[count // 2 : count // 2 + 50] = 0.0
    pe[-3:] = [math.inf, 0.0, math.inf]
    oe[-3:] = [math.inf, math.inf, 0.2]
    return pe, oe


def python_norms(pe: np.ndarray, oe: np.ndarray) -> np.ndarray:
    return np.array([error_norm(a, b) for a, b in zip(pe.tolist(), oe.tolist(), strict=True)])


def evaluate(function: ca.Function, pe: np.ndarray, oe: np.ndarray) -> np.ndarray:
    return np.asarray(function.map(len(pe))(pe[None], oe[None])).ravel()


def test_the_compiled_error_norm_is_pythons_bit_for_bit() -> None:
    pe, oe = errors(60_000)
    expected = python_norms(pe, oe)
    # In casadi's virtual machine and in C built with the kernels' compiler flags.
    assert evaluate(error_norm_function(), pe, oe).tobytes() == expected.tobytes()
    compiled = CompiledBatchFunction(error_norm_function(), chunk=1000)
    assert compiled(pe[:, None], oe[:, None]).ravel().tobytes() == expected.tobytes()


def test_the_c_librarys_hypot_differs_from_python_on_the_same_errors() -> None:
    # Why the measure is spelled out: the one-line expression gets some last bits wrong.
    pe, oe = errors(60_000)
    expected = python_norms(pe, oe)
    a, b = ca.MX.sym("pe"), ca.MX.sym("oe")
    naive = ca.Function("naive", [a, b], [ca.hypot(a * 1e3, b * math.degrees(1.0))])
    assert (evaluate(naive, pe, oe) != expected).sum() > 10
