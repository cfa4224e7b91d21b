"""The convergence measure :func:`core.ik.types.error_norm` as a casadi Function that
computes it bit for bit as Python does.

Python's ``math.hypot`` is not the C library's ``hypot`` (the two differ in the last bit
for a few in a thousand arguments): it scales by a power of two, sums the squares with
error-free transformations (Dekker's product, a fast two-sum) and corrects the square root
once. Choosing between two starts by comparing such norms in generated C must therefore
follow the same arithmetic, or near-ties could be decided differently. casadi folds
``(a - (a + b)) + b`` to 0 when it builds an expression, which would erase the error terms;
every rounded intermediate is therefore multiplied by an input ``one`` (1.0 at run time)
that casadi cannot see through, and the expression is wrapped in an MX Function so that
the 1.0 is only substituted when the C runs (gcc keeps IEEE semantics; kernels are built
with ``-ffp-contract=off``).
"""

from __future__ import annotations

import functools
import math

import casadi as ca

_SPLIT = 134_217_729.0  # Veltkamp's constant 2^27 + 1
_RAD_TO_DEG = math.degrees(1.0)


def _two_product(x: ca.SX, y: ca.SX, one: ca.SX) -> tuple[ca.SX, ca.SX]:
    """Dekker's product: (z, zz) with z + zz = x * y exactly."""

    def split(v: ca.SX) -> tuple[ca.SX, ca.SX]:
        t = (v * _SPLIT) * one
        hi = (t - (t - v) * one) * one
        return hi, v - hi

    xh, xl = split(x)
    yh, yl = split(y)
    p = (xh * yh) * one
    q = (xh * yl + xl * yh) * one
    z = (p + q) * one
    return z, ((p - z) + q) + xl * yl


def _fast_two_sum(a: ca.SX, b: ca.SX, one: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(x, y) with x + y = a + b exactly, for |a| >= |b|."""
    x = (a + b) * one
    return x, (a - x) + b


def _python_hypot(u: ca.SX, v: ca.SX, one: ca.SX) -> ca.SX:
    """``math.hypot(u, v)`` of two numbers >= 0 (or inf): Python's two-argument vector norm.

    Subnormal maxima (below 2.2e-308) are not handled; errors that small are exactly 0 here.
    """
    m = ca.fmax(u, v)
    # scale = 2^-e with m * scale in [0.5, 1): frexp's exponent, from a logarithm corrected
    # by at most one binade either way (multiplying by powers of two is exact).
    e = ca.floor(ca.log(m) / math.log(2.0)) + 1.0
    scale = 2.0 ** (-e)
    scale = ca.if_else(m * scale >= 1.0, scale * 0.5, scale)
    scale = ca.if_else(m * scale < 0.5, scale * 2.0, scale)
    csum: ca.SX | float = 1.0
    frac1: ca.SX | float = 0.0
    frac2: ca.SX | float = 0.0
    for w in (u, v):
        x = w * scale
        p_hi, p_lo = _two_product(x, x, one)
        s_hi, s_lo = _fast_two_sum(csum, p_hi, one)  # pyright: ignore[reportArgumentType]
        csum, frac1, frac2 = s_hi, frac1 + p_lo, frac2 + s_lo
    h = ca.sqrt((csum - 1.0) * one + (frac1 + frac2))
    p_hi, p_lo = _two_product(-h, h, one)
    s_hi, s_lo = _fast_two_sum(csum, p_hi, one)  # pyright: ignore[reportArgumentType]
    csum, frac1, frac2 = s_hi, frac1 + p_lo, frac2 + s_lo
    x = (csum - 1.0) * one + (frac1 + frac2)
    h = h + x / (2.0 * h)
    norm = h / scale
    nan = ca.logic_or(u != u * one, v != v * one)
    return ca.if_else(
        m == ca.inf, ca.inf, ca.if_else(nan, math.nan, ca.if_else(m == 0.0, 0.0, norm))
    )


@functools.cache
def error_norm_function() -> ca.Function:
    """(position error (m), orientation error (rad)) -> sqrt((e_p / 1 mm)² + (e_o / 1 deg)²),
    bit for bit :func:`core.ik.types.error_norm`."""
    pe, oe, one = ca.SX.sym("pe"), ca.SX.sym("oe"), ca.SX.sym("one")
    u = ca.fabs(pe * 1e3)
    v = ca.fabs(oe * _RAD_TO_DEG)
    inner = ca.Function("error_norm_terms", [pe, oe, one], [_python_hypot(u, v, one)])
    pe_mx, oe_mx = ca.MX.sym("pe"), ca.MX.sym("oe")
    return ca.Function("error_norm", [pe_mx, oe_mx], [inner(pe_mx, oe_mx, 1.0)])
