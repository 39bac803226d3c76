"""Clearance of spheres against a point cloud (the part's sampled surface, obstacles), with static shapes.

Two accelerations, both built once on the host:
- `DistanceField`: the exact distance to the nearest point at the nodes of a voxel grid (a k-d tree
  query), interpolated trilinearly: eight lookups a sphere, smooth, for the solver. The distance is
  1-Lipschitz, so the interpolant is within `field.error_bound` = h sqrt(3) of the truth (in practice
  far less); a solver that keeps clearances above that bound is certified clear.
- `PointGrid`: the points bucketed into cubic cells of side `cell`, padded to one count per cell; a
  query looks at the 3 x 3 x 3 cells around a centre, so it is exact up to distance `cell` (and
  reports `cell` beyond: a lower bound, so the sign is always right). Exact, but 27 cells of points a
  sphere: for checks, not for inner loops.
`brute_clearances` looks at every point. The plan validator uses a float64 k-d tree instead (exact).
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from dataclasses import dataclass

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.compile_cache import kept_array
from fpjax.kinematics.spheres import safe_norm

_FAR = 1e3  # m: padding points sit this far away (never the nearest)


@dataclass(frozen=True)
class PointGrid:
    """The first cell's corner, the cell size, and the points of each cell, padded with far-away points
    to one count K per cell: [nx, ny, nz, K, 3] (the grid's sizes are the table's static shape)."""

    corner: jax.Array  # [3]
    cell: jax.Array  # []
    points: jax.Array  # [nx, ny, nz, K, 3]

    @staticmethod
    def build(points, cell: float) -> PointGrid:
        """Bucket `points` [P, 3] into cells of side `cell` (at least the largest sphere radius plus the
        clearance range that must be exact); one empty cell of margin on every side."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if not cell > 0:
            raise ValueError(f"cell size must be positive, got {cell}")
        if len(pts) == 0:
            pts = np.full((1, 3), _FAR)  # nothing to hit
        corner = pts.min(axis=0) - cell
        dims = tuple(int(d) for d in np.floor((pts.max(axis=0) - corner) / cell).astype(int) + 2)
        idx = np.floor((pts - corner) / cell).astype(int)
        flat = np.ravel_multi_index(idx.T, dims)
        order = np.argsort(flat, kind="stable")
        flat, pts_sorted = flat[order], pts[order]
        counts = np.bincount(flat, minlength=int(np.prod(dims)))
        table = np.full((int(np.prod(dims)), int(counts.max()), 3), _FAR)
        slot = np.arange(len(flat)) - np.concatenate([[0], np.cumsum(counts)])[flat]
        table[flat, slot] = pts_sorted
        return PointGrid(jnp.asarray(corner), jnp.asarray(float(cell)), jnp.asarray(table.reshape(*dims, -1, 3)))

    def clearances(self, centers, radii):
        """[..., S]: distance from each centre [..., S, 3] to its nearest point, minus its radius."""
        dims = jnp.array(self.points.shape[:3])
        cell_idx = jnp.floor((centers - self.corner) / self.cell).astype(jnp.int32)  # [..., S, 3]
        offsets = jnp.array(np.stack(np.meshgrid(*[[-1, 0, 1]] * 3, indexing="ij"), -1).reshape(27, 3))
        n = jnp.clip(cell_idx[..., None, :] + offsets, 0, dims - 1)  # [..., S, 27, 3]
        pts = self.points[n[..., 0], n[..., 1], n[..., 2]]  # [..., S, 27, K, 3]
        d = safe_norm(pts - centers[..., None, None, :])
        return jnp.minimum(jnp.min(d, axis=(-2, -1)), self.cell) - jnp.asarray(radii)


jax.tree_util.register_dataclass(PointGrid, data_fields=["corner", "cell", "points"], meta_fields=[])


def brute_clearances(points, centers, radii):
    """[..., S]: the same against every point [P, 3] (P > 0)."""
    d = safe_norm(jnp.asarray(points)[None, :, :] - centers[..., :, None, :])
    return jnp.min(d, axis=-1) - jnp.asarray(radii)


