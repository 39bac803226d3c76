"""The four objectives of MODEL.md, for one chromosome (vmap over a population).

f_t makespan [2, 3], f_d min end-effector distance [5, 6] (maximised), f_p consecutive distance
[7, 8], f_r reachability [9]. `evaluate` returns them all minimised (f_d negated) in the order asked.

End-effector positions o_i(tau_j) on the grid tau_j = j dt: before an AIR's first start it waits at its
first tool-path's first waypoint; laying tool-path k it is on the polyline at arc length
v_i (t - start_k); after k it moves linearly to the next first waypoint during t_i^t, then waits
there; after its last finish it is retreated and in no distance term. Nothing searches over tasks per
sample: see `end_effector_positions`.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from fpjax.allocation.chromosome import Chromosome, air_of_position
from fpjax.allocation.problem import AllocationProblem
from fpjax.allocation.schedule import Schedule, schedule

SIGN = {"makespan": 1.0, "min_distance": -1.0, "consecutive_distance": 1.0, "reachability": 1.0}


def makespan(sched: Schedule) -> jax.Array:
    return jnp.max(sched.completion)


def consecutive_distance(problem: AllocationProblem, chrom: Chromosome, sched: Schedule) -> jax.Array:
    """Sum over AIRs of the Hausdorff distance R(k, k+1) between consecutive tool-paths."""
    d = problem.hausdorff[jnp.maximum(sched.previous, 0), chrom.perm]
    return jnp.sum(jnp.where(sched.previous >= 0, d, 0.0))


class _Windows(NamedTuple):
    """Per AIR, what the grid needs: window rows, where each block stands, and the laying positions
    (see `_windows`)."""

    first_row: jax.Array  # [n, B', 7]: each block's first window: finish, last waypoint, next first waypoint
    second_row: jax.Array  # [n, B', 7]: the window that starts inside the block (if one does)
    j_next: jax.Array  # [n, B']: the sample where that window starts (or never)
    laid: jax.Array  # [3, n, B' b + 1]: each AIR's position at the samples where it lays (0 elsewhere)
    last_finish: jax.Array  # [n]: each AIR's last finish (-inf for an AIR with nothing to do)


def _windows(problem: AllocationProblem, chrom: Chromosome, sched: Schedule) -> _Windows:
    """AIR i's window r runs from its r-th start to its next: it lays tool-path r, then moves to the
    next one's first waypoint during t^t and waits there. Blocks of `problem.block` samples are short
    enough that no AIR starts two tool-paths in one, so a block needs at most two windows' rows."""
    n, n_paths, block, n_blocks = problem.n_airs, problem.n_paths, problem.block, problem.n_blocks
    n_samples = block * n_blocks
    dtype = problem.lengths.dtype
    dt = problem.dt
    # pos_of[i, r]: the position of part 1 holding AIR i's r-th tool-path (padding: position 0).
    pos_of = jnp.zeros((n, n_paths + 1), jnp.int32).at[sched.air, sched.rank].set(jnp.arange(n_paths, dtype=jnp.int32))
    has_rank = jnp.arange(n_paths + 1)[None, :] < sched.n_tasks[:, None]  # [n, N + 1]
    k_rank = chrom.perm[pos_of]
    first_sample = jnp.ceil(sched.start / dt).astype(jnp.int32)  # the first sample with tau >= start
    j0_rank = jnp.where(has_rank, first_sample[pos_of], jnp.iinfo(jnp.int32).max)

    # Row 0: before the first start (waiting at the first waypoint); row r + 1: window r.
    first_wp = problem.waypoints[:, 0]
    last_wp = problem.waypoints[:, -1]  # padding repeats the last waypoint
    finish_rank = jnp.where(has_rank, sched.finish[pos_of], jnp.inf)
    nxt = first_wp[k_rank[:, jnp.minimum(jnp.arange(1, n_paths + 2), n_paths)]]  # [n, N + 1, 3]
    rows = jnp.concatenate(
        [
            jnp.concatenate([jnp.full((n, 1, 1), -jnp.inf, dtype), finish_rank[..., None]], axis=1),
            jnp.concatenate([first_wp[k_rank[:, :1]], last_wp[k_rank]], axis=1),
            jnp.concatenate([first_wp[k_rank[:, :1]], nxt], axis=1),
        ],
        axis=-1,
    )

    # The window at each block's first sample: a cumulative count of starts per block.
    q = jnp.minimum((first_sample + block - 1) // block, n_blocks)
    per_block = jnp.zeros((n, n_blocks + 1), jnp.int32).at[sched.air, q].add(1)
    window = jnp.cumsum(per_block[:, :n_blocks], axis=1) - 1
    j_next = jnp.take_along_axis(j0_rank, jnp.minimum(window + 1, n_paths), axis=1)
    first_row = jnp.take_along_axis(rows, (window + 1)[..., None], axis=1)
    second_row = jnp.take_along_axis(rows, jnp.minimum(window + 2, n_paths + 1)[..., None], axis=1)

    # Laying samples, per tool-path: tau in [start, finish], at arc length v (tau - start).
    k = chrom.perm
    js = first_sample[:, None] + jnp.arange(problem.laying_samples, dtype=jnp.int32)[None, :]  # [N, L]
    tau = js.astype(dtype) * dt
    speed = problem.speed[sched.air][:, None]
    arc = jnp.clip(speed * (tau - sched.start[:, None]), 0.0, problem.lengths[k][:, None])
    # On the polyline: the segment that holds the arc (padded segments hold the full length: never
    # below it), then a blend of its two waypoints.
    cum = problem.cumlen[k]  # [N, M]
    seg = jnp.minimum(jnp.sum(cum[:, None, 1:-1] <= arc[..., None], axis=-1), cum.shape[1] - 2)  # [N, L]
    c0 = jnp.take_along_axis(cum, seg, axis=1)
    w = jnp.clip((arc - c0) * jnp.take_along_axis(problem.inv_seglen[k], seg, axis=1), 0.0, 1.0)
    a = jnp.take_along_axis(problem.waypoints[k], seg[..., None], axis=1)
    d = jnp.take_along_axis(problem.seg_vectors[k], seg[..., None], axis=1)
    laid = a + w[..., None] * d
    # Onto the grid, once (samples past it and samples not laid go to a last, unread one).
    laid_at = jnp.where((tau <= sched.finish[:, None]) & (js < n_samples), js, n_samples)
    air = jnp.broadcast_to(sched.air[:, None], laid_at.shape)
    on_grid = jnp.zeros((3, n, n_samples + 1), dtype).at[:, air, laid_at].set(jnp.moveaxis(laid, -1, 0))
    last_finish = jnp.max(jnp.where(has_rank, finish_rank, -jnp.inf), axis=1)
    return _Windows(first_row, second_row, j_next, on_grid, last_finish)


def _chunk_positions(
    problem: AllocationProblem, sched: Schedule, w: _Windows, chunk: jax.Array
) -> tuple[list[list[jax.Array]], list[jax.Array]]:
    """Positions and activity at samples chunk * S .. chunk * S + S - 1, as [blocks, samples] arrays:
    pos[i][c] for AIR i and coordinate c, active[i]. One array per AIR and coordinate, so that a
    caller's reduction fuses with their making and nothing per sample is stored."""
    block, per_chunk = problem.block, problem.chunk_blocks
    size = block * per_chunk
    dtype = problem.lengths.dtype
    first_block = chunk * per_chunk
    cut = lambda x: jax.lax.dynamic_slice_in_dim(x, first_block, per_chunk)[:, None]  # noqa: E731  [c, 1]
    j = first_block * block + jnp.arange(size, dtype=jnp.int32).reshape(per_chunk, block)
    tau = j.astype(dtype) * problem.dt
    pos, active = [], []
    for i in range(problem.n_airs):
        second = j >= cut(w.j_next[i])  # past the block's one start

        def field(r, i=i, second=second):
            return jnp.where(second, cut(w.second_row[i, :, r]), cut(w.first_row[i, :, r]))

        f = field(0)
        t = problem.transition[i]
        frac = jnp.where(t > 0, jnp.clip((tau - f) / jnp.where(t > 0, t, 1.0), 0.0, 1.0), 1.0)
        laying = tau <= f  # the window's tool-path is not finished
        coords = []
        for c in range(3):
            since, until = field(1 + c), field(4 + c)  # the last waypoint, the next first one
            laid = jax.lax.dynamic_slice_in_dim(w.laid[c, i], chunk * size, size).reshape(per_chunk, block)
            coords.append(jnp.where(laying, laid, since + frac * (until - since)))
        pos.append(coords)
        active.append((sched.n_tasks[i] > 0) & (tau <= w.last_finish[i]))
    return pos, active


def distance_terms(problem: AllocationProblem, chrom: Chromosome, sched: Schedule) -> tuple[jax.Array, jax.Array]:
    """(f_d, f_r): the smallest distance between two unfinished AIRs on the grid (the waypoints'
    bounding-box diagonal when no two AIRs ever work at once), and the summed distance of each
    unfinished AIR to its base.

    The grid is walked in chunks of `problem.chunk_blocks` blocks until the last sample that counts: a
    while loop whose trip count adapts to the schedule (under vmap, to the population's longest). For
    f_d alone that is the second-last AIR's finish: after it at most one AIR works, and f_d pairs them."""
    w = _windows(problem, chrom, sched)
    size = problem.block * problem.chunk_blocks
    if problem.fixed_bases or problem.n_airs < 2:
        end = jnp.max(w.last_finish)
    else:
        end = jnp.sort(w.last_finish)[-2]
    end_sample = jnp.floor(end / problem.dt).astype(jnp.int32)
    n_chunks = jnp.minimum(end_sample // size + 1, problem.n_blocks // problem.chunk_blocks)
    dtype = problem.lengths.dtype

    def body(carry):
        chunk, best, reach = carry
        pos, active = _chunk_positions(problem, sched, w, chunk)
        for i in range(problem.n_airs):
            for j in range(i + 1, problem.n_airs):
                d2 = sum((pos[i][c] - pos[j][c]) ** 2 for c in range(3))  # squared: one square root at the end
                best = jnp.minimum(best, jnp.min(jnp.where(active[i] & active[j], d2, jnp.inf)))
        if problem.fixed_bases:
            for i in range(problem.n_airs):
                to_base = jnp.sqrt(sum((pos[i][c] - problem.base[i, c]) ** 2 for c in range(3)))
                reach = reach + jnp.sum(jnp.where(active[i], to_base, 0.0))
        return chunk + 1, best, reach

    init = (jnp.int32(0), jnp.asarray(jnp.inf, dtype), jnp.asarray(0.0, dtype))
    _, best, reach = jax.lax.while_loop(lambda c: c[0] < n_chunks, body, init)
    return jnp.where(jnp.isfinite(best), jnp.sqrt(best), problem.bbox_diagonal), reach


def end_effector_positions(
    problem: AllocationProblem, chrom: Chromosome, sched: Schedule
) -> tuple[jax.Array, jax.Array]:
    """([n, G', 3] positions, [n, G'] bool: the AIR has not finished) on the whole grid, G' >= n_grid
    (for plots and tests; the objectives walk the grid in chunks instead). A finished AIR's positions
    mean nothing (it is retreated)."""
    w = _windows(problem, chrom, sched)
    pos, active = [], []
    for c in range(problem.n_blocks // problem.chunk_blocks):
        p, a = _chunk_positions(problem, sched, w, jnp.int32(c))
        pos.append(jnp.stack([jnp.stack(q, -1).reshape(-1, 3) for q in p]))
        active.append(jnp.stack([x.reshape(-1) for x in a]))
    return jnp.concatenate(pos, axis=1), jnp.concatenate(active, axis=1)


def objective_values(problem: AllocationProblem, chrom: Chromosome, names: tuple[str, ...]) -> dict[str, jax.Array]:
    """The named objectives in their own sense (min_distance as a distance, larger is better)."""
    sched = schedule(problem, chrom)
    out = {}
    if "makespan" in names:
        out["makespan"] = makespan(sched)
    if "consecutive_distance" in names:
        out["consecutive_distance"] = consecutive_distance(problem, chrom, sched)
    if "min_distance" in names or "reachability" in names:
        f_d, f_r = distance_terms(problem, chrom, sched)
        if "min_distance" in names:
            out["min_distance"] = f_d
        if "reachability" in names:
            if not problem.fixed_bases:
                raise ValueError("reachability needs fixed bases")
            out["reachability"] = f_r
    return out


def evaluate(problem: AllocationProblem, chrom: Chromosome, names: tuple[str, ...]) -> jax.Array:
    """[len(names)] all minimised: min_distance negated."""
    values = objective_values(problem, chrom, names)
    return jnp.stack([SIGN[name] * values[name] for name in names])


def reach_violation(problem: AllocationProblem, chrom: Chromosome) -> jax.Array:
    """[] int32: how many tool-paths the chromosome gives to an AIR that may not lay them."""
    air = air_of_position(chrom.counts, problem.layer_sizes)
    return jnp.sum(~problem.reachable[air, chrom.perm])
