"""Sphere models of robots in link frames, their world centres through FK, and signed clearances.

A clearance is distance minus radii: negative when two spheres overlap (or a point lies inside a
sphere). Norms are smoothed at zero (`safe_norm`) so that gradients stay finite when centres meet.
"""

from __future__ import annotations

from dataclasses import dataclass

import jax.numpy as jnp
import numpy as np

from fpjax.kinematics.chain import Chain

_EPS2 = 1e-18  # squared-length floor of safe_norm (1e-9 m): far below every tolerance


def safe_norm(v, axis=-1):
    return jnp.sqrt(jnp.sum(v * v, axis=axis) + _EPS2)


@dataclass(frozen=True)
class SphereModel:
    """Spheres per link name (link frame), and the link pairs not checked against each other."""

    spheres: dict[str, list[tuple[tuple[float, float, float], float]]]  # link -> [(center, radius)]
    ignore: frozenset[frozenset[str]] = frozenset()  # unordered link pairs

    @property
    def count(self) -> int:
        return sum(len(v) for v in self.spheres.values())

    def ignored(self, a: str, b: str) -> bool:
        return frozenset((a, b)) in self.ignore


@dataclass(frozen=True)
class BoundSpheres:
    """A SphereModel resolved against a chain: numpy arrays, closed over as constants by jitted code."""

    link: np.ndarray  # [S] int: index of the sphere's link in the chain
    centers: np.ndarray  # [S, 3] in link frames
    radii: np.ndarray  # [S]
    link_names: tuple[str, ...]  # [S]: each sphere's link name
    self_pairs: np.ndarray  # [P, 2] int: sphere pairs checked for self-collision (i < j)


def bind(model: SphereModel, chain: Chain) -> BoundSpheres:
    """Resolve link names to chain indices; self pairs are those of different, non-adjacent bodies
    (fixed joints merge links; bodies one movable joint apart are adjacent) and not ignored."""
    link, centers, radii, names = [], [], [], []
    for name, spheres in model.spheres.items():
        index = chain.link_index(name)
        for center, radius in spheres:
            link.append(index)
            centers.append(center)
            radii.append(radius)
            names.append(name)
    link = np.array(link, dtype=np.int32)
    body = np.array(chain.bodies)[link] if len(link) else np.zeros(0, int)
    pairs = [
        (i, j)
        for i in range(len(link))
        for j in range(i + 1, len(link))
        if abs(int(body[i]) - int(body[j])) > 1 and not model.ignored(names[i], names[j])
    ]
    return BoundSpheres(
        link,
        np.array(centers, dtype=np.float64).reshape(-1, 3),
        np.array(radii, dtype=np.float64),
        tuple(names),
        np.array(pairs, dtype=np.int32).reshape(-1, 2),
    )


def world_centers(spheres: BoundSpheres, transforms):
    """[..., S, 3]: sphere centres in the world from link transforms [..., L, 4, 4]."""
    t = transforms[..., spheres.link, :, :]  # [..., S, 4, 4]
    return jnp.einsum("...sij,sj->...si", t[..., :3, :3], jnp.asarray(spheres.centers)) + t[..., :3, 3]


def self_clearances(spheres: BoundSpheres, centers):
    """[..., P]: clearance of every self pair of one robot (centres [..., S, 3])."""
    i, j = spheres.self_pairs[:, 0], spheres.self_pairs[:, 1]
    r = jnp.asarray(spheres.radii)
    return safe_norm(centers[..., i, :] - centers[..., j, :]) - r[i] - r[j]


def cross_clearances(centers_a, radii_a, centers_b, radii_b):
    """[..., Sa, Sb]: clearance of every sphere of one robot against every sphere of another."""
    d = safe_norm(centers_a[..., :, None, :] - centers_b[..., None, :, :])
    return d - jnp.asarray(radii_a)[:, None] - jnp.asarray(radii_b)[None, :]


def inter_robot_clearances(centers, radii):
    """[..., n (n - 1) / 2, S, S]: all sphere pairs of every pair of robots (centres [..., n, S, 3],
    radii [S]: robots of one model)."""
    n = centers.shape[-3]
    out = [
        cross_clearances(centers[..., a, :, :], radii, centers[..., b, :, :], radii)
        for a in range(n)
        for b in range(a + 1, n)
    ]
    if not out:
        return jnp.zeros(centers.shape[:-3] + (0,) + centers.shape[-2:-1] * 2, centers.dtype)
    return jnp.stack(out, axis=-3)


def floor_clearances(centers, radii, floor_z: float = 0.0):
    """[..., S]: height of each sphere's lowest point above the floor plane z = floor_z."""
    return centers[..., 2] - jnp.asarray(radii) - floor_z
