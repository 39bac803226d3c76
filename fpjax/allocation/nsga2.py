"""A generic, fully jitted NSGA-II (Deb, Pratap, Agarwal, Meyarivan, IEEE TEC 6(2), 2002).

Fast non-dominated sorting on a dominance matrix, crowding distance, binary tournament (dominance, then
crowding, as pymoo), elitist survival of the best half of parents + offspring. The state is a pytree; generations
run in lax.scan chunks (the caller shows progress between chunks), and the whole thing vmaps over
independent runs. Objectives are minimised.

Constraints (optional): `Operators.violation` gives each individual a total violation >= 0, and
dominance is Deb's constrained domination (the same paper, Sec. VI): a smaller violation dominates;
equal violations (0 for the feasible) compare by Pareto dominance. Without it every violation is 0.

The dominance matrix is K x K for K = 2 x population: 4 MB of booleans at population 1,000 and 100 MB
at 5,000, where sorting starts to dominate a generation; beyond that use several runs.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp


class NSGA2State(NamedTuple):
    population: Any  # pytree, leading axis P
    objectives: jax.Array  # [P, m] minimised
    violation: jax.Array  # [P] total constraint violation, 0 when feasible
    rank: jax.Array  # [P] int32: 0 is the non-dominated front
    crowding: jax.Array  # [P]
    key: jax.Array
    generation: jax.Array  # [] int32


class Operators(NamedTuple):
    """What the problem supplies; each acts on one individual (vmapped here)."""

    init: Callable  # (key, index) -> individual
    evaluate: Callable  # individual -> [m]
    crossover: Callable  # (key, a, b) -> (child, child)
    mutate: Callable  # (key, individual) -> individual
    violation: Callable | None = None  # individual -> [] >= 0; None: unconstrained

    def measure(self, population):
        """(objectives [P, m], violation [P]) of a population."""
        objectives = jax.vmap(self.evaluate)(population)
        if self.violation is None:
            return objectives, jnp.zeros(objectives.shape[0], objectives.dtype)
        return objectives, jax.vmap(self.violation)(population).astype(objectives.dtype)


def _dominates(fa, fb, va=None, vb=None):
    """a dominates b (elementwise over leading axes): no worse in every objective and better in one, or,
    with violations, a violates less, or as much and dominates."""
    pareto = jnp.all(fa <= fb, axis=-1) & jnp.any(fa < fb, axis=-1)
    if va is None:
        return pareto
    return (va < vb) | ((va == vb) & pareto)


def dominance(objectives: jax.Array, violation: jax.Array | None = None) -> jax.Array:
    """[K, K] bool: [a, b] when a dominates b (`_dominates`)."""
    f = objectives
    if violation is None:
        return _dominates(f[:, None, :], f[None, :, :])
    return _dominates(f[:, None, :], f[None, :, :], violation[:, None], violation[None, :])


def nondominated_rank(objectives: jax.Array, violation: jax.Array | None = None) -> jax.Array:
    """[K] int32 front index of each point (0: non-dominated), by peeling fronts off."""
    dom = dominance(objectives, violation)
    k = objectives.shape[0]

    def body(carry):
        rank, n_dominators, front = carry
        current = (n_dominators == 0) & (rank < 0)
        rank = jnp.where(current, front, rank)
        n_dominators = n_dominators - jnp.sum(dom & current[:, None], axis=0)
        return rank, n_dominators, front + 1

    init = (jnp.full(k, -1, jnp.int32), jnp.sum(dom, axis=0), jnp.int32(0))
    rank, _, _ = jax.lax.while_loop(lambda c: jnp.any(c[0] < 0), body, init)
    return rank


def crowding_distance(objectives: jax.Array, rank: jax.Array) -> jax.Array:
    """[K] crowding distance within each front, each objective normalised by the front's range; the
    extremes of a front (and a front of one or two points) get infinity."""
    k, m = objectives.shape
    total = jnp.zeros(k, objectives.dtype)
    for j in range(m):
        f = objectives[:, j]
        order = jnp.lexsort((f, rank))
        fs, rs = f[order], rank[order]
        lo = jax.ops.segment_min(f, rank, num_segments=k)[rs]
        hi = jax.ops.segment_max(f, rank, num_segments=k)[rs]
        prev_same = jnp.concatenate([jnp.array([False]), rs[1:] == rs[:-1]])
        next_same = jnp.concatenate([rs[:-1] == rs[1:], jnp.array([False])])
        gap = jnp.concatenate([fs[1:], fs[-1:]]) - jnp.concatenate([fs[:1], fs[:-1]])  # f[i + 1] - f[i - 1]
        span = hi - lo
        d = jnp.where(prev_same & next_same, jnp.where(span > 0, gap / jnp.where(span > 0, span, 1.0), 0.0), jnp.inf)
        total = total.at[order].add(d)
    return total


def _tournament(key, state):
    """Binary tournament: the one that dominates the other, else the less crowded (random on ties)."""
    p = state.rank.shape[0]
    k_pick, k_tie = jax.random.split(key)
    a, b = jax.random.randint(k_pick, (2, p), 0, p)
    fa, fb = state.objectives[a], state.objectives[b]
    va, vb = state.violation[a], state.violation[b]
    a_dom, b_dom = _dominates(fa, fb, va, vb), _dominates(fb, fa, vb, va)
    ca, cb = state.crowding[a], state.crowding[b]
    coin = jax.random.bernoulli(k_tie, 0.5, (p,))
    pick_a = a_dom | (~b_dom & ((ca > cb) | ((ca == cb) & coin)))
    return jnp.where(pick_a, a, b)


def init_state(key: jax.Array, ops: Operators, population_size: int) -> NSGA2State:
    k_init, key = jax.random.split(key)
    population = jax.vmap(ops.init)(jax.random.split(k_init, population_size), jnp.arange(population_size))
    objectives, violation = ops.measure(population)
    rank = nondominated_rank(objectives, violation)
    return NSGA2State(population, objectives, violation, rank, crowding_distance(objectives, rank), key, jnp.int32(0))


def step(state: NSGA2State, ops: Operators, crossover_rate: float) -> NSGA2State:
    """One generation: tournament, crossover, mutation, evaluation, elitist survival."""
    p = state.rank.shape[0]
    key, k_tour, k_cx, k_do, k_mut = jax.random.split(state.key, 5)
    parents = _tournament(k_tour, state)
    mothers = jax.tree.map(lambda x: x[parents[0::2]], state.population)
    fathers = jax.tree.map(lambda x: x[parents[1::2]], state.population)
    kids1, kids2 = jax.vmap(ops.crossover)(jax.random.split(k_cx, p // 2), mothers, fathers)
    recombine = jax.random.uniform(k_do, (p // 2,)) < crossover_rate

    def pick(kid, parent):
        mask = recombine.reshape((-1,) + (1,) * (kid.ndim - 1))
        return jnp.where(mask, kid, parent)

    kids1 = jax.tree.map(pick, kids1, mothers)
    kids2 = jax.tree.map(pick, kids2, fathers)
    offspring = jax.tree.map(lambda x, y: jnp.concatenate([x, y]), kids1, kids2)
    offspring = jax.vmap(ops.mutate)(jax.random.split(k_mut, p), offspring)
    off_obj, off_vio = ops.measure(offspring)

    pool = jax.tree.map(lambda x, y: jnp.concatenate([x, y]), state.population, offspring)
    pool_obj = jnp.concatenate([state.objectives, off_obj])
    pool_vio = jnp.concatenate([state.violation, off_vio])
    pool_rank = nondominated_rank(pool_obj, pool_vio)
    pool_crowd = crowding_distance(pool_obj, pool_rank)
    keep = jnp.lexsort((-pool_crowd, pool_rank))[:p]
    population = jax.tree.map(lambda x: x[keep], pool)
    objectives, violation = pool_obj[keep], pool_vio[keep]
    # Survivors keep their ranks (whole better fronts survive); crowding is recomputed among them.
    rank = pool_rank[keep]
    crowding = crowding_distance(objectives, rank)
    return NSGA2State(population, objectives, violation, rank, crowding, key, state.generation + 1)


def front_record(state: NSGA2State, capacity: int) -> tuple[jax.Array, jax.Array]:
    """The front's objectives in min(P, capacity) rows ([rows, m], [rows] bool: on the front; the rest is
    padding); a front larger than that keeps the members with the largest crowding distance (its
    extremes first)."""
    on_front = state.rank == 0
    order = jnp.lexsort((-state.crowding, ~on_front))[:capacity]
    return state.objectives[order], on_front[order]


def run_chunk(state: NSGA2State, ops: Operators, crossover_rate: float, n_steps: int, total: jax.Array, capacity: int):
    """`n_steps` generations (those past `total` leave the state as it is), recording each front."""

    def body(s, _):
        s = jax.lax.cond(s.generation < total, lambda x: step(x, ops, crossover_rate), lambda x: x, s)
        return s, front_record(s, capacity)

    return jax.lax.scan(body, state, None, length=n_steps)
