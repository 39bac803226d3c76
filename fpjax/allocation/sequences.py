"""Per-AIR sequences of tool-path ids (what an allocation file holds) as chromosomes, and their objectives
recomputed from MODEL.md in float64: how a solution found for some objectives is measured on the others
(the paper's Section 7.3 ablations), and how Stage 2 gets its schedule."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.allocation.chromosome import Chromosome
from fpjax.allocation.objectives import objective_values
from fpjax.allocation.problem import build_problem
from fpjax.config import AIRSpec
from fpjax.instance import Instance


def chromosome_of(instance: Instance, sequences: list[list[str]]) -> Chromosome:
    """The two-part chromosome that decodes to these per-AIR sequences (layer by layer per AIR)."""
    index = instance.index
    layer = np.repeat(np.arange(instance.n_layers), instance.layer_sizes)
    perm, counts = [], np.zeros((len(sequences), instance.n_layers), np.int32)
    for z in range(instance.n_layers):
        for i, seq in enumerate(sequences):
            ks = [index[p] for p in seq if layer[index[p]] == z]
            perm += ks
            counts[i, z] = len(ks)
    return Chromosome(jnp.asarray(perm, jnp.int32), jnp.asarray(counts))


def objectives_of(
    instance: Instance, airs: tuple[AIRSpec, ...], solutions: list[list[list[str]]], names: tuple[str, ...]
) -> list[dict[str, float]]:
    """The named objectives (in their own sense: min_distance larger is better) of each solution, given as
    its per-AIR sequences. `reachability` needs fixed bases."""
    problem = build_problem(instance, airs, dtype=jnp.float64)
    chroms = [chromosome_of(instance, s) for s in solutions]
    batch = Chromosome(jnp.stack([c.perm for c in chroms]), jnp.stack([c.counts for c in chroms]))
    values = _values(problem, batch, tuple(names))
    return [{n: float(values[n][s]) for n in names} for s in range(len(solutions))]


@partial(jax.jit, static_argnames=("names",))
def _values(problem, batch: Chromosome, names: tuple[str, ...]):
    """One compilation per problem shape and objective names, shared by every call."""
    return jax.vmap(lambda c: objective_values(problem, c, names))(batch)
