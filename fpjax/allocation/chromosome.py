"""The two-part chromosome (the paper's Fig. 6), its decoding, crossover and mutation.

Part 1, `perm` [N]: for every layer, a permutation of that layer's tool-paths, stored flat with the
layers at static offsets (tool-paths are numbered layer by layer, so block Z holds exactly the ids
offset_Z .. offset_Z + n_Z - 1). Part 2, `counts` [n, Z]: how many tool-paths of layer Z go to each
AIR; each column sums to n_Z. In layer Z the first counts[0, Z] entries go to AIR 0, the next
counts[1, Z] to AIR 1, and so on, and every AIR lays its tool-paths layer by layer in that order.
Every chromosome is a feasible allocation.

All functions act on one chromosome; vmap them over a population.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np


class Chromosome(NamedTuple):
    perm: jax.Array  # [N] int32
    counts: jax.Array  # [n, Z] int32


def _offsets(layer_sizes: tuple[int, ...]) -> list[int]:
    return [int(x) for x in np.concatenate([[0], np.cumsum(layer_sizes)[:-1]])]


def layer_of_position(layer_sizes: tuple[int, ...]) -> np.ndarray:
    """[N] the layer of each position of part 1 (static)."""
    return np.repeat(np.arange(len(layer_sizes)), layer_sizes).astype(np.int32)


def air_of_position(counts: jax.Array, layer_sizes: tuple[int, ...]) -> jax.Array:
    """[N] int32: the AIR that lays the tool-path at each position of part 1."""
    out = []
    for z, size in enumerate(layer_sizes):
        ends = jnp.cumsum(counts[:, z])  # AIR i's chunk ends (exclusive) at ends[i]
        rank = jnp.arange(size)
        out.append(jnp.sum(rank[:, None] >= ends[None, :], axis=1).astype(jnp.int32))
    return jnp.concatenate(out)


def decode(chrom: Chromosome, layer_sizes: tuple[int, ...]) -> jax.Array:
    """[N] int32: the AIR of each tool-path. Each AIR's order is its positions in part 1, ascending."""
    air = air_of_position(chrom.counts, layer_sizes)
    return jnp.zeros_like(air).at[chrom.perm].set(air)


def _random_composition(key: jax.Array, total: jax.Array, parts: int) -> jax.Array:
    """`parts` non-negative ints summing to `total` (traced): gaps between sorted uniform cut points."""
    cuts = jnp.sort(jax.random.randint(key, (parts - 1,), 0, total + 1))
    bounds = jnp.concatenate([jnp.zeros(1, cuts.dtype), cuts, jnp.full(1, total, cuts.dtype)])
    return jnp.diff(bounds).astype(jnp.int32)


