"""The self-collision ignore list, found by sampling (as MoveIt's setup assistant and cuRobo do): link
pairs whose spheres overlap with every joint at zero (they touch by design), and pairs that never
overlap over many random configurations within the joint limits (checking them is wasted work).

    python -m fpjax.kinematics.self_collision fpjax-6dof --samples 20000 --write

recomputes the list and, with --write, stores it in the robot's sphere file.
"""

from __future__ import annotations

import argparse
import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.kinematics.chain import Chain
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.spheres import SphereModel, bind, self_clearances, world_centers

DEFAULT_SAMPLES = 20_000
DEFAULT_SEED = 0


def link_pair_clearances(chain: Chain, model: SphereModel):
    """(link pairs, a jitted function: configurations q [B, dof] -> [B, pairs] the smallest sphere
    clearance of each link pair), checking every pair but adjacent bodies (the model's own ignore list
    is not applied: it is what this finds)."""
    spheres = bind(dataclasses.replace(model, ignore=frozenset()), chain)
    names = spheres.link_names
    pair_links = [tuple(sorted((names[i], names[j]))) for i, j in spheres.self_pairs]
    keys = sorted(set(pair_links))
    group = jnp.asarray([keys.index(p) for p in pair_links], dtype=jnp.int32)

    @jax.jit
    def per_link_pair(q):
        c = self_clearances(spheres, world_centers(spheres, link_transforms(chain, q)))
        return jax.vmap(lambda row: jax.ops.segment_min(row, group, num_segments=len(keys)))(c)

    return keys, per_link_pair


def sampled_ignore_pairs(
    chain: Chain, model: SphereModel, samples: int = DEFAULT_SAMPLES, seed: int = DEFAULT_SEED, chunk: int = 5000
) -> dict[str, set[frozenset[str]]]:
    """{"at_rest": pairs overlapping at q = 0, "never": pairs that never overlap in `samples` uniform
    random configurations (seeded)}."""
    lo, hi = np.clip(chain.dof_lower, -np.pi, np.pi), np.clip(chain.dof_upper, -np.pi, np.pi)
    keys, per_link_pair = link_pair_clearances(chain, model)
    at_rest = np.asarray(per_link_pair(jnp.zeros((1, chain.dof))))[0]
    rng = np.random.default_rng(seed)
    worst = np.full(len(keys), np.inf)
    for start in range(0, samples, chunk):
        q = rng.uniform(lo, hi, size=(min(chunk, samples - start), chain.dof))
        worst = np.minimum(worst, np.asarray(per_link_pair(jnp.asarray(q))).min(axis=0))
    return {
        "at_rest": {frozenset(k) for k, c in zip(keys, at_rest) if c < 0},
        "never": {frozenset(k) for k, c, r in zip(keys, worst, at_rest) if c >= 0 and r >= 0},
    }


def main(argv=None) -> int:
    from fpjax.kinematics.robots import ROBOTS_DIR, load_robot
    from fpjax.kinematics.sphere_file import save_spheres

    parser = argparse.ArgumentParser(description="compute a robot's self-collision ignore list by sampling")
    parser.add_argument("robot", nargs="?", default="fpjax-6dof")
    parser.add_argument("--samples", type=int, default=DEFAULT_SAMPLES)
    parser.add_argument("--seed", type=int, default=DEFAULT_SEED)
    parser.add_argument("--write", action="store_true", help="store the list in the built-in robot's sphere file")
    args = parser.parse_args(argv)
    robot = load_robot(args.robot)
    found = sampled_ignore_pairs(robot.chain, robot.sphere_model, args.samples, args.seed)
    for kind, pairs in found.items():
        print(f"{kind}: {len(pairs)} link pairs: " + ", ".join("-".join(sorted(p)) for p in sorted(pairs, key=sorted)))
    if args.write:
        path = ROBOTS_DIR / f"{args.robot}.spheres.yml"
        model = dataclasses.replace(robot.sphere_model, ignore=frozenset(found["at_rest"] | found["never"]))
        comment = (
            f"spheres in link frames (m); self_collision_ignore found by python -m fpjax.kinematics.self_collision "
            f"{args.robot} --samples {args.samples} --seed {args.seed} (adjacent bodies are never checked)"
        )
        save_spheres(model, path, robot=robot.name, comment=comment)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
