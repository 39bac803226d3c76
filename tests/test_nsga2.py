"""NSGA-II's parts against plain-Python references, and the whole loop on a problem with a known front."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fpjax.allocation import nsga2


def ref_ranks(points):
    """Deb's definition, by brute force: front 0 is the non-dominated set, remove it, repeat."""
    dominates = lambda a, b: all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))  # noqa: E731
    rank, left, r = [None] * len(points), set(range(len(points))), 0
    while left:
        front = {i for i in left if not any(dominates(points[j], points[i]) for j in left)}
        for i in front:
            rank[i] = r
        left -= front
        r += 1
    return rank


def ref_crowding(points, ranks):
    """Per front: the extremes infinite, others the sum over objectives of the neighbours' gap over the
    front's range (pymoo's normalisation)."""
    out = [0.0] * len(points)
    for r in set(ranks):
        members = [i for i in range(len(points)) if ranks[i] == r]
        for j in range(len(points[0])):
            order = sorted(members, key=lambda i: (points[i][j], i))
            span = points[order[-1]][j] - points[order[0]][j]
            for pos, i in enumerate(order):
                if pos == 0 or pos == len(order) - 1:
                    out[i] = float("inf")
                elif span > 0:
                    out[i] += (points[order[pos + 1]][j] - points[order[pos - 1]][j]) / span
    return out


points = st.lists(st.tuples(st.integers(0, 6), st.integers(0, 6), st.integers(0, 6)), min_size=1, max_size=25)


@settings(max_examples=40, deadline=None)
@given(points)
def test_ranks_match_brute_force(pts):
    got = nsga2.nondominated_rank(jnp.asarray(pts, jnp.float32)).tolist()
    assert got == ref_ranks(pts)


@jax.jit
def rank_and_crowding(f):
    """Jitted, as a generation computes them: one program per number of points, where calling them
    op by op compiled some twenty small ones."""
    rank = nsga2.nondominated_rank(f)
    return rank, nsga2.crowding_distance(f, rank)


@settings(max_examples=20, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 1, width=32), st.floats(0, 1, width=32)), min_size=1, max_size=25, unique=True))
def test_crowding_matches_reference(pts):
    f = jnp.asarray(pts, jnp.float32)
    rank, got = rank_and_crowding(f)
    got = np.asarray(got)
    want = np.array(ref_crowding([tuple(map(float, p)) for p in np.asarray(f)], rank.tolist()))
    finite = np.isfinite(want)
    assert (np.isfinite(got) == finite).all()
    np.testing.assert_allclose(got[finite], want[finite], rtol=1e-5, atol=1e-6)


def schaffer_ops():
    """Schaffer's problem: minimise (x^2, (x - 2)^2); the Pareto set is 0 <= x <= 2."""
    return nsga2.Operators(
        init=lambda key, i: jax.random.uniform(key, (1,), minval=-10.0, maxval=10.0),
        evaluate=lambda x: jnp.array([x[0] ** 2, (x[0] - 2.0) ** 2]),
        crossover=lambda key, a, b: (
            (w := jax.random.uniform(key)) * a + (1 - w) * b,
            (1 - w) * a + w * b,
        ),
        mutate=lambda key, x: x + 0.05 * jax.random.normal(key, x.shape),
    )


@pytest.fixture(scope="module")
def schaffer_run():
    ops = schaffer_ops()
    run = jax.jit(lambda key: nsga2.run_chunk(nsga2.init_state(key, ops, 40), ops, 0.9, 60, jnp.int32(60), 8))
    return run


def test_converges_to_a_known_front(schaffer_run):
    state, (fronts, masks) = schaffer_run(jax.random.key(0))
    x = np.asarray(state.population)[:, 0]
    assert int(state.generation) == 60
    assert (np.asarray(state.rank) == 0).all()  # the whole population is non-dominated by the end
    assert x.min() > -0.05 and x.max() < 2.05 and x.max() - x.min() > 1.8  # on the Pareto set, spread over it
    assert fronts.shape == (60, 8, 2) and masks.shape == (60, 8) and masks[-1].all()


