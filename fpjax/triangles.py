"""Exact distances from points to a triangle surface (plain numpy and scipy's k-d trees).

`closest_points` is Ericson's closest point on a triangle (Real-Time Collision Detection, 5.1.5),
vectorised over pairs. `Surface` answers "how far is each point from the surface" exactly, fast enough
for every sphere of every pose of a plan: a k-d tree of the vertices gives each point an upper bound
(its nearest vertex) and a lower bound (that minus the longest edge), and only the points whose lower
bound could make them a violation or the closest of all are measured against the triangles near them.
A watertight surface is a solid: a point inside it counts as negative distance.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Triangles are split until no edge is longer than this (the same surface, finer): the lower bound of
# a point's distance is its nearest vertex's distance minus the longest edge.
MAX_EDGE = 0.05  # m
_CHUNK = 200_000  # point-triangle pairs measured at once
POINTS_AT_ONCE = 256  # points whose candidate triangles are gathered at once


def closest_points(p: np.ndarray, a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """[..., 3]: the point of triangle (a, b, c) nearest to p, every argument [..., 3] (broadcast).
    A degenerate triangle (a segment or a point) gives the nearest point of that segment or point."""
    p, a, b, c = np.broadcast_arrays(*(np.asarray(v, dtype=np.float64) for v in (p, a, b, c)))
    dot = lambda u, v: np.sum(u * v, axis=-1)  # noqa: E731
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = dot(ab, ap), dot(ac, ap)
    bp = p - b
    d3, d4 = dot(ab, bp), dot(ac, bp)
    cp = p - c
    d5, d6 = dot(ab, cp), dot(ac, cp)
    va, vb, vc = d3 * d6 - d5 * d4, d5 * d2 - d1 * d6, d1 * d4 - d3 * d2

    def ratio(num, den):
        return np.where(den != 0, num / np.where(den != 0, den, 1.0), 0.0)

    # Ericson tests a, b, edge ab, c, edge ac, edge bc, then the face, and the first that holds wins:
    # here the face is the default and the others overwrite it in the reverse order.
    denom = va + vb + vc
    v, w = ratio(vb, denom), ratio(vc, denom)
    out = a + v[..., None] * ab + w[..., None] * ac
    regions = [
        ((va <= 0) & (d4 - d3 >= 0) & (d5 - d6 >= 0), b, c - b, ratio(d4 - d3, (d4 - d3) + (d5 - d6))),  # edge bc
        ((vb <= 0) & (d2 >= 0) & (d6 <= 0), a, ac, ratio(d2, d2 - d6)),  # edge ac
        ((d6 >= 0) & (d5 <= d6), c, 0.0 * ac, np.zeros_like(d1)),  # vertex c
        ((vc <= 0) & (d1 >= 0) & (d3 <= 0), a, ab, ratio(d1, d1 - d3)),  # edge ab
        ((d3 >= 0) & (d4 <= d3), b, 0.0 * ab, np.zeros_like(d1)),  # vertex b
        ((d1 <= 0) & (d2 <= 0), a, 0.0 * ab, np.zeros_like(d1)),  # vertex a
    ]
    for mask, origin, edge, t in regions:
        out = np.where(mask[..., None], origin + t[..., None] * edge, out)
    # A degenerate triangle (its corners on a line, or some of them one point) is its longest edge, where
    # the regions above are undefined (0 / 0): the nearest point of its three edges.
    n2 = np.sum(np.cross(ab, ac) ** 2, axis=-1)
    flat = n2 <= 1e-20 * dot(ab, ab) * dot(ac, ac)
    if np.any(flat):
        edges = [_on_segment(p, u, v) for u, v in ((a, b), (b, c), (c, a))]
        dist = np.stack([np.sum((e - p) ** 2, axis=-1) for e in edges])
        best = np.choose(np.argmin(dist, axis=0)[..., None], edges)
        out = np.where(flat[..., None], best, out)
    return out


def _on_segment(p, u, v):
    """[..., 3]: the point of segment u-v nearest to p."""
    d = v - u
    t = np.clip(np.sum((p - u) * d, axis=-1) / np.maximum(np.sum(d * d, axis=-1), 1e-300), 0.0, 1.0)
    return u + t[..., None] * d


def _split(triangles: np.ndarray, max_edge: float) -> np.ndarray:
    """The same surface with every edge at most `max_edge` (each long triangle split in four at its
    edges' midpoints, repeatedly)."""
    out = []
    todo = triangles
    while len(todo):
        edges = np.linalg.norm(todo - np.roll(todo, -1, axis=1), axis=-1).max(axis=1)
        short = edges <= max_edge
        out.append(todo[short])
        long = todo[~short]
        a, b, c = long[:, 0], long[:, 1], long[:, 2]
        ab, bc, ca = (a + b) / 2, (b + c) / 2, (c + a) / 2
        todo = np.concatenate(
            [np.stack(t, axis=1) for t in ((a, ab, ca), (ab, b, bc), (ca, bc, c), (ab, bc, ca))]
        ).reshape(-1, 3, 3)
    return np.concatenate(out) if out else np.zeros((0, 3, 3))


class Surface:
    """A triangle surface [F, 3, 3] (m); `solid`: a watertight one whose inside counts as negative
    distance (`mesh`, a trimesh.Trimesh of it, answers which points are inside)."""

    def __init__(self, triangles: np.ndarray, mesh=None, max_edge: float = MAX_EDGE):
        triangles = np.asarray(triangles, dtype=np.float64).reshape(-1, 3, 3)
        if len(triangles) == 0:
            raise ValueError("a surface needs at least one triangle")
        self.mesh = mesh if mesh is not None and mesh.is_watertight else None
        self.triangles = _split(triangles, max_edge)
        self.vertices = np.unique(self.triangles.reshape(-1, 3), axis=0)
        self.longest_edge = float(np.linalg.norm(self.triangles - np.roll(self.triangles, -1, axis=1), axis=-1).max())
        self.centroids = self.triangles.mean(axis=1)
        self.reach = float(np.linalg.norm(self.triangles - self.centroids[:, None], axis=-1).max())
        self._vertex_tree = cKDTree(self.vertices)
        self._centroid_tree = cKDTree(self.centroids)

    @property
    def solid(self) -> bool:
        return self.mesh is not None

    @staticmethod
    def from_mesh(mesh) -> Surface:
        """A trimesh.Trimesh's triangles (a watertight one is a solid)."""
        return Surface(np.asarray(mesh.triangles), mesh)

    def distances(self, points: np.ndarray) -> np.ndarray:
        """[P]: the exact distance from each point [P, 3] to the surface (negative inside a solid)."""
        return self.clearances(points, np.zeros(len(points)), exact_all=True)

    def clearances(
        self, points: np.ndarray, radii: np.ndarray, exact_all: bool = False, below: float | None = None
    ) -> np.ndarray:
        """[P]: distance from each point [P, 3] to the surface minus its radius [P], exact wherever it
        is negative and at the smallest one; elsewhere (points certainly clear, and farther than the
        closest one) a lower bound that is still above both. `exact_all`: exact everywhere. `below` (m):
        [P] min(clearance, below) instead, exact: only what lies below it is measured (far fewer points
        near the surface than near the closest one)."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        radii = np.asarray(radii, dtype=np.float64).reshape(-1)
        if below is not None and not exact_all:
            return self._below(points, radii, float(below))
        nearest, _ = self._vertex_tree.query(points)
        upper = nearest - radii
        lower = upper - self.longest_edge
        inside = np.zeros(len(points), bool)
        if self.solid:
            box = np.all((points >= self.mesh.bounds[0]) & (points <= self.mesh.bounds[1]), axis=1)
            if box.any():
                inside[box] = self.mesh.contains(points[box])
        need = inside | (lower <= max(0.0, float(upper.min()) if len(upper) else 0.0))
        if exact_all:
            need[:] = True
        out = lower.copy()
        idx = np.flatnonzero(need)
        if len(idx):
            exact = self._exact(points[idx], nearest[idx])
            out[idx] = np.where(inside[idx], -exact, exact) - radii[idx]
        return out

    def _below(self, points: np.ndarray, radii: np.ndarray, below: float) -> np.ndarray:
        """`clearances(points, radii, below=below)`: a point with no vertex within below + its radius +
        the longest edge is at least `below` clear, and the k-d tree stops looking there."""
        out = np.full(len(points), below)
        if not len(points):
            return out
        reach = below + float(radii.max()) + self.longest_edge
        nearest, _ = self._vertex_tree.query(points, distance_upper_bound=max(reach, 0.0))
        inside = np.zeros(len(points), bool)
        if self.solid:
            box = np.all((points >= self.mesh.bounds[0]) & (points <= self.mesh.bounds[1]), axis=1)
            if box.any():
                inside[box] = self.mesh.contains(points[box])
        near = np.isfinite(nearest)
        need = inside | (near & (nearest - radii - self.longest_edge < below))
        idx = np.flatnonzero(need)
        if len(idx):
            bound = nearest[idx]
            deep = ~near[idx]  # inside a solid, with no vertex within reach: its nearest one bounds it
            if deep.any():
                bound[deep] = self._vertex_tree.query(points[idx[deep]])[0]
            exact = self._exact(points[idx], bound)
            out[idx] = np.minimum(np.where(inside[idx], -exact, exact) - radii[idx], below)
        return out

    def _exact(self, points: np.ndarray, bound: np.ndarray) -> np.ndarray:
        """[K]: the distance from each point to its nearest triangle, which lies within `bound` [K]
        (POINTS_AT_ONCE points at a time: a point deep inside a solid has many triangles within its bound)."""
        if len(points) > POINTS_AT_ONCE:
            return np.concatenate(
                [
                    self._exact(points[i : i + POINTS_AT_ONCE], bound[i : i + POINTS_AT_ONCE])
                    for i in range(0, len(points), POINTS_AT_ONCE)
                ]
            )
        groups = self._centroid_tree.query_ball_point(points, bound + self.reach + 1e-12)
        rows = np.repeat(np.arange(len(points)), [len(g) for g in groups])
        faces = np.concatenate([np.asarray(g, dtype=np.int64) for g in groups]) if len(rows) else np.zeros(0, int)
        best = np.asarray(bound, dtype=np.float64).copy()
        for start in range(0, len(rows), _CHUNK):
            r, f = rows[start : start + _CHUNK], faces[start : start + _CHUNK]
            t = self.triangles[f]
            d = np.linalg.norm(points[r] - closest_points(points[r], t[:, 0], t[:, 1], t[:, 2]), axis=-1)
            np.minimum.at(best, r, d)
        return best
