"""The roller's inverse kinematics (fpjax/kinematics/ik.py): the batched numerical multi-start against the
closed form, on the same arm (fpjax-6dof, which both solve) and the same frames, in one run.

    python benchmarks/ik.py [--toolpaths 20]

For the dome's first tool-paths, from a base 0.9 m out from each one's first waypoint: the time of one
`roller_solutions` call (the tool-path's waypoints x 19 pitches, as Stage 2's `ik_guesses` asks), the
closed form's against the numerical solver's, their ratio, and how many of the branches the closed form
finds within the joint limits along the whole tool-path the numerical lanes find too. Then Stage 1's
reach mask for four fixed bases around the dome with the KUKA-like test arm (numerical) and fpjax-6dof
(closed form).
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import numpy as np

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.kinematics.reach import ArmReach, arc_frames, fixed_base_reach
from fpjax.kinematics.robots import load_robot
from fpjax.kinematics.roller import laying_directions
from fpjax.parts import open_part

KUKA_LIKE = Path(__file__).resolve().parent.parent / "tests" / "robots" / "kuka-like.urdf"
BASES = [(1.1, 0.0, 0.3), (0.0, 1.1, 0.3), (-1.1, 0.0, 0.3), (0.0, -1.1, 0.3)]


def local_frames(instance, k: int, lift: float) -> np.ndarray:
    """[M, 3, 3] tool-path k's wrist arcs in the frame of a base_top 0.9 m out from its first waypoint."""
    m = int(instance.waypoint_mask[k].sum())
    w, n = instance.waypoints[k, :m], instance.normals[k, :m]
    frames = arc_frames(w, n, laying_directions(w, n), lift)
    out = w[0, :2] / max(float(np.linalg.norm(w[0, :2])), 1e-9)
    frames[:, 0] -= np.array([*(w[0, :2] + 0.9 * out), 0.3])
    return frames


def timed(fn, repeats: int = 3) -> tuple[float, object]:
    fn()  # compiled
    times, result = [], None
    for _ in range(repeats):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times)), result


def whole_path_branches(robot, q, distance, arm) -> int:
    """Branches (lanes) within the joint limits and the stretch at some pitch at every waypoint."""
    ok = np.all((q >= robot.lower) & (q <= robot.upper), axis=-1) & (distance <= arm.farthest)
    return int(np.all(np.any(ok, axis=1), axis=0).sum())


def main(argv=None) -> int:
    from fpjax.kinematics.ik import roller_solutions

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--toolpaths", type=int, default=20, help="the dome's first tool-paths (20)")
    args = ap.parse_args(argv)
    instance = open_part("dome").instance
    robot = load_robot()
    closed = ArmReach.of(robot)
    numerical = dataclasses.replace(closed, closed_form=False)
    pitches = np.linspace(-np.radians(44.0), np.radians(44.0), 19)
    t_closed, t_numerical, found, exists = [], [], 0, 0
    for k in range(min(args.toolpaths, instance.n_paths)):
        frames = local_frames(instance, k, robot.roller_radius - 0.01)
        tc, (qc, dc) = timed(lambda f=frames: roller_solutions(closed, f, pitches))
        tn, (qn, dn) = timed(lambda f=frames: roller_solutions(numerical, f, pitches))
        t_closed.append(tc)
        t_numerical.append(tn)
        closed_has = whole_path_branches(robot, qc, dc, closed) > 0
        exists += closed_has
        found += closed_has and whole_path_branches(robot, qn, dn, closed) > 0
    tc, tn = float(np.sum(t_closed)), float(np.sum(t_numerical))
    print(f"fpjax-6dof, the dome's first {len(t_closed)} tool-paths x 19 pitches, one call a tool-path (median of 3):")
    print(f"  closed form (16 branches):        {1e3 * tc / len(t_closed):8.1f} ms a tool-path")
    print(f"  numerical (32 lanes, batched LM): {1e3 * tn / len(t_numerical):8.1f} ms a tool-path")
    print(f"  ratio numerical / closed form: {tn / tc:.0f}x")
    print(
        f"  tool-paths with a branch within the limits along the whole path: closed form {exists}, "
        f"the numerical lanes find one for {found} of them"
    )
    for name in (str(KUKA_LIKE), "fpjax-6dof"):
        arm_robot = load_robot(name)
        seconds, (mask, _) = timed(lambda r=arm_robot: fixed_base_reach(instance, r, BASES), repeats=1)
        kind = "closed form" if ArmReach.of(arm_robot).closed_form else "numerical"
        print(
            f"Stage 1 reach mask, dome, 4 fixed bases, {arm_robot.name} ({kind}): {seconds:.1f} s, "
            f"tool-paths each base reaches {mask.sum(axis=1).tolist()}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
