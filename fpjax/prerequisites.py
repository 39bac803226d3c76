"""Prerequisites from geometry (MODEL.md): P' must be laid before P iff P' is in an earlier layer
and their tow bands touch, i.e. the polylines come closer than (b_P + b_P') / 2."""

from __future__ import annotations

import numpy as np

from fpjax.geometry import segment_distance

# Segment pairs evaluated per numpy call: bounds the temporary arrays to a few tens of MB.
_PAIRS_PER_CHUNK = 400_000


def path_distance_matrix(waypoints: np.ndarray, candidates: np.ndarray) -> np.ndarray:
    """Min segment-to-segment distance for each candidate pair (k, j) of padded paths.

    waypoints: [N, M, 3], padded by repeating each path's last waypoint.
    candidates: [C, 2] int pairs. Returns [C] distances.
    """
    seg_start = waypoints[:, :-1]  # [N, S, 3]
    seg_end = waypoints[:, 1:]
    n_seg = seg_start.shape[1]
    per_chunk = max(1, _PAIRS_PER_CHUNK // max(1, n_seg * n_seg))
    out = np.empty(len(candidates))
    for lo in range(0, len(candidates), per_chunk):
        k, j = candidates[lo : lo + per_chunk].T
        d = segment_distance(
            seg_start[k][:, :, None], seg_end[k][:, :, None], seg_start[j][:, None, :], seg_end[j][:, None, :]
        )
        out[lo : lo + per_chunk] = d.reshape(len(k), -1).min(axis=1)
    return out


def geometric_prerequisites(waypoints: np.ndarray, layer: np.ndarray, tow_widths: np.ndarray) -> np.ndarray:
    """[N, N] bool: entry [k, j] is True when tool-path j must be laid before tool-path k.

    Only pairs in earlier layers whose bounding boxes come within the touch distance are measured
    exactly, so large instances cost little more than their touching pairs.
    """
    n = len(layer)
    threshold = (tow_widths[:, None] + tow_widths[None, :]) / 2.0  # [N, N]
    lo = waypoints.min(axis=1)  # [N, 3]
    hi = waypoints.max(axis=1)
    gap = np.maximum(0.0, np.maximum(lo[:, None] - hi[None], lo[None] - hi[:, None]))  # [N, N, 3]
    box_distance = np.linalg.norm(gap, axis=-1)
    candidate = (layer[None, :] < layer[:, None]) & (box_distance < threshold)
    pairs = np.argwhere(candidate)
    result = np.zeros((n, n), dtype=bool)
    if len(pairs):
        dist = path_distance_matrix(waypoints, pairs)
        touching = dist < threshold[pairs[:, 0], pairs[:, 1]]
        result[pairs[touching, 0], pairs[touching, 1]] = True
    return result
