"""The allocation problem as device arrays: what the schedule and the objectives read, built once."""

from __future__ import annotations

from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.config import AIRSpec
from fpjax.instance import Instance


@dataclass(frozen=True)
class AllocationProblem:
    """Static sizes (Python ints) as pytree metadata, arrays as leaves; one compile serves every
    problem with the same sizes."""

    # static
    layer_sizes: tuple[int, ...]
    n_airs: int
    n_grid: int  # time samples tau_j = j dt, enough for any schedule (see `grid_size`)
    block: int  # samples per block: no AIR starts two tool-paths within one block
    chunk_blocks: int  # blocks per chunk of the grid walked at once (the grid holds whole chunks)
    laying_samples: int  # the most samples that fall within one tool-path's laying
    fixed_bases: bool
    # arrays
    lengths: jax.Array  # [N] m
    prereq_idx: jax.Array  # [N, P] int32: prerequisites of each tool-path, padded with N (a zero finish)
    hausdorff: jax.Array  # [N, N] m: symmetric Hausdorff distance of the waypoint sets
    cumlen: jax.Array  # [N, M] m: arc length at each waypoint (padding: the tool-path's length)
    inv_seglen: jax.Array  # [N, M - 1] 1/m: inverse segment lengths (0 for zero-length padding)
    seg_vectors: jax.Array  # [N, M - 1, 3] m: w[m + 1] - w[m]
    waypoints: jax.Array  # [N, M, 3]
    centroids: jax.Array  # [N, 3]: mean of each tool-path's waypoints (for spatial seeds)
    speed: jax.Array  # [n] m/s
    transition: jax.Array  # [n] s
    idle_weight: jax.Array  # [n]
    base: jax.Array  # [n, 3] fixed base positions (zeros for mobile AIRs)
    reachable: jax.Array  # [n, N] bool: AIR i may lay tool-path k (a fixed base: within its arm's reach)
    dt: jax.Array  # [] s: the time grid's step
    bbox_diagonal: jax.Array  # [] m: f_d when no two AIRs ever work at once

    @property
    def n_paths(self) -> int:
        return sum(self.layer_sizes)

    @property
    def n_blocks(self) -> int:
        """Blocks in the grid: whole chunks covering n_grid samples."""
        per_chunk = self.block * self.chunk_blocks
        return -(-self.n_grid // per_chunk) * self.chunk_blocks


jax.tree_util.register_dataclass(
    AllocationProblem,
    data_fields=[
        "lengths",
        "prereq_idx",
        "hausdorff",
        "cumlen",
        "inv_seglen",
        "seg_vectors",
        "waypoints",
        "centroids",
        "speed",
        "transition",
        "idle_weight",
        "base",
        "reachable",
        "dt",
        "bbox_diagonal",
    ],
    meta_fields=["layer_sizes", "n_airs", "n_grid", "block", "chunk_blocks", "laying_samples", "fixed_bases"],
)


CHUNK_SAMPLES = 512  # grid samples per chunk: a population's [n, 512, 3] floats stay in cache


def hausdorff_matrix(waypoints: np.ndarray, rows_per_chunk: int = 64) -> np.ndarray:
    """[N, N] symmetric Hausdorff distance between waypoint sets. Padding repeats a real waypoint, so
    the padded sets give the same distances."""
    n = len(waypoints)
    out = np.empty((n, n))
    for lo in range(0, n, rows_per_chunk):
        a = waypoints[lo : lo + rows_per_chunk]  # [C, M, 3]
        d = np.linalg.norm(a[:, None, :, None, :] - waypoints[None, :, None, :, :], axis=-1)  # [C, N, M, M]
        out[lo : lo + len(a)] = np.maximum(d.min(axis=3).max(axis=2), d.min(axis=2).max(axis=2))
    return out


def time_step(instance: Instance, airs: tuple[AIRSpec, ...]) -> float:
    """MODEL.md: the instance's `time_step`, else the median waypoint spacing over the fastest speed."""
    if instance.time_step is not None:
        return float(instance.time_step)
    return instance.median_spacing / max(a.speed for a in airs)


def serial_time_bound(instance: Instance, airs: tuple[AIRSpec, ...]) -> float:
    """No task of any schedule finishes later than sum_k (l_k / v_min + t_max): every finish is reached
    through a chain of distinct tasks, each adding at most its duration and one transition."""
    v_min = min(a.speed for a in airs)
    t_max = max(a.transition_time for a in airs)
    return float(np.sum(instance.lengths / v_min + t_max))


def grid_size(instance: Instance, airs: tuple[AIRSpec, ...]) -> int:
    """Samples j = 0 .. ceil(T_end / dt) for the largest possible T_end (plus one for rounding)."""
    return int(np.ceil(serial_time_bound(instance, airs) / time_step(instance, airs))) + 2


def block_size(instance: Instance, airs: tuple[AIRSpec, ...], cap: int = 32) -> int:
    """Samples per block such that no AIR starts twice in one: consecutive starts of one AIR are at least
    t_i^t + l_min / v_i apart (a 0.1 % margin absorbs rounding)."""
    gap = min(a.transition_time + float(instance.lengths.min()) / a.speed for a in airs)
    return int(max(1, min(cap, np.floor(gap / time_step(instance, airs) * 0.999))))


def laying_samples(instance: Instance, airs: tuple[AIRSpec, ...]) -> int:
    """The most grid samples within one laying: floor(l / (v dt)) + 1 (plus one for rounding)."""
    longest = float(instance.lengths.max()) / min(a.speed for a in airs)
    return int(np.floor(longest / time_step(instance, airs))) + 2


def prerequisite_index(instance: Instance) -> np.ndarray:
    """[N, P] int32: each tool-path's prerequisites, padded with N (a slot whose finish stays 0)."""
    n = instance.n_paths
    index = np.full((n, max(1, int(instance.prerequisites.sum(axis=1).max()))), n, dtype=np.int32)
    for k in range(n):
        js = np.flatnonzero(instance.prerequisites[k])
        index[k, : len(js)] = js
    return index


def build_problem(
    instance: Instance, airs: tuple[AIRSpec, ...], dtype=jnp.float32, reachable: np.ndarray | None = None
) -> AllocationProblem:
    """The arrays of Stage 1 for `instance` worked by `airs`; `reachable` [n, N] (default: all True) says
    which AIR may lay which tool-path, a constraint (nsga2's constrained domination)."""
    if not airs:
        raise ValueError("at least one AIR is needed")
    fixed = [not a.mobile for a in airs]
    if any(fixed) and not all(fixed):
        raise ValueError("mix of fixed and mobile bases: give every AIR a fixed base or none")
    n = instance.n_paths
    seg = instance.segment_lengths
    cumlen = np.concatenate([np.zeros((n, 1)), np.cumsum(seg, axis=1)], axis=1)
    inv_seglen = np.divide(1.0, seg, out=np.zeros_like(seg), where=seg > 0)
    pts = instance.waypoints[instance.waypoint_mask]
    f = lambda x: jnp.asarray(np.asarray(x, dtype=np.float64), dtype=dtype)  # noqa: E731
    return AllocationProblem(
        layer_sizes=instance.layer_sizes,
        n_airs=len(airs),
        n_grid=grid_size(instance, airs),
        block=(block := block_size(instance, airs)),
        chunk_blocks=max(1, CHUNK_SAMPLES // block),
        laying_samples=laying_samples(instance, airs),
        fixed_bases=all(fixed),
        lengths=f(instance.lengths),
        prereq_idx=jnp.asarray(prerequisite_index(instance)),
        hausdorff=f(hausdorff_matrix(instance.waypoints)),
        cumlen=f(cumlen),
        inv_seglen=f(inv_seglen),
        seg_vectors=f(np.diff(instance.waypoints, axis=1)),
        waypoints=f(instance.waypoints),
        centroids=f(np.array([instance.toolpath(k).waypoints.mean(axis=0) for k in range(n)])),
        speed=f([a.speed for a in airs]),
        transition=f([a.transition_time for a in airs]),
        idle_weight=f([a.idle_weight for a in airs]),
        base=f([a.position if a.position is not None else (0.0, 0.0, 0.0) for a in airs]),
        reachable=jnp.asarray(np.ones((len(airs), n), bool) if reachable is None else np.asarray(reachable, bool)),
        dt=f(time_step(instance, airs)),
        bbox_diagonal=f(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0))),
    )
