"""The validator's part clearance, exact against the part's triangles, beside what the planner's 2 cm
samples of the part say (the k-d tree the validator used before), on whole plans: per plan the smallest
clearance each way, the largest difference between them at any step and AIR, and where the samples call
a pose clearer than it is; and the time of a whole validation.

    python benchmarks/validator.py PLAN.json [PLAN.json ...]

Make plans with `fpjax allocate dome --airs 2 -o d.json && fpjax plan d.json -o d.plan.json` (and the
same for `curved`).
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np
from scipy.spatial import cKDTree

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.plan_cli import open_named_part
from fpjax.plan_file import load_plan
from fpjax.planning.scene import sample_bands, sample_mesh
from fpjax.planning.validate import PartModel, link_transforms, validate_plan


def clearances(plan, model: PartModel, samples: np.ndarray):
    """[T, n] part clearance (every sphere but the roller's and the base's): exact, and by the samples."""
    robot = plan.robot
    sp = robot.spheres
    names = np.array(sp.link_names)
    keep = (names != "roller") & (names != "base_top")
    T, n = plan.joints.shape[:2]
    tf = link_transforms(robot.chain, plan.joints, plan.bases, np.broadcast_to(plan.base_z, (T, n)))
    t = tf[..., sp.link, :, :]
    centers = (np.einsum("tnsij,sj->tnsi", t[..., :3, :3], sp.centers) + t[..., :3, 3])[:, :, keep]
    radii = np.broadcast_to(sp.radii[keep], centers.shape[:-1])
    exact = model.surface.clearances(centers.reshape(-1, 3), radii.ravel(), exact_all=True)
    dist, _ = cKDTree(samples).query(centers.reshape(-1, 3))
    sampled = dist - radii.ravel()
    return exact.reshape(T, n, -1).min(axis=-1), sampled.reshape(T, n, -1).min(axis=-1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("plans", nargs="+", metavar="PLAN.json")
    args = parser.parse_args()
    print(
        f"{'plan':<28} {'steps':>5} {'exact min':>10} {'sampled min':>12} {'max |diff|':>11} {'samples clearer by':>19}  validate"
    )
    for path in args.plans:
        plan = load_plan(path)
        part = open_named_part(plan.instance, plan.instance_file, path, None)
        model = PartModel.of(part)
        samples = sample_mesh(part.mesh) if part.mesh is not None else sample_bands(part.instance)
        exact, sampled = clearances(plan, model, samples)
        t0 = time.perf_counter()
        report = validate_plan(plan, part, path)
        seconds = time.perf_counter() - t0
        diff = sampled - exact  # >= 0: the samples never see a sphere nearer than the surface
        print(
            f"{path:<28} {len(plan.times):>5} {exact.min():>10.5f} {sampled.min():>12.5f} {np.abs(diff).max():>11.6f} "
            f"{diff.max():>19.6f}  {seconds:.2f} s ({'feasible' if report['feasible'] else 'NOT feasible'})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
