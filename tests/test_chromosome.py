"""Property tests: every chromosome, child and mutant is a feasible allocation."""

import jax
import jax.numpy as jnp
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

import fpjax.allocation  # noqa: F401
from fpjax.allocation.chromosome import (
    Chromosome,
    _reach_owner,
    _regroup,
    count_mutation,
    decode,
    random_chromosome,
    swap_mutation,
    sweep_chromosome,
    tcx,
)

# Jitted, the layer sizes and AIR count static, as the search runs them: one compilation per shape
# instead of one per array operation run eagerly (the operators' test runs them eagerly: compiling
# TCX for every shape costs more than it saves).
_sweep = jax.jit(sweep_chromosome, static_argnums=(2, 3))
_decode = jax.jit(decode, static_argnums=1)


def assert_valid(chrom, layer_sizes, n_airs):
    perm = np.asarray(chrom.perm)
    counts = np.asarray(chrom.counts)
    assert perm.shape == (sum(layer_sizes),) and counts.shape == (n_airs, len(layer_sizes))
    offset = 0
    for z, size in enumerate(layer_sizes):
        assert sorted(perm[offset : offset + size].tolist()) == list(range(offset, offset + size))
        assert counts[:, z].sum() == size and (counts[:, z] >= 0).all()
        offset += size
    # Decoding: every tool-path to exactly one AIR, and each AIR's sequence goes layer by layer.
    air = np.asarray(_decode(chrom, layer_sizes))
    assert air.shape == perm.shape and ((air >= 0) & (air < n_airs)).all()
    layer = np.repeat(np.arange(len(layer_sizes)), layer_sizes)
    for i in range(n_airs):
        seq = [k for k in perm if air[k] == i]  # the AIR's order: positions ascending
        assert np.all(np.diff(layer[seq]) >= 0)
        assert len(seq) == counts[i].sum()


shapes = st.tuples(
    st.lists(st.integers(1, 7), min_size=1, max_size=4).map(tuple), st.integers(1, 5), st.integers(0, 2**31 - 1)
)


@settings(max_examples=15, deadline=None)
@given(shapes)
def test_operators_keep_feasibility(shape):
    layer_sizes, n_airs, seed = shape
    k1, k2, k3, k4, k5 = jax.random.split(jax.random.key(seed), 5)
    p1 = random_chromosome(k1, layer_sizes, n_airs, jnp.bool_(True))
    p2 = random_chromosome(k2, layer_sizes, n_airs, jnp.bool_(False))
    for chrom in (p1, p2):
        assert_valid(chrom, layer_sizes, n_airs)
    c1, c2 = tcx(k3, p1, p2, layer_sizes)
    assert_valid(c1, layer_sizes, n_airs)
    assert_valid(c2, layer_sizes, n_airs)
    assert_valid(swap_mutation(k4, c1, layer_sizes), layer_sizes, n_airs)
    assert_valid(count_mutation(k5, c2, layer_sizes), layer_sizes, n_airs)


@settings(max_examples=10, deadline=None)
@given(shapes)
def test_sweep_seeds_are_feasible_with_any_reach(shape):
    layer_sizes, n_airs, seed = shape
    n = sum(layer_sizes)
    rng = np.random.default_rng(seed)
    centroids = jnp.asarray(rng.normal(size=(n, 3)))
    reachable = jnp.asarray(rng.random((n_airs, n)) < 0.5)
    for around in (True, False):
        chrom = _sweep(jax.random.key(seed), centroids, layer_sizes, n_airs, jnp.bool_(around), reachable)
        assert_valid(chrom, layer_sizes, n_airs)


def test_strips_go_to_the_airs_that_reach_them():
    # One layer of four, strip 0 = [0], strip 1 = [1, 2, 3]; AIR 0 reaches 1, 2 and 3, AIR 1 only 0.
    chrom = Chromosome(jnp.array([0, 1, 2, 3], jnp.int32), jnp.array([[1], [3]], jnp.int32))
    reach = jnp.array([[False, True, True, True], [True, False, False, False]])
    got = _regroup(chrom, (4,), _reach_owner(chrom, (4,), reach), alternate=False)
    assert np.asarray(got.perm).tolist() == [1, 2, 3, 0] and np.asarray(got.counts).tolist() == [[3], [1]]
    # Everyone reaches everything: every order scores alike and AIR i keeps strip i.
    same = _regroup(chrom, (4,), _reach_owner(chrom, (4,), jnp.ones((2, 4), bool)), alternate=False)
    assert np.asarray(same.perm).tolist() == [0, 1, 2, 3] and np.asarray(same.counts).tolist() == [[1], [3]]


def test_every_other_layer_is_swept_backwards_air_by_air():
    # Layers of 5 and 4; AIR 0 has [0, 1] then [5, 6, 7], AIR 1 has [2, 3, 4] then [8].
    chrom = Chromosome(jnp.arange(9, dtype=jnp.int32), jnp.array([[2, 3], [3, 1]], jnp.int32))
    got = _regroup(chrom, (5, 4), jnp.arange(2), alternate=True)
    assert np.asarray(got.perm).tolist() == [0, 1, 2, 3, 4, 7, 6, 5, 8]
    assert np.asarray(got.counts).tolist() == [[2, 3], [3, 1]]


def test_balanced_counts_are_even():
    for seed in range(5):
        counts = np.asarray(random_chromosome(jax.random.key(seed), (29, 25, 26), 3, jnp.bool_(True)).counts)
        assert (counts.max(axis=0) - counts.min(axis=0) <= 1).all() and counts.sum(axis=0).tolist() == [29, 25, 26]


def test_tcx_keeps_segments_of_parent_one():
    # With one layer and one AIR, TCX keeps a contiguous segment of parent 1 in place and fills the rest
    # in parent 2's order: the child is that segment followed by the others as parent 2 orders them.
    p1 = Chromosome(jnp.arange(8, dtype=jnp.int32), jnp.array([[8]], jnp.int32))
    p2 = Chromosome(jnp.arange(8, dtype=jnp.int32)[::-1], jnp.array([[8]], jnp.int32))
    for seed in range(10):
        child, _ = tcx(jax.random.key(seed), p1, p2, (8,))
        genes = np.asarray(child.perm).tolist()
        # A run of consecutive genes from parent 1 (ascending), then the rest in descending order.
        n_seg = next((i for i in range(1, 9) if i == 8 or genes[i] != genes[i - 1] + 1), 8) if genes else 0
        seg, rest = genes[:n_seg], genes[n_seg:]
        assert rest == sorted(rest, reverse=True)
        assert sorted(seg + rest) == list(range(8))


def test_count_mutation_moves_one():
    chrom = Chromosome(jnp.arange(6, dtype=jnp.int32), jnp.array([[3], [3]], jnp.int32))
    moved = [np.asarray(count_mutation(jax.random.key(s), chrom, (6,)).counts)[:, 0].tolist() for s in range(20)]
    assert set(map(tuple, moved)) == {(2, 4), (4, 2)}