def test_runs_past_the_total_leave_the_state(schaffer_run):
    ops = schaffer_ops()
    state = nsga2.init_state(jax.random.key(1), ops, 40)
    done, _ = jax.jit(lambda s: nsga2.run_chunk(s, ops, 0.9, 5, jnp.int32(3), 4))(state)
    assert int(done.generation) == 3


def test_vmapped_runs_equal_single_runs(schaffer_run):
    keys = jnp.stack([jax.random.key(s) for s in (3, 4)])
    batched, _ = jax.vmap(schaffer_run)(keys)
    for i, s in enumerate((3, 4)):
        single, _ = schaffer_run(jax.random.key(s))
        np.testing.assert_array_equal(np.asarray(batched.population[i]), np.asarray(single.population))


def test_dominance_matrix():
    f = jnp.array([[0.0, 1.0], [1.0, 0.0], [1.0, 1.0], [1.0, 1.0]])
    dom = np.asarray(nsga2.dominance(f))
    want = np.zeros((4, 4), bool)
    want[0, 2] = want[0, 3] = want[1, 2] = want[1, 3] = True  # equal points do not dominate each other
    np.testing.assert_array_equal(dom, want)
    assert list(itertools.chain(nsga2.nondominated_rank(f).tolist())) == [0, 0, 1, 1]


def test_constrained_dominance_matrix():
    # Deb's rule: less violation dominates whatever the objectives; equal violation compares by Pareto.
    f = jnp.array([[0.0, 0.0], [5.0, 5.0], [1.0, 1.0], [2.0, 2.0]])
    v = jnp.array([2.0, 0.0, 1.0, 1.0])
    dom = np.asarray(nsga2.dominance(f, v))
    want = np.zeros((4, 4), bool)
    want[1, [0, 2, 3]] = True  # the only feasible point dominates all, though it is worst in both objectives
    want[2, [0, 3]] = want[3, 0] = True
    np.testing.assert_array_equal(dom, want)
    assert nsga2.nondominated_rank(f, v).tolist() == [3, 0, 1, 2]


def test_constrained_run_keeps_to_the_feasible_part_of_the_front():
    # Schaffer's problem with x >= 1.5 required: the constrained front is 1.5 <= x <= 2.
    ops = schaffer_ops()._replace(violation=lambda x: jnp.maximum(1.5 - x[0], 0.0))
    state, _ = jax.jit(lambda key: nsga2.run_chunk(nsga2.init_state(key, ops, 40), ops, 0.9, 60, jnp.int32(60), 8))(
        jax.random.key(0)
    )
    x = np.asarray(state.population)[:, 0]
    assert (np.asarray(state.violation) == 0).all() and (np.asarray(state.rank) == 0).all()
    assert x.min() >= 1.5 and x.max() < 2.05 and x.max() - x.min() > 0.4


def test_front_record_keeps_the_most_crowded_out_members_within_capacity():
    # Six points: five on the front (crowding inf, 3, 1, 2, inf), one dominated; capacity 4 keeps the front's
    # four largest crowding distances, the extremes first, and marks them on the front.
    objectives = jnp.array([[0.0, 5], [1, 4], [2, 3], [3, 2], [4, 1], [5, 5]], jnp.float32)
    state = nsga2.NSGA2State(
        population=jnp.zeros(6),
        objectives=objectives,
        violation=jnp.zeros(6),
        rank=jnp.array([0, 0, 0, 0, 0, 1], jnp.int32),
        crowding=jnp.array([jnp.inf, 3.0, 1.0, 2.0, jnp.inf, jnp.inf]),
        key=jax.random.key(0),
        generation=jnp.int32(0),
    )
    rows, on_front = nsga2.front_record(state, 4)
    assert np.asarray(on_front).tolist() == [True] * 4
    assert sorted(map(tuple, np.asarray(rows).tolist())) == [(0, 5), (1, 4), (3, 2), (4, 1)]
    rows, on_front = nsga2.front_record(state, 8)  # room to spare: the whole population, front first
    assert rows.shape == (6, 2) and np.asarray(on_front).tolist() == [True] * 5 + [False]
