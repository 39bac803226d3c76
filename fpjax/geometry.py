"""Polyline geometry shared by the Instance, the built-in parts and the mesh slicer (plain numpy).

Everything here works on ragged data one tool-path at a time, or on padded arrays where a padded
waypoint repeats the path's last one (so a padded segment has zero length and changes no minimum).
"""

from __future__ import annotations

import numpy as np

# Relative slack when turning a length into a segment count, so that 0.32 / 0.08 counts 4, not 5.
_COUNT_TOL = 1e-6


def polyline_length(points: np.ndarray) -> float:
    """Sum of the segment lengths of a polyline [K, 3]."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """[K]: the arc length from the first vertex of a polyline [K, 3] to each vertex."""
    seg = np.linalg.norm(np.diff(np.asarray(points, dtype=np.float64), axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def points_along(points: np.ndarray, arcs) -> np.ndarray:
    """[..., 3]: the points at arc lengths `arcs` along a polyline [K, 3] (clamped to its ends)."""
    points = np.asarray(points, dtype=np.float64)
    arc = arc_lengths(points)
    return np.stack([np.interp(arcs, arc, points[:, c]) for c in range(points.shape[1])], axis=-1)


def segments_for_spacing(length: float, spacing: float) -> int:
    """Fewest equal segments no longer than `spacing` (at least one)."""
    return max(1, int(np.ceil(length / spacing - _COUNT_TOL)))


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Equally spaced points along a polyline [K, 3], both ends kept, spacing at most `spacing`.

    The spacing is the curve's arc length divided by the fewest segments that keep it at most
    `spacing`: the whole curve is laid, and the discretisation is never coarser than asked.
    """
    length = arc_lengths(points)[-1]
    return points_along(points, np.linspace(0.0, length, segments_for_spacing(length, spacing) + 1))


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Minimum distance between 3-D segments p0-p1 and q0-q1, broadcast over leading axes [..., 3].

    Closest points by clamped parameters (Ericson, Real-Time Collision Detection, 5.1.9), with the
    degenerate cases (a segment that is a point, parallel segments) handled without division by zero.
    """
    d1 = p1 - p0
    d2 = q1 - q0
    r = p0 - q0
    a = np.sum(d1 * d1, axis=-1)
    e = np.sum(d2 * d2, axis=-1)
    f = np.sum(d2 * r, axis=-1)
    c = np.sum(d1 * r, axis=-1)
    b = np.sum(d1 * d2, axis=-1)
    eps = 1e-18  # relative threshold of the parallel test
    # A segment counts as a point only when shorter than 1e-15 m: treating a longer one as its first end
    # would be wrong by up to its length (hypothesis found 1e-9 m against a 1e-9 m segment).
    a_ok = a > 1e-30
    e_ok = e > 1e-30
    safe_a = np.where(a_ok, a, 1.0)
    safe_e = np.where(e_ok, e, 1.0)
    denom = a * e - b * b
    # Parallel (or degenerate) segments: any s works; take s = 0 and let the clamping below fix t.
    s_general = np.where(denom > eps * np.maximum(a * e, eps), (b * f - c * e) / np.where(denom > 0, denom, 1.0), 0.0)
    s = np.where(a_ok, np.clip(s_general, 0.0, 1.0), 0.0)
    s = np.where(a_ok & ~e_ok, np.clip(-c / safe_a, 0.0, 1.0), s)
    t = np.where(e_ok, (b * s + f) / safe_e, 0.0)
    # t outside [0, 1]: clamp it and recompute s for that end of q.
    s = np.where(e_ok & a_ok & (t < 0.0), np.clip(-c / safe_a, 0.0, 1.0), s)
    s = np.where(e_ok & a_ok & (t > 1.0), np.clip((b - c) / safe_a, 0.0, 1.0), s)
    t = np.clip(t, 0.0, 1.0)
    t = np.where(e_ok & ~a_ok, np.clip(f / safe_e, 0.0, 1.0), t)
    closest_p = p0 + s[..., None] * d1
    closest_q = q0 + t[..., None] * d2
    general = np.linalg.norm(closest_p - closest_q, axis=-1)
    # Nearly parallel segments lose digits in s (hypothesis: two meeting at an end, 1e-7 rad apart, read
    # 2.7e-9 m apart); every end's distance to the other segment is exact there, and never below the minimum.
    ends = [_point_segment(p0, q0, d2, e), _point_segment(p1, q0, d2, e)]
    ends += [_point_segment(q0, p0, d1, a), _point_segment(q1, p0, d1, a)]
    return np.minimum(general, np.minimum.reduce(ends))


def _point_segment(x, a, d, length2):
    """[...]: distance from points x to segments a + t d, t in [0, 1] (length2 = |d|^2, 0 for a point)."""
    t = np.clip(np.sum((x - a) * d, axis=-1) / np.where(length2 > 0, length2, 1.0), 0.0, 1.0)
    return np.linalg.norm(x - (a + t[..., None] * d), axis=-1)


def polyline_distance(p: np.ndarray, q: np.ndarray) -> float:
    """Minimum distance between two polylines [K, 3] and [L, 3] (segment to segment)."""
    d = segment_distance(p[:-1, None], p[1:, None], q[None, :-1], q[None, 1:])
    return float(d.min())
