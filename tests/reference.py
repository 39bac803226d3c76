"""Independent references for the tests, written without fpjax's code: plain Python and numpy."""

import numpy as np


def point_segment_distance(x, a, b):
    ab = b - a
    length2 = float(ab @ ab)
    if length2 == 0.0:
        return float(np.linalg.norm(x - a))
    t = min(1.0, max(0.0, float((x - a) @ ab) / length2))
    return float(np.linalg.norm(x - (a + t * ab)))


def segment_distance(p0, p1, q0, q1):
    """Min over the unit square of |p(s) - q(t)|: an interior critical point or a boundary edge."""
    best = min(
        point_segment_distance(p0, q0, q1),
        point_segment_distance(p1, q0, q1),
        point_segment_distance(q0, p0, p1),
        point_segment_distance(q1, p0, p1),
    )
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = np.array([[d1 @ d1, -(d1 @ d2)], [d1 @ d2, -(d2 @ d2)]])
    if abs(np.linalg.det(a)) > 1e-12:
        s, t = np.linalg.solve(a, [-(d1 @ r), -(d2 @ r)])
        if 0.0 <= s <= 1.0 and 0.0 <= t <= 1.0:
            best = min(best, float(np.linalg.norm(p0 + s * d1 - q0 - t * d2)))
    return best


def polyline_distance(p, q):
    return min(segment_distance(p[i], p[i + 1], q[j], q[j + 1]) for i in range(len(p) - 1) for j in range(len(q) - 1))


def prerequisites(layers, tow_widths):
    """layers: list of lists of [K, 3] arrays; tow_widths: one per tool-path, flat. Returns the set of
    (k, j) pairs, flat indices, such that j must be laid before k."""
    flat = [(z, wp) for z, layer in enumerate(layers) for wp in layer]
    out = set()
    for k, (zk, pk) in enumerate(flat):
        for j, (zj, pj) in enumerate(flat):
            if zj < zk and polyline_distance(pk, pj) < (tow_widths[k] + tow_widths[j]) / 2:
                out.add((k, j))
    return out