def _balanced(key: jax.Array, total: int, parts: int) -> jax.Array:
    """As even as possible; the remainder goes to randomly chosen AIRs."""
    base = jnp.full(parts, total // parts, jnp.int32)
    extra = jax.random.permutation(key, parts) < (total % parts)
    return base + extra.astype(jnp.int32)


def random_chromosome(key: jax.Array, layer_sizes: tuple[int, ...], n_airs: int, balanced: jax.Array) -> Chromosome:
    """Uniform permutation per layer; counts balanced (when `balanced`) or a random composition."""
    k_perm, k_counts = jax.random.split(key)
    layer = jnp.asarray(layer_of_position(layer_sizes))
    perm = jnp.argsort(layer + jax.random.uniform(k_perm, layer.shape)).astype(jnp.int32)
    columns = []
    for z, size in enumerate(layer_sizes):
        k_bal, k_rand = jax.random.split(jax.random.fold_in(k_counts, z))
        columns.append(jnp.where(balanced, _balanced(k_bal, size, n_airs), _random_composition(k_rand, size, n_airs)))
    return Chromosome(perm, jnp.stack(columns, axis=1))


def sweep_chromosome(
    key: jax.Array,
    centroids: jax.Array,
    layer_sizes: tuple[int, ...],
    n_airs: int,
    around: jax.Array,
    reachable: jax.Array | None = None,
) -> Chromosome:
    """A spatially ordered seed: each layer sorted along a random horizontal direction (or, when
    `around`, by azimuth about the part's centre from a random angle), counts balanced. Each AIR then
    gets a strip (or a sector) of every layer and sweeps it, as people plan by hand: forwards in odd
    layers, backwards in even ones (`_regroup`). With `reachable` [n, N] (fixed bases), the strips go
    to the AIRs that can lay most of them (`_reach_owner`); when every AIR can lay everything, AIR i
    keeps strip i."""
    k_dir, k_bal = jax.random.split(key)
    angle = jax.random.uniform(k_dir, (), minval=0.0, maxval=2 * jnp.pi)
    rel = centroids - jnp.mean(centroids, axis=0)
    along = rel[:, 0] * jnp.cos(angle) + rel[:, 1] * jnp.sin(angle)
    azimuth = jnp.mod(jnp.arctan2(rel[:, 1], rel[:, 0]) - angle, 2 * jnp.pi)
    score = jnp.where(around, azimuth, along)
    unit = (score - score.min()) / jnp.maximum(score.max() - score.min(), 1e-12) * 0.999  # in [0, 1)
    layer = jnp.asarray(layer_of_position(layer_sizes))
    perm = jnp.argsort(layer + unit).astype(jnp.int32)  # tool-paths are numbered layer by layer
    columns = [_balanced(jax.random.fold_in(k_bal, z), size, n_airs) for z, size in enumerate(layer_sizes)]
    chrom = Chromosome(perm, jnp.stack(columns, axis=1))
    owner = jnp.arange(n_airs) if reachable is None else _reach_owner(chrom, layer_sizes, reachable)
    return _regroup(chrom, layer_sizes, owner, alternate=True)


def _regroup(chrom: Chromosome, layer_sizes: tuple[int, ...], owner: jax.Array, alternate: bool) -> Chromosome:
    """`chrom` with strip j (AIR j's chunk of every layer) handed, whole and in order, to AIR owner[j];
    with `alternate`, every second layer's strips (the second, fourth, ...) reversed: a boustrophedon.
    An AIR that finishes its strip of one layer then starts the next where it stands, not at the strip's
    other end, beside the neighbour still finishing its own strip of that layer."""
    n, size = chrom.counts.shape[0], chrom.perm.shape[0]
    strip = air_of_position(chrom.counts, layer_sizes)
    layer = jnp.asarray(layer_of_position(layer_sizes))
    position = jnp.arange(size)
    within = jnp.where(alternate & (layer % 2 == 1), size - 1 - position, position)  # in [0, N)
    perm = chrom.perm[jnp.argsort((layer * n + owner[strip]) * size + within)]
    counts = jnp.zeros_like(chrom.counts).at[owner].set(chrom.counts)
    return Chromosome(perm.astype(jnp.int32), counts)


# Above this many AIRs the strips are not matched to the AIRs' reach (n! orders to score).
MAX_REACH_ORDER_AIRS = 7


def _reach_owner(chrom: Chromosome, layer_sizes: tuple[int, ...], reachable: jax.Array) -> jax.Array:
    """[n]: the AIR each strip of `chrom` goes to, the order of AIRs that can lay the most of their
    strips' tool-paths (every order scored; the first best one, so the identity when all score alike,
    and beyond MAX_REACH_ORDER_AIRS)."""
    n = chrom.counts.shape[0]
    if n > MAX_REACH_ORDER_AIRS:
        return jnp.arange(n)
    orders = jnp.asarray(list(itertools.permutations(range(n))), jnp.int32)  # [n!, n]: owner of strip j
    strip = air_of_position(chrom.counts, layer_sizes)  # [N] strip of each position
    layable = reachable[:, chrom.perm].astype(jnp.int32)  # [n, N]: AIR i may lay the tool-path at a position
    per_strip = jax.ops.segment_sum(layable.T, strip, num_segments=n)  # [strip j, AIR i]
    return orders[jnp.argmax(jnp.sum(per_strip[jnp.arange(n), orders], axis=1))]


def _tcx_layer(key, genes1, counts1, genes2, offset, size):
    """TCX on one layer: child of parent 1 (genes1, counts1 [n]) with parent 2's order (genes2). The
    layer's `size` genes come first in genes1 and genes2 [S], padded to the largest layer's S with the
    values offset + r (r >= size), so that every layer runs the same program (`tcx` vmaps it over the
    layers). Returns the child's genes [S] (the first `size` meaningful) and counts [n]."""
    k_u, k_v, k_split = jax.random.split(key, 3)
    S = genes1.shape[0]
    n = counts1.shape[0]
    ends1 = jnp.cumsum(counts1)
    starts1 = ends1 - counts1
    # A random contiguous segment [s, e) of every AIR's chunk is kept from parent 1.
    u = jax.random.randint(k_u, (n,), 0, counts1 + 1)
    v = jax.random.randint(k_v, (n,), 0, counts1 + 1)
    seg_start = starts1 + jnp.minimum(u, v)
    seg_len = jnp.abs(u - v)
    rank = jnp.arange(S)
    real = rank < size
    air1 = jnp.sum(rank[:, None] >= ends1[None, :], axis=1)
    kept = real & (rank >= seg_start[air1]) & (rank < seg_start[air1] + seg_len[air1])
    # The other genes, in the order they have in parent 2 (kept genes sort after them, padding last).
    position2 = jnp.zeros(S, jnp.int32).at[genes2 - offset].set(jnp.arange(S, dtype=jnp.int32))
    order = jnp.where(kept, size + rank, position2[genes1 - offset])
    rest = genes1[jnp.argsort(jnp.where(real, order, 2 * S + rank))]
    n_rest = size - jnp.sum(seg_len)
    block_len = _random_composition(k_split, n_rest, n)
    block_start = jnp.cumsum(block_len) - block_len
    # AIR k's chunk in the child: its segment, then its block.
    child_counts = (seg_len + block_len).astype(jnp.int32)
    child_ends = jnp.cumsum(child_counts)
    air = jnp.sum(rank[:, None] >= child_ends[None, :], axis=1)
    at = rank - (child_ends - child_counts)[air]
    from_segment = at < seg_len[air]
    genes = jnp.where(
        from_segment,
        genes1[jnp.clip(seg_start[air] + at, 0, size - 1)],
        rest[jnp.clip(block_start[air] + at - seg_len[air], 0, size - 1)],
    )
    return genes, child_counts


# Every layer at once; jitted, so that a call outside a jitted search compiles one program, not each operation.
_tcx_layers = jax.jit(jax.vmap(_tcx_layer, in_axes=(0, 0, 1, 0, 0, 0)))


def tcx(key: jax.Array, p1: Chromosome, p2: Chromosome, layer_sizes: tuple[int, ...]) -> tuple[Chromosome, Chromosome]:
    """Two-part chromosome crossover (TCX, Yuan, Ng, Wang, Liu, Hu: "A new crossover approach for
    solving the multiple travelling salesmen problem using genetic algorithms", EJOR 228, 2013),
    applied layer by layer as the paper does. For each AIR a random contiguous segment of its chunk in
    parent 1 is kept; parent 1's other genes of that layer are taken in parent 2's order and split at
    random into n consecutive blocks (zeros allowed); the child's chunk of AIR k is its segment then its
    block, and its count their summed length. The second child swaps the parents' roles. The layers are
    padded to the largest and vmapped: one program for all of them, whose size does not grow with the
    number of layers. p1, p2: Chromosome (perm [N], counts [n, Z]); returns two of them.

    Deviation from Yuan et al.: the split into blocks draws n - 1 uniform cut points (sorted) rather than
    a count per salesman; both give every composition, with slightly different weights."""
    offsets = np.array(_offsets(layer_sizes))
    sizes = np.array(layer_sizes)
    S = int(sizes.max())
    r = np.arange(S)
    real = r[None, :] < sizes[:, None]  # [Z, S]
    gather = offsets[:, None] + np.minimum(r[None, :], sizes[:, None] - 1)
    padding = jnp.asarray(offsets[:, None] + r[None, :], jnp.int32)

    def padded(perm):  # [N] -> [Z, S]: each layer's genes, then offset + r
        return jnp.where(real, perm[gather], padding)

    children = []
    for first, second, key_c in ((p1, p2, jax.random.fold_in(key, 0)), (p2, p1, jax.random.fold_in(key, 1))):
        keys = jax.vmap(lambda z, k=key_c: jax.random.fold_in(k, z))(jnp.arange(len(layer_sizes)))
        genes, counts = _tcx_layers(
            keys, padded(first.perm), first.counts, padded(second.perm), jnp.asarray(offsets), jnp.asarray(sizes)
        )
        perm = jnp.concatenate([genes[z, :size] for z, size in enumerate(layer_sizes)])
        children.append(Chromosome(perm.astype(jnp.int32), counts.T))
    return children[0], children[1]


def swap_mutation(key: jax.Array, chrom: Chromosome, layer_sizes: tuple[int, ...]) -> Chromosome:
    """Swap two genes of one layer (the paper's mutation): a random position and another of its layer."""
    k_p, k_q = jax.random.split(key)
    layer = jnp.asarray(layer_of_position(layer_sizes))
    offsets = jnp.asarray(_offsets(layer_sizes))
    sizes = jnp.asarray(layer_sizes)
    p = jax.random.randint(k_p, (), 0, layer.shape[0])
    z = layer[p]
    q = offsets[z] + jax.random.randint(k_q, (), 0, sizes[z])
    perm = chrom.perm.at[p].set(chrom.perm[q]).at[q].set(chrom.perm[p])
    return Chromosome(perm, chrom.counts)


def count_mutation(key: jax.Array, chrom: Chromosome, layer_sizes: tuple[int, ...]) -> Chromosome:
    """Move one tool-path's slot in one layer from an AIR that has some to another AIR."""
    k_z, k_from, k_to = jax.random.split(key, 3)
    n, n_layers = chrom.counts.shape
    z = jax.random.randint(k_z, (), 0, n_layers)
    column = chrom.counts[:, z]
    # A uniformly random AIR among those with a positive count, and another one.
    giver = jnp.argmax(jnp.where(column > 0, jax.random.uniform(k_from, (n,)), -1.0))
    taker = (giver + jax.random.randint(k_to, (), 1, max(n, 2))) % n
    moved = column.at[giver].add(-1).at[taker].add(1)
    ok = (n > 1) & (column[giver] > 0)
    counts = chrom.counts.at[:, z].set(jnp.where(ok, moved, column))
    return Chromosome(chrom.perm, counts)


def mutate(
    key: jax.Array, chrom: Chromosome, layer_sizes: tuple[int, ...], swap_rate: float, count_rate: float
) -> Chromosome:
    """With probability swap_rate a swap, and independently with probability count_rate a count move."""
    k_a, k_b, k_c, k_d = jax.random.split(key, 4)
    do_swap = jax.random.uniform(k_b) < swap_rate
    do_move = jax.random.uniform(k_d) < count_rate
    swapped = swap_mutation(k_a, chrom, layer_sizes)
    chrom = jax.tree.map(lambda new, old: jnp.where(do_swap, new, old), swapped, chrom)
    moved = count_mutation(k_c, chrom, layer_sizes)
    return jax.tree.map(lambda new, old: jnp.where(do_move, new, old), moved, chrom)
