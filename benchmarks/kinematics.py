"""Kinematics benchmark: FK and every sphere clearance for 2 AIRs x N configurations, jitted and vmapped,
against a plain numpy loop over the same configurations, in the same run.

    python benchmarks/kinematics.py                  # 10,000 configurations
    python benchmarks/kinematics.py --configs 2000

Per configuration (both sides): FK of both AIRs (fpjax-6dof on mobile bases either side of the dome),
the world centres of their 2 x 20 spheres, the self pairs of each AIR, all 20 x 20 pairs between the
AIRs, the floor (arm and head spheres), and the nearest of 2,000 points sampled on the dome (fpjax: a
1 cm DistanceField, as the solver uses; numpy: a scipy cKDTree, exact, its best tool for the job). Prints both rates, the ratio and the largest difference.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import trimesh  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

import fpjax.kinematics  # noqa: E402, F401
from fpjax.kinematics.environment import DistanceField  # noqa: E402
from fpjax.kinematics.fk import link_transforms  # noqa: E402
from fpjax.kinematics.robots import load_robot  # noqa: E402
from fpjax.kinematics.spheres import (  # noqa: E402
    floor_clearances,
    inter_robot_clearances,
    self_clearances,
    world_centers,
)
from fpjax.kinematics.transforms import planar_pose  # noqa: E402
from fpjax.surfaces import PAPER_PARTS  # noqa: E402

BASE_Z = 0.3
BASES = np.array([[-0.9, 0.0, 0.0], [0.9, 0.0, np.pi]])  # x, y, yaw of the two AIRs


def numpy_worst(robot, roots, q, tree, on_floor):
    """One configuration of both AIRs [2, 6] -> the worst of each clearance kind, in plain numpy."""
    chain, s = robot.chain, robot.spheres
    centers = []
    for air in range(2):
        t, links, k = roots[air], [roots[air]], 0
        for j, kind in enumerate(chain.joint_types):
            t = t @ chain.origins[j]
            if kind == "revolute":
                a, th = chain.axes[j], q[air, k]
                kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
                m = np.eye(4)
                m[:3, :3] = np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx
                t = t @ m
                k += 1
            links.append(t)
        links = np.array(links)[s.link]
        centers.append(np.einsum("sij,sj->si", links[:, :3, :3], s.centers) + links[:, :3, 3])
    c, r = np.array(centers), s.radii
    i, j = s.self_pairs.T
    self_c = np.linalg.norm(c[:, i] - c[:, j], axis=-1) - r[i] - r[j]
    cross = np.linalg.norm(c[0][:, None] - c[1][None], axis=-1) - r[:, None] - r[None]
    floor = (c[..., 2] - r)[:, on_floor]
    env = tree.query(c.reshape(-1, 3))[0].reshape(2, -1) - r
    return np.array([self_c.min(), cross.min(), floor.min(), env.min()])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--configs", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--batch", type=int, default=500, help="configurations vmapped at once (500)")
    args = parser.parse_args()

    robot = load_robot("fpjax-6dof")
    _, mesh = PAPER_PARTS["dome"].build()
    points = np.asarray(trimesh.sample.sample_surface(mesh, 2000, seed=0)[0])
    field = DistanceField.build(points, spacing=0.01)
    tree = cKDTree(points)
    roots = np.asarray(planar_pose(BASES[:, 0], BASES[:, 1], BASES[:, 2], BASE_Z))
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(args.configs, 2, 6))
    s = robot.spheres
    on_floor = np.array([name != "base_top" for name in s.link_names])  # the base stands on the floor
    print(
        f"{args.configs:,} configurations x 2 AIRs, {len(s.radii)} spheres each, {len(s.self_pairs)} self pairs, "
        f"{len(points)} environment points (distance field {field.values.shape}, h = 1 cm)"
    )
    print(f"jax {jax.__version__} on {jax.devices()[0].platform}, {os.cpu_count()} CPUs")

    def one(qq):  # [2, 6] -> the worst of each kind
        t = link_transforms(robot.chain, qq, jnp.asarray(roots))  # [2, L, 4, 4]
        c = world_centers(s, t)  # [2, S, 3]
        return jnp.stack(
            [
                jnp.min(self_clearances(s, c)),
                jnp.min(inter_robot_clearances(c, s.radii)),
                jnp.min(jnp.where(on_floor, floor_clearances(c, s.radii), jnp.inf)),
                jnp.min(field.clearances(c, s.radii)),
            ]
        )

    ours = jax.jit(lambda qq: jax.lax.map(one, qq, batch_size=args.batch))  # vmapped in batches

    qj = jnp.asarray(q)
    t0 = time.perf_counter()
    worst_ours = np.asarray(jax.block_until_ready(ours(qj)))
    compile_s = time.perf_counter() - t0
    best_ours = np.inf
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(ours(qj))
        best_ours = min(best_ours, time.perf_counter() - t0)
    n_np = min(args.configs, 2000)  # the loop is timed on a prefix; its rate is per configuration
    best_np = np.inf
    for _ in range(max(1, args.repeats // 2)):
        t0 = time.perf_counter()
        worst_np = np.array([numpy_worst(robot, roots, q[b], tree, on_floor) for b in range(n_np)])
        best_np = min(best_np, time.perf_counter() - t0)
    diff = np.abs(worst_ours[:n_np] - worst_np).max(axis=0)
    rate_ours, rate_np = args.configs / best_ours, n_np / best_np
    print(
        f"fpjax (jit, vmap, float64): {rate_ours:12,.0f} configurations per second ({best_ours * 1e3:.1f} ms for all; compile {compile_s:.1f} s)"
    )
    print(f"numpy loop (+ cKDTree):     {rate_np:12,.0f} configurations per second (timed on {n_np:,})")
    print(f"ratio fpjax / numpy:        {rate_ours / rate_np:12.0f} x")
    print(
        f"largest difference of the worst clearances: self {diff[0]:.1e} m, between AIRs {diff[1]:.1e} m, floor "
        f"{diff[2]:.1e} m, environment {diff[3]:.1e} m (the field's bound: {field.error_bound:.3f} m)"
    )
    kinds = ("self", "between AIRs", "floor", "environment")
    colliding = ", ".join(f"{k} {np.mean(worst_ours[:, i] < 0):.0%}" for i, k in enumerate(kinds))
    print(f"configurations in collision, by kind: {colliding}")


if __name__ == "__main__":
    main()
