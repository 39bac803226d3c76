"""Breaking a feasible plan on purpose, for the validator's tests: poses changed the way a robot would
hold them, roller frames reached by inverse kinematics, and independent references (brute-force distances
to every triangle, sphere centres from forward kinematics) that decide what a change breaks."""

from __future__ import annotations

import copy

import numpy as np

from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.transforms import planar_pose


def edited(plan):
    """A deep copy of a PlanData whose arrays may be written."""
    out = copy.deepcopy(plan)
    out.bases, out.joints, out.times = out.bases.copy(), out.joints.copy(), out.times.copy()
    out.waypoints = [list(row) for row in out.waypoints]
    return out


def set_pose(plan, step: int, air: int, base=None, joints=None) -> list[int]:
    """Give `air` a new pose at `step` and hold it at the steps after it where the AIR executes nothing
    (what a robot that took that pose would do). Returns the steps changed."""
    changed = [step]
    for t in range(step + 1, len(plan.times)):
        if plan.waypoints[t][air] is not None:
            break
        changed.append(t)
    for t in changed:
        if base is not None:
            plan.bases[t, air] = base
        if joints is not None:
            plan.joints[t, air] = joints
    return changed


def transforms(robot, base, base_z, q) -> np.ndarray:
    """[L, 4, 4] every link's world transform (the library's forward kinematics)."""
    root = np.array(planar_pose(base[0], base[1], base[2], base_z))
    return np.asarray(link_transforms(robot.chain, np.asarray(q, float), root))


def sphere_centers(robot, base, base_z, q) -> np.ndarray:
    """[S, 3] the sphere model's world centres at a pose."""
    t = transforms(robot, base, base_z, q)[robot.spheres.link]
    return np.einsum("sij,sj->si", t[:, :3, :3], robot.spheres.centers) + t[:, :3, 3]


def _pose_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """[6]: position difference and the rotation vector taking `current` onto `target`."""
    r = target[:3, :3] @ current[:3, :3].T
    angle = np.arccos(np.clip((np.trace(r) - 1) / 2, -1.0, 1.0))
    axis = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    rot = np.zeros(3) if angle < 1e-12 else axis * angle / (2 * np.sin(angle))
    return np.concatenate([target[:3, 3] - current[:3, 3], rot])


def solve_frame(robot, base, base_z, q0, target, link: int = -1, iterations: int = 50) -> np.ndarray:
    """Joints near q0 that put link `link` (the roller by default) at world frame `target` [4, 4]:
    damped Gauss-Newton with a finite-difference Jacobian, to 1e-12."""
    q = np.asarray(q0, float).copy()
    for _ in range(iterations):
        err = _pose_error(transforms(robot, base, base_z, q)[link], target)
        if np.max(np.abs(err)) < 1e-12:
            return q
        jac = np.zeros((6, len(q)))
        for j in range(len(q)):
            dq = np.zeros(len(q))
            dq[j] = 1e-7
            jac[:, j] = (err - _pose_error(transforms(robot, base, base_z, q + dq)[link], target)) / 1e-7
        q = q + np.linalg.solve(jac.T @ jac + 1e-12 * np.eye(len(q)), jac.T @ err)
    raise AssertionError(f"no joints reach the target frame (error {np.max(np.abs(err)):.2e})")


def solve_point(robot, base, base_z, q0, sphere: int, target, iterations: int = 50) -> np.ndarray:
    """Joints near q0 (least change) that put sphere `sphere`'s centre at `target` [3]."""
    q = np.asarray(q0, float).copy()
    for _ in range(iterations):
        err = target - sphere_centers(robot, base, base_z, q)[sphere]
        if np.max(np.abs(err)) < 1e-12:
            return q
        jac = np.zeros((3, len(q)))
        for j in range(len(q)):
            dq = np.zeros(len(q))
            dq[j] = 1e-7
            jac[:, j] = (sphere_centers(robot, base, base_z, q + dq)[sphere] - target + err) / 1e-7
        q = q + jac.T @ np.linalg.solve(jac @ jac.T + 1e-12 * np.eye(3), err)
    raise AssertionError(f"the sphere does not reach its target (error {np.max(np.abs(err)):.2e})")


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """[3, 3]: a turn by `angle` about the unit `axis` (Rodrigues)."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    cross = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * cross + (1 - np.cos(angle)) * cross @ cross


def point_triangle_distance(p: np.ndarray, tri: np.ndarray) -> float:
    """The distance from p [3] to triangle tri [3, 3], the reference way: the nearest of the three edges
    (clamped projections) and, if the plane's foot falls inside (barycentric coordinates), the plane's
    distance. (Where the foot is inside, the plane is the nearer, so the minimum is the distance; the
    edges keep it exact at a sliver's corner, where the plane's normal is ill-conditioned.)"""
    a, b, c = tri
    best = np.inf
    for u, v in ((a, b), (b, c), (c, a)):
        t = np.clip((p - u) @ (v - u) / max((v - u) @ (v - u), 1e-300), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(p - (u + t * (v - u)))))
    n = np.cross(b - a, c - a)
    if np.linalg.norm(n) > 1e-15:
        n = n / np.linalg.norm(n)
        foot = p - ((p - a) @ n) * n
        areas = [np.cross(v - foot, w - foot) @ n for v, w in ((b, c), (c, a), (a, b))]
        if min(areas) >= 0 or max(areas) <= 0:
            best = min(best, float(abs((p - a) @ n)))
    return best


def mesh_distance(p: np.ndarray, triangles: np.ndarray) -> float:
    """The distance from p [3] to the nearest of `triangles` [F, 3, 3]: every triangle that could hold the
    nearest point (its nearest vertex no farther than the nearest vertex of all plus its longest edge)
    measured one by one."""
    corner = np.linalg.norm(triangles - p, axis=-1).min(axis=1)
    edge = np.linalg.norm(triangles - np.roll(triangles, 1, axis=1), axis=-1).max(axis=1)
    near = corner - edge <= corner.min()
    return min(point_triangle_distance(p, t) for t in triangles[near])


def search_joints(robot, base, base_z, triangles, want, seed, other=None):
    """Joints within 95 % of the limits, on a base pose [3] at height base_z, where `want(self clearance,
    floor clearance)` holds (the reference's kinematics), every sphere but the base's keeps 5 cm off the
    part's triangles (brute force) and, given another AIR's sphere centres `other` [S, 3], 5 cm off those.
    Returns (joints, self clearance, floor clearance)."""
    names = np.array(robot.spheres.link_names)
    held, r, pairs = names != "base_top", robot.spheres.radii, robot.spheres.self_pairs
    rng = np.random.default_rng(seed)
    for _ in range(5000):
        q = rng.uniform(0.95 * robot.lower, 0.95 * robot.upper)
        c = sphere_centers(robot, base, base_z, q)
        self_gap = np.min(np.linalg.norm(c[pairs[:, 0]] - c[pairs[:, 1]], axis=1) - r[pairs[:, 0]] - r[pairs[:, 1]])
        floor = np.min(c[held, 2] - r[held])
        if not want(self_gap, floor):
            continue
        if (
            other is not None
            and np.min(np.linalg.norm(c[:, None] - other[None], axis=-1) - r[:, None] - r[None]) < 0.05
        ):
            continue
        if min(mesh_distance(p, triangles) - rr for p, rr in zip(c[held], r[held])) > 0.05:
            return q, self_gap, floor
    raise AssertionError("no such pose in 5000 samples")
