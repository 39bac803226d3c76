"""Stage 1's objectives in vectorised numpy, over a whole population: the peer our jitted evaluation is
measured against (benchmarks/stage1.py). Same encoding, same MODEL.md definitions."""

from __future__ import annotations

import numpy as np

from fpjax.allocation.problem import (
    block_size,
    grid_size,
    hausdorff_matrix,
    laying_samples,
    prerequisite_index,
    time_step,
)


class NumpyStage1:
    def __init__(self, instance, airs):
        self.inst = instance
        self.n = len(airs)
        self.sizes = instance.layer_sizes
        self.speed = np.array([a.speed for a in airs])
        self.trans = np.array([a.transition_time for a in airs])
        self.weight = np.array([a.idle_weight for a in airs])
        self.lengths = instance.lengths
        self.prereq_idx = prerequisite_index(instance)
        self.wp = instance.waypoints
        seg = instance.segment_lengths
        self.cum = np.concatenate([np.zeros((len(seg), 1)), np.cumsum(seg, axis=1)], axis=1)
        self.H = hausdorff_matrix(self.wp)
        self.dt = time_step(instance, airs)
        self.G = grid_size(instance, airs)
        self.block = block_size(instance, airs)
        self.n_blocks = -(-self.G // self.block)
        self.laying = laying_samples(instance, airs)
        self.inv = np.divide(1.0, seg, out=np.zeros_like(seg), where=seg > 0)
        pts = self.wp[instance.waypoint_mask]
        self.diag = float(np.linalg.norm(pts.max(0) - pts.min(0)))

    def air_of_position(self, counts):  # counts [P, n, Z] -> [P, N]
        out = []
        for z, size in enumerate(self.sizes):
            ends = np.cumsum(counts[:, :, z], axis=1)  # [P, n]
            out.append((np.arange(size)[None, :, None] >= ends[:, None, :]).sum(-1))
        return np.concatenate(out, axis=1)

    def evaluate(self, perm, counts):
        """perm [P, N], counts [P, n, Z] -> [P, 3] (makespan, -min_distance, consecutive_distance)."""
        P, N = perm.shape
        n = self.n
        air = self.air_of_position(counts)
        rows = np.arange(P)
        finish_of = np.zeros((P, N + 1))  # slot N stays 0: "no prerequisite"
        free = np.zeros((P, n))
        last = np.full((P, n), -1)
        count = np.zeros((P, n), int)
        start = np.zeros((P, N))
        finish = np.zeros((P, N))
        idle = np.zeros((P, N))
        rank = np.zeros((P, N), int)
        prev = np.full((P, N), -1)
        for p in range(N):  # positions in order (prerequisites are earlier)
            k = perm[:, p]
            a = air[:, p]
            release = finish_of[rows[:, None], self.prereq_idx[k]].max(axis=1)
            ready = free[rows, a] + self.trans[a]
            s = np.maximum(ready, release)
            f = s + self.lengths[k] / self.speed[a]
            start[:, p], finish[:, p], idle[:, p] = s, f, s - ready
            rank[:, p], prev[:, p] = count[rows, a], last[rows, a]
            finish_of[rows, k] = f
            free[rows, a] = f
            last[rows, a] = k
            count[rows, a] += 1
        work = self.lengths[perm] / self.speed[air] + self.trans[air] + self.weight[air] * idle
        t_i = np.stack([np.where(air == i, work, 0.0).sum(1) for i in range(n)], axis=1)
        makespan = t_i.max(1)
        consecutive = np.where(prev >= 0, self.H[np.maximum(prev, 0), perm], 0.0).sum(1)

        # Positions on the grid, with the same algorithm as fpjax (windows per block, laying samples per
        # tool-path scattered in), so that the comparison measures numpy against XLA, not two algorithms.
        B, nb = self.block, self.n_blocks
        S = B * nb
        pos_of = np.zeros((P, n, N + 1), int)
        pos_of[rows[:, None], air, rank] = np.arange(N)[None, :]
        has = np.arange(N + 1)[None, None, :] < count[:, :, None]
        k_rank = np.take_along_axis(np.broadcast_to(perm[:, None, :], (P, n, N)), np.minimum(pos_of, N - 1), axis=2)
        j0 = np.ceil(start / self.dt).astype(int)
        j0_rank = np.where(
            has,
            np.take_along_axis(np.broadcast_to(j0[:, None, :], (P, n, N)), np.minimum(pos_of, N - 1), axis=2),
            2**62,
        )
        f_rank = np.where(
            has,
            np.take_along_axis(np.broadcast_to(finish[:, None, :], (P, n, N)), np.minimum(pos_of, N - 1), axis=2),
            np.inf,
        )
        first_wp, last_wp = self.wp[:, 0], self.wp[:, -1]
        nxt = first_wp[k_rank[:, :, np.minimum(np.arange(1, N + 2), N)]]
        table = np.concatenate(
            [
                np.concatenate([np.full((P, n, 1, 1), -np.inf), f_rank[..., None]], axis=2),
                np.concatenate([first_wp[k_rank[:, :, :1]], last_wp[k_rank]], axis=2),
                np.concatenate([first_wp[k_rank[:, :, :1]], nxt], axis=2),
            ],
            axis=-1,
        )  # [P, n, N + 2, 7]
        q = np.minimum((j0 + B - 1) // B, nb)
        per_block = np.zeros((P, n, nb + 1), int)
        np.add.at(per_block, (rows[:, None], air, q), 1)
        window = np.cumsum(per_block[:, :, :nb], axis=2) - 1
        j_next = np.take_along_axis(j0_rank, np.minimum(window + 1, N), axis=2)
        one = np.take_along_axis(table, (window + 1)[..., None], axis=2)
        two = np.take_along_axis(table, np.minimum(window + 2, N + 1)[..., None], axis=2)
        j = np.arange(S).reshape(nb, B)
        second = (j[None, None] >= j_next[..., None])[..., None]
        rowv = np.where(second, two[:, :, :, None, :], one[:, :, :, None, :]).reshape(P, n, S, 7)
        tau = np.arange(S) * self.dt
        t = self.trans[None, :, None]
        frac = np.where(t > 0, np.clip((tau - rowv[..., 0]) / np.where(t > 0, t, 1.0), 0, 1), 1.0)
        pos = rowv[..., 1:4] + frac[..., None] * (rowv[..., 4:7] - rowv[..., 1:4])
        # Laying samples per tool-path.
        L = self.laying
        js = j0[..., None] + np.arange(L)  # [P, N, L]
        ts = js * self.dt
        sp = self.speed[air][..., None]
        arc = np.clip(sp * (ts - start[..., None]), 0.0, self.lengths[perm][..., None])
        cum = self.cum[perm]  # [P, N, M]
        seg = np.minimum((cum[:, :, None, 1:-1] <= arc[..., None]).sum(-1), cum.shape[-1] - 2)
        c0 = np.take_along_axis(cum, seg, axis=2)
        inv = np.take_along_axis(self.inv[perm], seg, axis=2)
        w = np.clip((arc - c0) * inv, 0.0, 1.0)
        kk = perm[..., None]
        a_pt, b_pt = self.wp[kk, seg], self.wp[kk, seg + 1]
        laid = a_pt + w[..., None] * (b_pt - a_pt)
        valid = (ts <= finish[..., None]) & (js < S)
        pi, ni, li = np.nonzero(valid)
        pos[pi, air[pi, ni], js[pi, ni, li]] = laid[pi, ni, li]
        last_finish = np.max(np.where(has, f_rank, -np.inf), axis=2)
        active = (count[:, :, None] > 0) & (tau[None, None] <= last_finish[..., None])
        best = np.full(P, np.inf)
        for i in range(n):
            for h in range(i + 1, n):
                d = np.linalg.norm(pos[:, i] - pos[:, h], axis=-1)
                best = np.minimum(best, np.where(active[:, i] & active[:, h], d, np.inf).min(1))
        min_distance = np.where(np.isfinite(best), best, self.diag)
        return np.stack([makespan, -min_distance, consecutive], axis=1)
