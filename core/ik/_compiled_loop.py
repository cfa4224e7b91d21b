"""The whole iteration loop of one IK start as one compiled casadi Function.

The loop is a state machine on a flat state vector, so that one call runs up to
:data:`LOOP_CAPACITY` iterations of a compiled step (damped least squares,
:mod:`core.ik._dls_step`, or the bounded SQP, :mod:`core.ik._sqp_step`) in generated C: each
iteration keeps the best point, counts stalls, tests convergence and backtracks towards the
best point after a step that made things worse (the tests check it against the same loop
written in Python). Finished states pass
through unchanged; the loop is nested in levels of :data:`LOOP_LEVELS` iterations, each
level behind a conditional on the "done" flag, so a solve that converges after k
iterations costs k steps plus a few dozen skipped branches, not ``LOOP_CAPACITY`` steps.

State layout (n = 3N tendons)::

    [q (n); best_q (n); best_pe; best_oe; best_pose (12); best_err; stall; it; done;
     status; iterations]

status: 0 = not converged (unreachable when done), 1 = converged, 2 = failed.
"""

from __future__ import annotations

import functools
import math

import casadi as ca

LOOP_LEVELS: tuple[int, ...] = (8, 25, 25)
"""Iterations per nesting level, innermost first; their product is one call's capacity."""

LOOP_CAPACITY = math.prod(LOOP_LEVELS)
"""Most iterations one call of the compiled loop runs (5000, the default cap)."""

STATUS_RUNNING, STATUS_CONVERGED, STATUS_FAILED = 0.0, 1.0, 2.0

_POSE = 12
_RAD_TO_DEG = math.degrees(1.0)
_IMPROVEMENT = 1.0 - 1e-6


def state_size(n_tendons: int) -> int:
    """Length of the loop state for ``n_tendons`` tendons."""
    return 2 * n_tendons + 2 + _POSE + 6


def _one_iteration(step: ca.Function) -> ca.Function:
    """(state, *step inputs but q, loop params) -> state after one iteration (not done)."""
    n = step.nnz_in(0)
    state = ca.MX.sym("state", state_size(n))
    rest = [ca.MX.sym(f"s{i}", step.size_in(i)) for i in range(1, step.n_in())]
    loop = ca.MX.sym("loop", 3)
    tol, stall_max, it_max = loop[0], loop[1], loop[2]
    q, best_q = state[:n], state[n : 2 * n]
    best_pe, best_oe = state[2 * n], state[2 * n + 1]
    best_pose = state[2 * n + 2 : 2 * n + 2 + _POSE]
    tail = 2 * n + 2 + _POSE
    best_err, stall, it = state[tail], state[tail + 1], state[tail + 2]

    out = step(q, *rest)
    q_next, pe, oe, pose = out[:n], out[n], out[n + 1], out[n + 2 : n + 2 + _POSE]
    it1 = it + 1
    err = ca.hypot(pe * 1e3, oe * _RAD_TO_DEG)
    finite = ca.logic_and(ca.fabs(err) < ca.inf, ca.fabs(ca.sum1(q_next)) < ca.inf)

    # Finite iteration: keep the best point, count stalls, test convergence, backtrack.
    improve = err < best_err * _IMPROVEMENT - 1e-9
    b_q = ca.if_else(improve, q, best_q)
    b_pe = ca.if_else(improve, pe, best_pe)
    b_oe = ca.if_else(improve, oe, best_oe)
    b_pose = ca.if_else(improve, pose, best_pose)
    b_err = ca.if_else(improve, err, best_err)
    b_stall = ca.if_else(improve, 0.0, stall + 1)
    converged = err < tol
    stalled = b_stall >= stall_max
    capped = it1 >= it_max
    ok_done = ca.logic_or(ca.logic_or(converged, stalled), capped)
    ok_status = ca.if_else(
        converged,
        STATUS_CONVERGED,
        ca.if_else(stalled, STATUS_RUNNING, ca.if_else(capped, STATUS_FAILED, STATUS_RUNNING)),
    )
    ok_iterations = ca.if_else(
        ca.logic_or(converged, stalled), it1, ca.if_else(capped, it_max, 0.0)
    )
    q_new = ca.if_else(err <= b_err, q_next, 0.5 * (q + b_q))

    # Non-finite iteration: fail with the best point so far (or this one if there is none).
    has_best = best_err < ca.inf
    f_q = ca.if_else(has_best, best_q, q)
    f_pose = ca.if_else(has_best, best_pose, pose)

    def pick(a: ca.MX, b: ca.MX | float) -> ca.MX:
        return ca.if_else(finite, a, b)

    new_state = ca.vertcat(
        pick(q_new, q),
        pick(b_q, f_q),
        pick(b_pe, best_pe),
        pick(b_oe, best_oe),
        pick(b_pose, f_pose),
        pick(b_err, best_err),
        pick(b_stall, stall),
        it1,
        pick(ok_done, 1.0),
        pick(ok_status, STATUS_FAILED),
        pick(ok_iterations, it1),
    )
    return ca.Function(step.name() + "_iteration", [state, *rest, loop], [new_state])


def _guarded(body: ca.Function, n: int, name: str) -> ca.Function:
    """``body`` run only while the state's done flag is 0; finished states pass through."""
    state = ca.MX.sym("state", body.size_in(0))
    args = [ca.MX.sym(f"a{i}", body.size_in(i)) for i in range(1, body.n_in())]
    skip = ca.Function(name + "_skip", [state, *args], [state])
    switch = ca.Function.if_else(name + "_switch", skip, body)
    done = state[2 * n + 2 + _POSE + 3]
    return ca.Function(name, [state, *args], [switch(done, state, *args)])


def _repeated(body: ca.Function, count: int, name: str) -> ca.Function:
    state = ca.MX.sym("state", body.size_in(0))
    args = [ca.MX.sym(f"a{i}", body.size_in(i)) for i in range(1, body.n_in())]
    x = state
    for _ in range(count):
        x = body(x, *args)
    return ca.Function(name, [state, *args], [x])


@functools.lru_cache(maxsize=64)
def loop_function(step: ca.Function) -> ca.Function:
    """The loop of ``step`` (q, *rest) -> [q_next (n); pos_err; ori_err; p (3); vec(R) (9)].

    Returns (state, *rest, [tolerance, stall_iterations, max_iterations]) -> the state after
    up to LOOP_CAPACITY more iterations. The iteration count in the state runs across calls,
    so a solve with max_iterations > LOOP_CAPACITY calls it again until the state is done.
    """
    n = step.nnz_in(0)
    name = step.name()
    level = _guarded(_one_iteration(step), n, f"{name}_guarded_0")
    for depth, count in enumerate(LOOP_LEVELS, start=1):
        block = _repeated(level, count, f"{name}_block_{depth}")
        level = _guarded(block, n, f"{name}_guarded_{depth}")
    return ca.Function(name + "_loop", level.mx_in(), level.call(level.mx_in()))
