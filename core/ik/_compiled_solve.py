"""A whole single-target IK solve, restarts included, as one compiled casadi Function.

It composes the compiled loops of :mod:`core.ik._compiled_loop`: the first start; then,
while no start has converged, up to ``restarts`` more (for Costs 1-3 the first of them is a
whole damped least-squares solve, itself with restarts, whose best tendons start the cost
loop; the others start from the constant table of restart seeds); the best start is kept
(lowest status rank, then the smallest error norm the loop converges on), and the
iterations of every start are summed. Each restart sits behind a conditional
(``Function.if_else``), so the restarts a solve does not need cost a skipped branch each in
C.

Inputs (n = 3N tendons)::

    DLS:       q0 (n), p_des (3), vec(R_des) (9), DLS step params (4), loop params (3),
               restarts (1), seeds (n x MAX_RESTARTS, column k = restart k + 1)
    Costs 1-3: q0 (n), q_prev (n), p_des (3), vec(R_des) (9), SQP step params (3),
               DLS step params (4), loop params (3), restarts (1), seeds

Output: [the chosen start's final loop state (S, :func:`core.ik._compiled_loop.state_size`);
total iterations over all starts; T_base_tip (16, row-major) of the chosen start].
"""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca

from core.ik._compiled_loop import LOOP_CAPACITY, STATUS_CONVERGED, STATUS_FAILED, state_size

MAX_RESTARTS = 64
"""Most restarts a solve may ask for (:class:`core.ik.types.IKOptions` allows 0-64)."""

MAX_ITERATIONS = 100_000
"""Most iterations of one start (:class:`core.ik.types.IKOptions` allows up to 100000)."""

_RESTART_BLOCK = 8
"""Restarts per guarded block: a solve with few restarts skips the later blocks at once."""

_POSE = 12
_RAD_TO_DEG = math.degrees(1.0)


class _Layout:
    """Indices into the loop state of n tendons."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.size = state_size(n)
        self.best_q = slice(n, 2 * n)
        self.pe, self.oe = 2 * n, 2 * n + 1
        self.pose = slice(2 * n + 2, 2 * n + 2 + _POSE)
        self.done = self.size - 3
        self.status = self.size - 2
        self.iterations = self.size - 1


def _fresh_state(q0: ca.MX, layout: _Layout) -> ca.MX:
    """The loop state of a fresh start at ``q0``: q = best_q = q0, no best errors yet."""
    inf = ca.MX(math.inf)
    return ca.vertcat(q0, q0, inf, inf, ca.MX.zeros(_POSE), inf, ca.MX.zeros(5))


def _guarded(
    name: str, body: ca.Function, condition: Callable[[list[ca.MX]], ca.MX]
) -> ca.Function:
    """``body`` (x, *args) -> x' run only where ``condition(x, *args)`` holds, else x."""
    args = body.mx_in()
    skip = ca.Function(name + "_skip", args, [args[0]])
    switch = ca.Function.if_else(name + "_switch", body, skip)
    return ca.Function(name, args, [switch(condition(args), *args)])


