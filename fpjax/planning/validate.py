"""The plan validator: every Stage 2 constraint of MODEL.md recomputed from a plan's poses alone, in float64.

It shares forward kinematics and the sphere model with the solver and nothing else: the roller
geometry is written again here in numpy from MODEL.md, distances to the part and obstacles are exact
(a k-d tree over the sampled points, not the solver's distance field), and no solver margin applies: a
value counts as a violation as soon as it passes its bound.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from fpjax.errors import InputError
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.robots import Robot
from fpjax.kinematics.transforms import planar_pose
from fpjax.planning.problem import DEFAULT_LIMITS, Limits

BASE_TOLERANCE = 1e-9  # m and rad: a base that must hold still moves less than this


@dataclass
class Report:
    feasible: bool
    worst: dict[str, object]
    violations: list[dict] = field(default_factory=list)
    checked: dict[str, int] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"feasible": self.feasible, "worst": self.worst, "violations": self.violations, "checked": self.checked}


def _pose_change(a: np.ndarray, b: np.ndarray) -> float:
    """The larger of the x, y shifts and the turn (wrapped) between two base poses [x, y, yaw]."""
    turn = np.arctan2(np.sin(a[2] - b[2]), np.cos(a[2] - b[2]))
    return float(max(abs(a[0] - b[0]), abs(a[1] - b[1]), abs(turn)))


def laying_direction(w: np.ndarray, n: np.ndarray, m: int) -> np.ndarray:
    """x_S at waypoint m (MODEL.md): central difference, forward at the first, backward at the last."""
    last = len(w) - 1
    d = w[min(m + 1, last)] - w[max(m - 1, 0)]
    d = d - (d @ n[m]) * n[m]
    return d / np.linalg.norm(d)


def roller_values(T: np.ndarray, o: np.ndarray, n: np.ndarray, x_s: np.ndarray, r: float) -> dict[str, float]:
    """Eq. 18-21 for one roller frame T [4, 4] at waypoint o with normal n and laying direction x_s."""
    y_r, z_r, p_com = T[:3, 1], T[:3, 2], T[:3, 3]
    x_r = T[:3, 0]
    z_s = -n
    pitch = np.arctan2(np.cross(z_r, z_s) @ y_r, z_r @ z_s)
    p_c = p_com + r * (np.sin(pitch) * x_r + np.cos(pitch) * z_r)
    deformation = r - (p_com - o) @ n
    p_ee = p_c + deformation / r * (p_com - p_c)
    return {
        "position_error": float(np.linalg.norm(p_ee - o)),
        "deformation": float(deformation),
        "yaw_error": float(np.arcsin(np.clip(y_r @ x_s, -1, 1))),
        "roll_error": float(np.arcsin(np.clip(y_r @ z_s, -1, 1))),
        "approach_deg": float(np.degrees(np.arccos(np.clip(z_r @ z_s, -1, 1)))),
    }


def validate(
    robot: Robot,
    base_z: np.ndarray,
    bases: np.ndarray,
    joints: np.ndarray,
    waypoint_of: list[list[tuple[int, int] | None]],
    waypoints: list[np.ndarray],
    normals: list[np.ndarray],
    mobile: list[bool],
    fixed_bases: list[np.ndarray | None],
    part_points: np.ndarray,
    obstacle_points: np.ndarray,
    footprint: np.ndarray,
    limits: Limits = DEFAULT_LIMITS,
    labels: list[str] | None = None,
) -> Report:
    """bases [T, n, 3], joints [T, n, 6]; waypoint_of[t][i] = (tool-path, m) when AIR i is active at step t;
    waypoints and normals per tool-path; fixed_bases[i] = [x, y, yaw] of a fixed base."""
    T, n = joints.shape[:2]
    sp = robot.spheres
    names = np.array(sp.link_names)
    on_part, not_base = (names != "roller") & (names != "base_top"), names != "base_top"
    radii = sp.radii
    roots = np.array(planar_pose(bases[..., 0], bases[..., 1], bases[..., 2], 0.0))
    roots[..., 2, 3] = base_z[None, :]
    tf = np.asarray(link_transforms(robot.chain, joints, roots))  # [T, n, L, 4, 4]
    t = tf[..., sp.link, :, :]
    centers = np.einsum("tnsij,sj->tnsi", t[..., :3, :3], sp.centers) + t[..., :3, 3]  # [T, n, S, 3]
    part_tree = cKDTree(part_points)
    obstacle_tree = cKDTree(obstacle_points) if len(obstacle_points) else None
    violations, worst = [], {}
    labels = labels or [str(k) for k in range(len(waypoints))]

    def record(name, value, bound, kind, step, air, where=None):
        better = max if kind == "max" else min
        worst[name] = value if name not in worst else better(worst[name], value)
        bad = value > bound if kind == "max" else value < bound
        if bad:
            row = {"step": int(step), "air": int(air), "constraint": name, "value": float(value), "bound": float(bound)}
            if where is not None:
                row["waypoint"] = where
            violations.append(row)

    box = 0.5 * np.array(robot.base_size[:2])
    corners = box * np.array([[1, 1], [1, -1], [-1, 1], [-1, -1]])
    lo_q, hi_q = robot.lower, robot.upper
    d_lo, d_hi = limits.deformation
    current_path = [None] * n
    path_base = [None] * n
    for step in range(T):
        for i in range(n):
            q = joints[step, i]
            record("joint_limit_margin", float(np.min(np.minimum(q - lo_q, hi_q - q))), 0.0, "min", step, i)
            if fixed_bases[i] is not None:
                dev = _pose_change(bases[step, i], fixed_bases[i])
                record("fixed_base_motion", dev, BASE_TOLERANCE, "max", step, i)
            active = waypoint_of[step][i]
            if active is not None:
                k, m = active
                where = f"{labels[k]}/{m}"
                if m == 0 or current_path[i] != k:
                    current_path[i], path_base[i] = k, bases[step, i].copy()
                else:
                    dev = _pose_change(bases[step, i], path_base[i])
                    record("base_motion_in_toolpath", dev, BASE_TOLERANCE, "max", step, i, where)
                x_s = laying_direction(waypoints[k], normals[k], m)
                v = roller_values(tf[step, i, -1], waypoints[k][m], normals[k][m], x_s, robot.roller_radius)
                record("position_error", v["position_error"], limits.position, "max", step, i, where)
                record("deformation_min", v["deformation"], d_lo, "min", step, i, where)
                record("deformation_max", v["deformation"], d_hi, "max", step, i, where)
                record("yaw_error", abs(v["yaw_error"]), limits.orientation, "max", step, i, where)
                record("roll_error", abs(v["roll_error"]), limits.orientation, "max", step, i, where)
                record("approach_deg", v["approach_deg"], limits.pitch_deg, "max", step, i, where)
            c = centers[step, i]
            pairs = sp.self_pairs
            if len(pairs):
                gap = np.linalg.norm(c[pairs[:, 0]] - c[pairs[:, 1]], axis=1) - radii[pairs[:, 0]] - radii[pairs[:, 1]]
                record("self_clearance", float(gap.min()), 0.0, "min", step, i)
            for j in range(i + 1, n):
                gap = np.linalg.norm(c[:, None] - centers[step, j][None], axis=2) - radii[:, None] - radii[None, :]
                record("air_clearance", float(gap.min()), 0.0, "min", step, i)
            dist, _ = part_tree.query(c[on_part])
            record("part_clearance", float(np.min(dist - radii[on_part])), 0.0, "min", step, i)
            if obstacle_tree is not None:
                dist, _ = obstacle_tree.query(c)
                record("obstacle_clearance", float(np.min(dist - radii)), 0.0, "min", step, i)
            record("floor_clearance", float(np.min(c[not_base, 2] - radii[not_base])), 0.0, "min", step, i)
            x, y, yaw = bases[step, i]
            turn = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
            world = np.array([x, y]) + corners @ turn.T
            past = world @ footprint[:, :2].T - footprint[:, 2]  # [corner, edge]: > 0 beyond that edge
            record("fixture_clearance", float(np.max(np.min(past, axis=0))), 0.0, "min", step, i)
    worst = {k: float(v) for k, v in worst.items()}
    checked = {"steps": int(T), "airs": int(n), "active_poses": sum(v is not None for row in waypoint_of for v in row)}
    return Report(not violations, worst, violations, checked)


def validate_plan(plan, part) -> dict:
    """The validator's report (FORMATS.md `report`) of a PlanData against its part."""
    from fpjax.planning.scene import footprint_halfplanes, sample_bands, sample_mesh

    inst = part.instance
    index = {pid: k for k, pid in enumerate(inst.ids)}
    waypoint_of = []
    for t, row in enumerate(plan.waypoints):
        out = []
        for i, label in enumerate(row):
            if label is None:
                out.append(None)
                continue
            pid, _, m = str(label).rpartition("/")
            k = index.get(pid)
            if k is None or not m.isdigit() or int(m) >= int(inst.waypoint_mask[k].sum()):
                raise InputError("plan", f"steps[{t}].poses[{i}].waypoint", f"no such waypoint in {inst.name}", label)
            out.append((k, int(m)))
        waypoint_of.append(out)
    counts = inst.waypoint_mask.sum(axis=1)
    waypoints = [inst.waypoints[k, : counts[k]] for k in range(inst.n_paths)]
    normals = [inst.normals[k, : counts[k]] for k in range(inst.n_paths)]
    points = sample_mesh(part.mesh) if part.mesh is not None else sample_bands(inst)
    obstacles = np.asarray(inst.environment, dtype=np.float64).reshape(-1, 3)
    fixed = [None if a.mobile else np.array([a.position[0], a.position[1], a.yaw]) for a in plan.airs]
    limits = Limits(deformation=tuple(plan.deformation))
    rep = validate(
        plan.robot,
        plan.base_z,
        plan.bases,
        plan.joints,
        waypoint_of,
        waypoints,
        normals,
        [a.mobile for a in plan.airs],
        fixed,
        points,
        obstacles,
        footprint_halfplanes(points),
        limits,
        list(inst.ids),
    )
    out = rep.to_json()
    out["bounds"] = bound_table(limits)
    return out


def bound_table(limits: Limits) -> dict[str, float]:
    """The bound of each constraint the report names (MODEL.md; clearances are bounded by 0)."""
    return {
        "position_error": limits.position,
        "deformation_min": limits.deformation[0],
        "deformation_max": limits.deformation[1],
        "yaw_error": limits.orientation,
        "roll_error": limits.orientation,
        "approach_deg": limits.pitch_deg,
        "joint_limit_margin": 0.0,
        "self_clearance": 0.0,
        "air_clearance": 0.0,
        "part_clearance": 0.0,
        "obstacle_clearance": 0.0,
        "floor_clearance": 0.0,
        "fixture_clearance": 0.0,
        "base_motion_in_toolpath": BASE_TOLERANCE,
        "fixed_base_motion": BASE_TOLERANCE,
    }
