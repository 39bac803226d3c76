"""A jitted augmented-Lagrangian solver for small smooth problems with box bounds:

    minimise f(x, p)  subject to  g(x, p) <= 0,  h(x, p) = 0,  lower <= x <= upper.

Outer loop (Powell-Hestenes-Rockafellar): minimise the augmented Lagrangian
    L(x) = f + sum (mu/2) max(0, g + lam_g/mu)^2 + sum lam_h h + (mu/2) h^2
over the box, then lam_g <- max(0, lam_g + mu g), lam_h <- lam_h + mu h, and mu grows while the
violation does not fall fast enough. Inner loop: L-BFGS with a zoom line search (optax), each step
projected on the box (`optax.projections.projection_box`). Both loops have static budgets and exit
early: the outer loop once the violation is below `tolerance` and the step below `step_tolerance`, or
once the violation has not fallen by 10 % for `stall_iterations` outer iterations (a start stuck in an
infeasible basin; multi-start callers move on to the next start), the inner one once the projected
gradient is small. Bounds that block the gradient are treated as
active (that component of the gradient is zeroed for L-BFGS), the usual cure for projected
quasi-Newton steps that would otherwise stall on a bound. Everything is a pure function of arrays, so it
vmaps over starts and jits once per problem shape.

The outer loop is pure functions over a named state, as optax's and optimistix's solvers are: `init`
gives an `ALState`, `step` one outer iteration, `running` whether another is due, `solution` the
result; `solve` runs them in a while-loop, and a caller may run them its own way (a fixed budget in a
scan, where vmapped lanes should not wait for the slowest).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

CONVERGED, MAX_ITERATIONS, NOT_FINITE = 0, 1, 2


class SolverConfig(NamedTuple):
    """Static settings (hashable): iteration budgets, penalties, tolerances."""

    outer_iterations: int = 40
    inner_iterations: int = 60
    penalty: float = 100.0  # initial mu
    penalty_growth: float = 10.0
    penalty_max: float = 1e12
    tolerance: float = 1e-9  # largest constraint violation accepted (constraint units)
    step_tolerance: float = 1e-10  # an outer step that moves x less than this ends the search
    gradient_tolerance: float = 1e-12  # the inner loop stops when the projected gradient is this small
    memory: int = 10  # L-BFGS history
    stall_iterations: int = 4  # outer iterations without a 10 % fall of the violation that end a hopeless start


DEFAULT_CONFIG = SolverConfig()


class Solution(NamedTuple):
    x: jax.Array  # [n]
    objective: jax.Array  # []
    inequality: jax.Array  # [m_g] g(x): <= 0 when satisfied
    equality: jax.Array  # [m_h] h(x)
    violation: jax.Array  # []: max(max g, max |h|, 0)
    status: jax.Array  # [] int32: CONVERGED, MAX_ITERATIONS or NOT_FINITE
    outer_iterations: jax.Array  # [] int32
    inner_iterations: jax.Array  # [] int32: summed over the outer iterations


def violation_of(g, h):
    """max(max g, max |h|, 0): zero when every constraint holds (empty ones included)."""
    return jnp.maximum(jnp.max(g, initial=0.0), jnp.max(jnp.abs(h), initial=0.0))


class ALState(NamedTuple):
    """The augmented-Lagrangian search between two outer iterations (a pytree: it vmaps and scans)."""

    iteration: jax.Array  # [] int32: outer iterations done
    x: jax.Array  # [n]
    lam_g: jax.Array  # [m_g] inequality multipliers (>= 0)
    lam_h: jax.Array  # [m_h] equality multipliers
    mu: jax.Array  # [] penalty
    violation: jax.Array  # [] of x (`violation_of`)
    step: jax.Array  # [] max |x - previous x| of the last outer iteration (inf before the first)
    finite: jax.Array  # [] bool: x and its violation are finite
    inner_iterations: jax.Array  # [] int32: L-BFGS iterations, summed over the outer ones
    best: jax.Array  # [] the least violation so far
    stalled: jax.Array  # [] int32: outer iterations since the violation last fell by 10 %


class Problem(NamedTuple):
    """objective(x, params) -> [], inequality(x, params) -> [m_g] (<= 0), equality(x, params) -> [m_h] (= 0)."""

    objective: Callable
    inequality: Callable
    equality: Callable


def _box(x0, lower, upper):
    x0 = jnp.asarray(x0)
    lower = jnp.broadcast_to(jnp.asarray(lower, x0.dtype), x0.shape)
    upper = jnp.broadcast_to(jnp.asarray(upper, x0.dtype), x0.shape)
    return x0, lower, upper


def init(problem: Problem, x0, lower, upper, params=None, config: SolverConfig = DEFAULT_CONFIG) -> ALState:
    """The state before the first outer iteration: x0 [n] projected on the box lower, upper [n], no
    multipliers, the initial penalty."""
    x0, lower, upper = _box(x0, lower, upper)
    x0 = optax.projections.projection_box(x0, lower, upper)
    g0, h0 = problem.inequality(x0, params), problem.equality(x0, params)
    return ALState(
        jnp.int32(0),
        x0,
        jnp.zeros_like(g0),
        jnp.zeros_like(h0),
        jnp.asarray(config.penalty, x0.dtype),
        violation_of(g0, h0),
        jnp.asarray(jnp.inf, x0.dtype),
        jnp.asarray(True),
        jnp.int32(0),
        violation_of(g0, h0),
        jnp.int32(0),
    )


def _minimise_merit(problem: Problem, state: ALState, lower, upper, params, config: SolverConfig):
    """The inner loop: L-BFGS on the augmented Lagrangian at the state's multipliers and penalty, each
    step projected on the box. Returns (x [n], iterations [])."""
    lam_g, lam_h, mu = state.lam_g, state.lam_h, state.mu
    project = lambda x: optax.projections.projection_box(x, lower, upper)  # noqa: E731
    opt = optax.lbfgs(memory_size=config.memory)

    def merit(xx):
        g, h = problem.inequality(xx, params), problem.equality(xx, params)
        shifted = jnp.maximum(g + lam_g / mu, 0.0)
        return (
            problem.objective(xx, params)
            + 0.5 * mu * jnp.sum(shifted**2)
            - 0.5 * jnp.sum(lam_g**2) / mu
            + jnp.sum(lam_h * h)
            + 0.5 * mu * jnp.sum(h**2)
        )

    value_and_grad = optax.value_and_grad_from_state(merit)

    def cond(c):
        k, _, _, stationarity = c
        return (k < config.inner_iterations) & (stationarity > config.gradient_tolerance)

    def body(c):
        k, xx, opt_state, _ = c
        value, grad = value_and_grad(xx, state=opt_state)
        # Stationarity on the box: how far a unit projected-gradient step moves x.
        stationarity = jnp.max(jnp.abs(xx - project(xx - grad)))
        # Bounds that hold a variable back are active: L-BFGS sees no gradient along them.
        blocked = ((xx <= lower) & (grad > 0)) | ((xx >= upper) & (grad < 0))
        grad = jnp.where(blocked, 0.0, grad)
        updates, new_state = opt.update(grad, opt_state, xx, value=value, grad=grad, value_fn=merit)
        raw = optax.apply_updates(xx, updates)
        new = project(raw)
        # A step cut by the box makes L-BFGS's curvature pairs describe a step it did not take:
        # restart its memory there (steepest descent again) rather than let it go astray.
        clipped = jnp.any(new != raw)
        new_state = jax.tree.map(lambda a, b: jnp.where(clipped, a, b), opt.init(new), new_state)
        keep = stationarity <= config.gradient_tolerance  # already stationary: do not move
        return k + 1, jnp.where(keep, xx, new), new_state, stationarity

    x = state.x
    start = (jnp.int32(0), x, opt.init(x), jnp.asarray(jnp.inf, x.dtype))
    k, x, _, _ = jax.lax.while_loop(cond, body, start)
    return x, k


def step(state: ALState, problem: Problem, lower, upper, params=None, config: SolverConfig = DEFAULT_CONFIG):
    """One outer iteration: minimise the augmented Lagrangian from state.x, then update the multipliers,
    and grow the penalty when the violation fell by less than 75 %. -> ALState."""
    new, n_inner = _minimise_merit(problem, state, lower, upper, params, config)
    g, h = problem.inequality(new, params), problem.equality(new, params)
    new_viol = violation_of(g, h)
    lam_g = jnp.maximum(state.lam_g + state.mu * g, 0.0)
    lam_h = state.lam_h + state.mu * h
    grow = jnp.minimum(state.mu * config.penalty_growth, config.penalty_max)
    mu = jnp.where(new_viol > 0.25 * state.violation, grow, state.mu)
    finite = jnp.all(jnp.isfinite(new)) & jnp.isfinite(new_viol)
    moved = jnp.max(jnp.abs(new - state.x))
    progress = (new_viol < 0.9 * state.best) | (new_viol <= config.tolerance)
    stalled = jnp.where(progress, 0, state.stalled + 1)
    best = jnp.minimum(state.best, new_viol)
    return ALState(
        state.iteration + 1,
        new,
        lam_g,
        lam_h,
        mu,
        new_viol,
        moved,
        finite,
        state.inner_iterations + n_inner,
        best,
        stalled,
    )


def converged(state: ALState, config: SolverConfig = DEFAULT_CONFIG) -> jax.Array:
    """[] bool: the violation within `tolerance` and the last step within `step_tolerance`."""
    return (state.violation <= config.tolerance) & (state.step <= config.step_tolerance)


def running(state: ALState, config: SolverConfig = DEFAULT_CONFIG) -> jax.Array:
    """[] bool: another outer iteration is due (within the budget, not converged, finite, not stalled)."""
    return (
        (state.iteration < config.outer_iterations)
        & ~converged(state, config)
        & state.finite
        & (state.stalled < config.stall_iterations)
    )


def solution(state: ALState, problem: Problem, params=None, config: SolverConfig = DEFAULT_CONFIG) -> Solution:
    """The Solution at a state (its status: NOT_FINITE, CONVERGED, else MAX_ITERATIONS)."""
    x = state.x
    g, h = problem.inequality(x, params), problem.equality(x, params)
    status = jnp.where(
        ~state.finite,
        NOT_FINITE,
        jnp.where(converged(state, config), CONVERGED, MAX_ITERATIONS),
    ).astype(jnp.int32)
    return Solution(
        x, problem.objective(x, params), g, h, state.violation, status, state.iteration, state.inner_iterations
    )


def solve(
    objective: Callable,
    inequality: Callable,
    equality: Callable,
    x0,
    lower,
    upper,
    params=None,
    config: SolverConfig = DEFAULT_CONFIG,
) -> Solution:
    """Solve from one start x0 [n] within lower, upper [n] (or scalars): `init`, then `step` while
    `running`; `params` is passed to every function (vmap over it, or over x0)."""
    problem = Problem(objective, inequality, equality)
    x0, lower, upper = _box(x0, lower, upper)
    state = init(problem, x0, lower, upper, params, config)
    state = jax.lax.while_loop(
        lambda s: running(s, config), lambda s: step(s, problem, lower, upper, params, config), state
    )
    return solution(state, problem, params, config)


def best_of(solutions: Solution, tolerance: float) -> Solution:
    """The best of a vmapped batch: among those within `tolerance` the lowest objective, and when
    none is, the least violating."""
    finite = solutions.status != NOT_FINITE
    feasible = finite & (solutions.violation <= tolerance)
    by_objective = jnp.argmin(jnp.where(feasible, solutions.objective, jnp.inf))
    by_violation = jnp.argmin(jnp.where(finite, solutions.violation, jnp.inf))
    i = jnp.where(jnp.any(feasible), by_objective, by_violation)
    return jax.tree_util.tree_map(lambda a: a[i], solutions)