@dataclass(frozen=True)
class DistanceField:
    """The first node, the spacing h, and the distance at every node [nx, ny, nz]."""

    corner: jax.Array  # [3]
    spacing: jax.Array  # []
    values: jax.Array  # [nx, ny, nz] m

    @property
    def error_bound(self) -> float:
        return float(self.spacing) * 3**0.5

    @staticmethod
    def build(points, spacing: float = 0.01, margin: float = 0.4, cap: float | None = None) -> DistanceField:
        """Nodes every `spacing` over the points' bounding box grown by `margin` (beyond it the field
        adds the distance to the box: far from everything, never in contact). `cap`: nodes farther than
        it from every point hold `cap` (a k-d tree query bounded by it: 3 to 5x faster on the built-in
        parts' 1 cm fields). min(distance, cap) is still 1-Lipschitz, so the interpolant keeps its error
        bound against it; a caller that needs clearances of spheres of radius r only up to `cap` - r
        loses nothing. The last `FIELDS_KEPT` fields built are kept: the same points and settings again
        give the same (immutable) field without the query, and a later process reads it from disk
        (`compile_cache.kept_array`) while the compilation cache is on."""
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(pts) == 0:
            raise ValueError("a distance field needs at least one point")
        if not spacing > 0:
            raise ValueError(f"spacing must be positive, got {spacing}")
        if cap is not None and not cap > 0:
            raise ValueError(f"cap must be positive, got {cap}")
        key = (hashlib.sha256(pts.tobytes()).hexdigest(), len(pts), float(spacing), float(margin), cap)
        field = _fields.get(key)
        if field is None:
            field = _fields[key] = _build_field(pts, float(spacing), float(margin), cap, key)
            while len(_fields) > FIELDS_KEPT:
                _fields.popitem(last=False)
        else:
            _fields.move_to_end(key)
        return field

    def distances(self, x):
        """[...]: the interpolated distance at positions x [..., 3]."""
        dims = jnp.array(self.values.shape)
        u = (x - self.corner) / self.spacing
        inside = jnp.clip(u, 0.0, dims - 1.0)
        sq = jnp.sum(((u - inside) * self.spacing) ** 2, axis=-1)
        outside = jnp.where(sq > 0, jnp.sqrt(jnp.where(sq > 0, sq, 1.0)), 0.0)  # 0 inside the box
        i0 = jnp.clip(jnp.floor(inside).astype(jnp.int32), 0, dims - 2)
        f = inside - i0
        out = 0.0
        for corner in np.ndindex(2, 2, 2):
            c = np.array(corner)
            w = jnp.prod(jnp.where(c == 1, f, 1.0 - f), axis=-1)
            idx = i0 + c
            out = out + w * self.values[idx[..., 0], idx[..., 1], idx[..., 2]]
        return out + outside

    def clearances(self, centers, radii):
        """[..., S]: interpolated distance from each centre [..., S, 3] minus its radius."""
        return self.distances(centers) - jnp.asarray(radii)


jax.tree_util.register_dataclass(DistanceField, data_fields=["corner", "spacing", "values"], meta_fields=[])

FIELDS_KEPT = 4  # distance fields a process keeps: a part's planners (a study's warm-up and plan, a sweep) build one
_fields: OrderedDict = OrderedDict()  # (points' digest, spacing, margin, cap) -> DistanceField


def _build_field(pts, spacing: float, margin: float, cap: float | None, key: tuple) -> DistanceField:
    """The field of `build`, its values kept on disk by `key` (the points' digest and the settings)."""
    from scipy.spatial import cKDTree

    corner = pts.min(axis=0) - margin
    dims = tuple(int(d) for d in np.ceil((pts.max(axis=0) + margin - corner) / spacing).astype(int) + 1)
    bound = np.inf if cap is None else float(cap)

    def query():
        axes = [corner[i] + spacing * np.arange(dims[i]) for i in range(3)]
        nodes = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        values = cKDTree(pts).query(nodes, distance_upper_bound=bound, workers=-1)[0]  # inf beyond the bound
        return np.minimum(values, bound).reshape(dims)

    values = kept_array(f"distance field {key!r}", query)
    return DistanceField(jnp.asarray(corner), jnp.asarray(spacing), jnp.asarray(values))
