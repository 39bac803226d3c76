"""The steps of Stage 2 from an allocation (MODEL.md): when each AIR reaches each of its waypoints.

The schedule is Stage 1's own simulation (`fpjax.allocation.schedule`, in float64) of the sequences,
so Stage 2 never disagrees with the allocation about a start time. Stage 2 may add waits (s) before
tool-paths' starts (docs/model.md, "Waits"): the schedule is then simulated again with each wait added
after MODEL.md's max(ready, release), which shifts that tool-path, the AIR's later ones and whatever
waits for them. Waypoint m of tool-path k is reached at start_k + (arc length to m) / v_i; the steps are
the sorted union of those times (times closer than `TIME_RESOLUTION` are one step).
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from fpjax.allocation.problem import build_problem
from fpjax.allocation.schedule import schedule
from fpjax.allocation.sequences import chromosome_of
from fpjax.config import AIRSpec
from fpjax.geometry import arc_lengths
from fpjax.instance import Instance

TIME_RESOLUTION = 1e-6  # s


@dataclass(frozen=True)
class Visit:
    air: int
    path: int  # tool-path index in the instance
    waypoint: int  # m
    first: bool  # m == 0: the base may be re-placed
    last: bool


@dataclass(frozen=True)
class Timeline:
    start: np.ndarray  # [N] s, per tool-path
    finish: np.ndarray  # [N] s
    air_of: np.ndarray  # [N] int
    times: np.ndarray  # [T] s: the steps
    visits: tuple[tuple[Visit, ...], ...]  # per step: the active AIRs' waypoints, by AIR
    sequences: tuple[tuple[int, ...], ...]  # per AIR: tool-path indices in order


def build_timeline(
    instance: Instance, airs: tuple[AIRSpec, ...], sequences: list[list[str]], waits: dict[int, float] | None = None
) -> Timeline:
    """The steps of `sequences` (per AIR, tool-path ids in order); `waits` {tool-path index: s > 0}."""
    problem = build_problem(instance, airs, dtype=jnp.float64)
    chrom = chromosome_of(instance, sequences)
    sched = schedule(problem, chrom)
    perm = np.asarray(chrom.perm)
    n = instance.n_paths
    start, finish, air_of = np.zeros(n), np.zeros(n), np.zeros(n, int)
    start[perm], finish[perm], air_of[perm] = np.asarray(sched.start), np.asarray(sched.finish), np.asarray(sched.air)
    if waits:
        start, finish = shifted(problem, perm, air_of, waits)
    seqs = tuple(tuple(instance.index[p] for p in seq) for seq in sequences)
    events = []  # (time, air, path, m, count)
    for i, seq in enumerate(seqs):
        for k in seq:
            m_count = int(instance.waypoint_mask[k].sum())
            w = instance.waypoints[k, :m_count]
            arc = arc_lengths(w)
            for m in range(m_count):
                events.append((start[k] + arc[m] / airs[i].speed, i, k, m, m_count))
    events.sort(key=lambda e: (e[0], e[1]))
    times, visits = [], []
    for t, i, k, m, count in events:
        visit = Visit(i, k, m, m == 0, m == count - 1)
        if times and t - times[-1] < TIME_RESOLUTION and all(v.air != i for v in visits[-1]):
            visits[-1].append(visit)
        else:
            times.append(t)
            visits.append([visit])
    return Timeline(start, finish, air_of, np.array(times), tuple(tuple(v) for v in visits), seqs)


def shifted(problem, perm, air_of, waits: dict[int, float]):
    """Start and finish times [N] (s, per tool-path index) of Stage 1's schedule with `waits` {k: s} added
    after each max(ready, release): the same float64 operations as `fpjax.allocation.schedule`, in its
    order (part 1's positions `perm`), so that with no waits it gives that schedule's numbers bit for bit."""
    lengths, speed = np.asarray(problem.lengths), np.asarray(problem.speed)
    transition, prereq = np.asarray(problem.transition), np.asarray(problem.prereq_idx)
    finish = np.zeros(len(perm) + 1)  # slot N: no prerequisite
    start = np.zeros(len(perm))
    free = np.zeros(len(speed))
    for k in perm:
        a = air_of[k]
        start[k] = max(free[a] + transition[a], np.max(finish[prereq[k]])) + waits.get(int(k), 0.0)
        finish[k] = start[k] + lengths[k] / speed[a]
        free[a] = finish[k]
    return start, finish[:-1]
