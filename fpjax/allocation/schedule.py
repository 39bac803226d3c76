"""The schedule of MODEL.md, the one simulation every objective reads.

For AIR i with tool-paths k_1, k_2, ... in order, finish_0 = 0 and
  release_k = max over prerequisites P' of k of finish_P'   (0 if none)
  start_k   = max(finish_prev + t_i^t, release_k)
  idle_k    = start_k - (finish_prev + t_i^t)
  finish_k  = start_k + l_k / v_i
Positions of part 1 are visited in order: prerequisites lie in earlier layers (earlier positions) and
each AIR's previous tool-path is at an earlier position, so one lax.scan over positions computes it.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from fpjax.allocation.chromosome import Chromosome, air_of_position
from fpjax.allocation.problem import AllocationProblem


class Schedule(NamedTuple):
    """Everything per position p of part 1 (tool-path chrom.perm[p]), plus per-AIR totals."""

    air: jax.Array  # [N] int32: the AIR at each position
    start: jax.Array  # [N]
    finish: jax.Array  # [N]
    idle: jax.Array  # [N]
    rank: jax.Array  # [N] int32: the position's index in its AIR's sequence
    previous: jax.Array  # [N] int32: the tool-path its AIR laid just before (-1 for the first)
    n_tasks: jax.Array  # [n] int32
    completion: jax.Array  # [n]: t_i = sum (l / v + t^t) + omega * sum idle (0 for an idle AIR)


def schedule(problem: AllocationProblem, chrom: Chromosome) -> Schedule:
    n = problem.n_airs
    n_paths = problem.n_paths
    air = air_of_position(chrom.counts, problem.layer_sizes)
    dtype = problem.lengths.dtype

    def step(carry, p):
        finish_of_path, free_at, last_path, n_tasks = carry
        k = chrom.perm[p]
        a = air[p]
        release = jnp.max(finish_of_path[problem.prereq_idx[k]])  # slot N holds 0: no prerequisite
        ready = free_at[a] + problem.transition[a]
        start = jnp.maximum(ready, release)
        finish = start + problem.lengths[k] / problem.speed[a]
        out = (start, finish, start - ready, n_tasks[a], last_path[a])
        carry = (
            finish_of_path.at[k].set(finish),
            free_at.at[a].set(finish),
            last_path.at[a].set(k),
            n_tasks.at[a].add(1),
        )
        return carry, out

    init = (
        jnp.zeros(n_paths + 1, dtype),
        jnp.zeros(n, dtype),
        jnp.full(n, -1, jnp.int32),
        jnp.zeros(n, jnp.int32),
    )
    (_, _, _, n_tasks), (start, finish, idle, rank, previous) = jax.lax.scan(step, init, jnp.arange(n_paths))
    work = problem.lengths[chrom.perm] / problem.speed[air] + problem.transition[air]
    per_air = jax.ops.segment_sum(work + problem.idle_weight[air] * idle, air, num_segments=n)
    return Schedule(air, start, finish, idle, rank, previous, n_tasks, per_air)