def _start_function(loop: ca.Function, layout: _Layout, name: str) -> ca.Function:
    """(q0, *loop inputs but the state) -> the final state of one start at q0.

    The loop's state carries its iteration count across calls; the calls after the first
    (needed only for max_iterations > LOOP_CAPACITY) run behind one guard.
    """
    q0 = ca.MX.sym("q0", layout.n)
    rest = [ca.MX.sym(f"r{i}", loop.size_in(i)) for i in range(1, loop.n_in())]
    state = ca.MX.sym("state", layout.size)
    x = state
    for _ in range(-(-MAX_ITERATIONS // LOOP_CAPACITY) - 1):
        x = loop(x, *rest)
    more = ca.Function(name + "_more", [state, *rest], [x])
    more = _guarded(name + "_continue", more, lambda a: a[0][layout.done] == 0.0)
    first = loop(_fresh_state(q0, layout), *rest)
    return ca.Function(name, [q0, *rest], [more(first, *rest)])


def _better_function(layout: _Layout) -> ca.Function:
    """(run state, best state) -> 1 where the run is better: a lower status rank
    (converged, unreachable, failed), then a smaller error norm."""
    a, b = ca.MX.sym("a", layout.size), ca.MX.sym("b", layout.size)

    def norm(pe: ca.MX, oe: ca.MX) -> ca.MX:
        return ca.hypot(pe * 1e3, oe * _RAD_TO_DEG)

    def rank(status: ca.MX) -> ca.MX:
        return ca.if_else(
            status == STATUS_CONVERGED, 0.0, ca.if_else(status == STATUS_FAILED, 2.0, 1.0)
        )

    ra, rb = rank(a[layout.status]), rank(b[layout.status])
    smaller = norm(a[layout.pe], a[layout.oe]) < norm(b[layout.pe], b[layout.oe])
    better = ca.if_else(ra != rb, ra < rb, smaller)
    return ca.Function("ik_better", [a, b], [better])


def _keep_better(run: ca.MX, best: ca.MX, better: ca.Function) -> ca.MX:
    """``run`` if it is better than ``best``, else ``best``, copied exactly (a switch)."""
    r, b = ca.MX.sym("run", run.size1()), ca.MX.sym("best", best.size1())
    keep_best = ca.Function("ik_keep_best", [r, b], [b])
    keep_run = ca.Function("ik_keep_run", [r, b], [r])
    pick = ca.Function.if_else("ik_keep", keep_run, keep_best)
    return pick(better(run, best), run, best)


def _transform(state: ca.MX, layout: _Layout) -> ca.MX:
    """T_base_tip (16, row-major) of the state's best pose [p, vec(R) column-major]."""
    pose = state[layout.pose]
    p, r = pose[:3], pose[3:]
    rows = []
    for i in range(3):
        rows += [r[i], r[3 + i], r[6 + i], p[i]]
    return ca.vertcat(*rows, ca.MX.zeros(3), ca.MX(1.0))


def _restart_chain(
    name: str,
    layout: _Layout,
    first_restart: int,
    attempt: Callable[[ca.MX, ca.MX, list[ca.MX]], ca.MX],
    carry: ca.MX,
    restarts: ca.MX,
    seeds: ca.MX,
    context: list[ca.MX],
) -> ca.MX:
    """Restarts ``first_restart``..MAX_RESTARTS, each from its column of ``seeds`` by
    ``attempt(carry, seed, context)`` while it is within ``restarts`` and no start has
    converged. ``carry`` is [best state (S); total iterations]; returns the carry after."""
    s = layout.size
    carry_in = ca.MX.sym("carry", s + 1)
    seed_in = ca.MX.sym("seed", layout.n)
    limit_in, k_in = ca.MX.sym("restarts"), ca.MX.sym("k")
    ctx_in = [ca.MX.sym(f"c{i}", c.sparsity()) for i, c in enumerate(context)]
    one = ca.Function(
        name + "_attempt",
        [carry_in, seed_in, limit_in, k_in, *ctx_in],
        [attempt(carry_in, seed_in, ctx_in)],
    )

    def pending(args: list[ca.MX]) -> ca.MX:
        carry_now, limit, k = args[0], args[2], args[3]
        return ca.logic_and(k <= limit, carry_now[layout.status] != STATUS_CONVERGED)

    one = _guarded(name + "_guarded", one, pending)
    ks = list(range(first_restart, MAX_RESTARTS + 1))
    x = carry
    for start in range(0, len(ks), _RESTART_BLOCK):
        block_ks = ks[start : start + _RESTART_BLOCK]
        seeds_in = ca.MX.sym("seeds", seeds.sparsity())
        y = carry_in
        for k in block_ks:
            y = one(y, seeds_in[:, k - 1], limit_in, float(k), *ctx_in)
        label = f"{name}_block_{block_ks[0]}"
        block = ca.Function(label, [carry_in, seeds_in, limit_in, k_in, *ctx_in], [y])
        block = _guarded(label + "_guarded", block, pending)
        x = block(x, seeds, restarts, float(block_ks[0]), *context)
    return x


def _needs_restarts(layout: _Layout) -> Callable[[list[ca.MX]], ca.MX]:
    """Guard of the restarts: the first start did not converge and restarts > 0."""

    def condition(args: list[ca.MX]) -> ca.MX:
        carry, restarts = args[0], args[1]
        return ca.logic_and(carry[layout.status] != STATUS_CONVERGED, restarts > 0.0)

    return condition


def _dls_solve_core(loop: ca.Function, n: int) -> ca.Function:
    """(q0, p_des, vec(R_des), DLS params, loop params, restarts, seeds) ->
    [best state; total iterations] of a damped least-squares solve with its restarts."""
    layout = _Layout(n)
    start = _start_function(loop, layout, "ik_dls_start")
    better = _better_function(layout)
    q0 = ca.MX.sym("q0", n)
    p, r = ca.MX.sym("p_des", 3), ca.MX.sym("R_des", loop.sparsity_in(2))
    step, loop_params = ca.MX.sym("dls_params", loop.size_in(3)), ca.MX.sym("loop", 3)
    restarts, seeds = ca.MX.sym("restarts"), ca.MX.sym("seeds", n, MAX_RESTARTS)
    context = [p, r, step, loop_params]

    def attempt(carry: ca.MX, seed: ca.MX, ctx: list[ca.MX]) -> ca.MX:
        run = start(seed, *ctx)
        best = _keep_better(run, carry[: layout.size], better)
        return ca.vertcat(best, carry[layout.size] + run[layout.iterations])

    carry_in = ca.MX.sym("carry", layout.size + 1)
    ctx_in = [ca.MX.sym(f"c{i}", c.sparsity()) for i, c in enumerate(context)]
    limit_in, seeds_in = ca.MX.sym("restarts"), ca.MX.sym("seeds", n, MAX_RESTARTS)
    chain = _restart_chain(
        "ik_dls_restart", layout, 1, attempt, carry_in, limit_in, seeds_in, ctx_in
    )
    restart = ca.Function("ik_dls_restarts", [carry_in, limit_in, seeds_in, *ctx_in], [chain])
    restart = _guarded("ik_dls_restarts_guarded", restart, _needs_restarts(layout))
    first = start(q0, *context)
    carry = ca.vertcat(first, first[layout.iterations])
    out = restart(carry, restarts, seeds, *context)
    return ca.Function("ik_dls_solve_core", [q0, p, r, step, loop_params, restarts, seeds], [out])


def _cost_solve_core(dls_loop: ca.Function, cost_loop: ca.Function, n: int) -> ca.Function:
    """(q0, q_prev, p_des, vec(R_des), SQP params, DLS params, loop params, restarts,
    seeds) -> [best state; total iterations] of a Cost 1-3 solve with its restarts."""
    layout = _Layout(n)
    dls_solve = _dls_solve_core(dls_loop, n)
    start = _start_function(cost_loop, layout, "ik_sqp_start")
    better = _better_function(layout)
    q0, prev = ca.MX.sym("q0", n), ca.MX.sym("q_prev", n)
    p, r = ca.MX.sym("p_des", 3), ca.MX.sym("R_des", cost_loop.sparsity_in(3))
    sqp, dls = ca.MX.sym("sqp_params", cost_loop.size_in(4)), ca.MX.sym("dls_params", 4)
    loop_params = ca.MX.sym("loop", 3)
    restarts, seeds = ca.MX.sym("restarts"), ca.MX.sym("seeds", n, MAX_RESTARTS)
    context = [prev, p, r, sqp, loop_params]

    def attempt(carry: ca.MX, seed: ca.MX, ctx: list[ca.MX]) -> ca.MX:
        run = start(seed, *ctx)
        best = _keep_better(run, carry[: layout.size], better)
        return ca.vertcat(best, carry[layout.size] + run[layout.iterations])

    carry_in = ca.MX.sym("carry", layout.size + 1)
    q0_in = ca.MX.sym("q0", n)
    dls_in = ca.MX.sym("dls_params", 4)
    ctx_in = [ca.MX.sym(f"c{i}", c.sparsity()) for i, c in enumerate(context)]
    limit_in, seeds_in = ca.MX.sym("restarts"), ca.MX.sym("seeds", n, MAX_RESTARTS)
    # Restart 1: a whole damped least-squares solve (with its restarts) from q0, whose
    # best tendons start the cost loop.
    _, p_in, r_in, _, loop_in = ctx_in
    from_dls = dls_solve(q0_in, p_in, r_in, dls_in, loop_in, limit_in, seeds_in)
    run = start(from_dls[layout.best_q], *ctx_in)
    best = _keep_better(run, carry_in[: layout.size], better)
    total = carry_in[layout.size] + from_dls[layout.size] + run[layout.iterations]
    carry1 = ca.vertcat(best, total)
    chain = _restart_chain("ik_sqp_restart", layout, 2, attempt, carry1, limit_in, seeds_in, ctx_in)
    restart = ca.Function(
        "ik_sqp_restarts", [carry_in, limit_in, seeds_in, q0_in, dls_in, *ctx_in], [chain]
    )
    restart = _guarded("ik_sqp_restarts_guarded", restart, _needs_restarts(layout))
    first = start(q0, *context)
    carry = ca.vertcat(first, first[layout.iterations])
    out = restart(carry, restarts, seeds, q0, dls, *context)
    return ca.Function(
        "ik_sqp_solve_core",
        [q0, prev, p, r, sqp, dls, loop_params, restarts, seeds],
        [out],
    )


def _with_transform(core: ca.Function, n: int, name: str) -> ca.Function:
    layout = _Layout(n)
    args = core.mx_in()
    out = core(*args)
    return ca.Function(name, args, [ca.vertcat(out, _transform(out, layout))])


def dls_solve_function(loop: ca.Function) -> ca.Function:
    """The whole damped least-squares solve around the compiled ``loop`` (see the module
    doc for its inputs and output)."""
    n = state_n(loop)
    return _with_transform(_dls_solve_core(loop, n), n, "ik_dls_solve")


def cost_solve_function(dls_loop: ca.Function, cost_loop: ca.Function) -> ca.Function:
    """The whole Cost 1-3 solve around the compiled loops (see the module doc)."""
    n = state_n(cost_loop)
    return _with_transform(_cost_solve_core(dls_loop, cost_loop, n), n, "ik_sqp_solve")


def skippable(solve: ca.Function) -> ca.Function:
    """``solve`` with a first input ``active``: where it is 0 the solve is skipped and the
    output is zeros (the padding of a mapped call), else the solve's output, unchanged."""
    args = solve.mx_in()
    skip = ca.Function(solve.name() + "_skip", args, [ca.MX.zeros(solve.sparsity_out(0))])
    switch = ca.Function.if_else(solve.name() + "_active", solve, skip)
    active = ca.MX.sym("active")
    return ca.Function(solve.name() + "_or_skip", [active, *args], [switch(active, *args)])


def state_n(loop: ca.Function) -> int:
    """The number of tendons of a compiled loop (its state is 2n + 20 long)."""
    return (loop.nnz_in(0) - state_size(0)) // 2
