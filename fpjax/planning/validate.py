"""The plan validator: every Stage 2 constraint of MODEL.md recomputed from a plan's poses alone, in float64.

It shares the robot model (its chain and spheres) with the solver and nothing else: forward kinematics
and the roller geometry are written again here in numpy from the URDF's conventions and MODEL.md; the
part is its triangles (the mesh, or the tow bands when the part has none), measured exactly
(fpjax/triangles.py), not the solver's distance field over sampled points; the fixture is the exact
distance between the base's box and the part's footprint; the schedule is recomputed on its own
(execution.py). No solver margin applies: a value counts as a violation as soon as it passes its bound.

Checked at every step, for every AIR: the roller at its waypoint (position, compaction, yaw, roll,
approach) when it executes one; joint limits; self, inter-AIR, part, obstacle, floor and fixture
clearances; a fixed base where it stands; the base still along a tool-path. And for the plan as a whole
(execution.py): every waypoint of the sequences executed once, in order, by its AIR, at its scheduled time,
and an AIR that executes none at a step holding its pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from fpjax.allocation_file import check_sequences
from fpjax.errors import InputError
from fpjax.kinematics.chain import Chain
from fpjax.kinematics.robots import Robot
from fpjax.planning.execution import HOLD_TOLERANCE, TIME_TOLERANCE, base_change, execution_rows, schedule_visits
from fpjax.planning.problem import DEFAULT_LIMITS, Limits
from fpjax.triangles import Surface

BASE_TOLERANCE = 1e-9  # m and rad: a base that must hold still moves less than this

# The order of a step's rows in the report (and of the worst values).
CONSTRAINTS = (
    "position_error",
    "deformation_min",
    "deformation_max",
    "yaw_error",
    "roll_error",
    "approach_deg",
    "joint_limit_margin",
    "self_clearance",
    "air_clearance",
    "part_clearance",
    "obstacle_clearance",
    "floor_clearance",
    "fixture_clearance",
    "fixed_base_motion",
    "base_motion_in_toolpath",
    "hold_motion",
    "execution_order",
    "schedule_error",
)


@dataclass
class Report:
    feasible: bool
    worst: dict[str, object]
    violations: list[dict] = field(default_factory=list)
    checked: dict[str, object] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {"feasible": self.feasible, "worst": self.worst, "violations": self.violations, "checked": self.checked}


@dataclass(frozen=True)
class PartModel:
    """What the robots must not touch, as the validator measures it."""

    surface: Surface  # the part's triangles: its mesh, or its tow bands
    hull: np.ndarray  # [H, 2] the footprint (the triangles' convex hull in x, y), counter-clockwise
    obstacles: np.ndarray  # [E, 3] the instance's environment points
    source: str  # "mesh" or "tow bands"

    @staticmethod
    def of(part) -> PartModel:
        """From a Part: its mesh when it has one, else its tool-paths' tow bands."""
        from fpjax.planning.scene import band_triangles

        inst = part.instance
        if part.mesh is not None:
            surface, source = Surface.from_mesh(part.mesh), "mesh"
        else:
            if inst.normals is None:
                raise ValueError(f"{inst.name}: the part has no mesh and no normals: nothing to validate against")
            surface, source = Surface(band_triangles(inst)), "tow bands"
        xy = surface.vertices[:, :2]
        hull = xy[ConvexHull(xy).vertices]  # scipy gives 2-D hulls counter-clockwise
        obstacles = np.asarray(inst.environment, dtype=np.float64).reshape(-1, 3)
        return PartModel(surface, hull, obstacles, source)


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


def link_transforms(chain: Chain, q: np.ndarray, bases: np.ndarray, base_z: np.ndarray) -> np.ndarray:
    """[..., J + 1, 4, 4]: every link's world transform at joints q [..., dof] on base poses [..., 3]
    (x, y, yaw; `base_top` at height base_z [...] broadcast), in numpy."""
    c, s = np.cos(bases[..., 2]), np.sin(bases[..., 2])
    t = np.zeros(q.shape[:-1] + (4, 4))
    t[..., 0, 0], t[..., 0, 1], t[..., 1, 0], t[..., 1, 1] = c, -s, s, c
    t[..., 2, 2] = t[..., 3, 3] = 1.0
    t[..., 0, 3], t[..., 1, 3], t[..., 2, 3] = bases[..., 0], bases[..., 1], base_z
    out, k = [t], 0
    for j, kind in enumerate(chain.joint_types):
        t = t @ chain.origins[j]
        if kind != "fixed":
            motion = np.broadcast_to(np.eye(4), q.shape[:-1] + (4, 4)).copy()
            axis, value = np.asarray(chain.axes[j], dtype=np.float64), q[..., k]
            if kind == "prismatic":
                motion[..., :3, 3] = value[..., None] * axis
            else:  # Rodrigues: I + sin K + (1 - cos) K^2
                cross = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
                motion[..., :3, :3] = (
                    np.eye(3)
                    + np.sin(value)[..., None, None] * cross
                    + (1 - np.cos(value))[..., None, None] * (cross @ cross)
                )
            t = t @ motion
            k += 1
        out.append(t)
    return np.stack(out, axis=-3)


def wrist_side(chain: Chain, q: np.ndarray, bases: np.ndarray, base_z) -> np.ndarray:
    """[...]: (a4 x a6) . a5 of the last three joints' world axes at joints q [..., dof] on base poses
    [..., 3]: sin q5 on arms like fpjax-6dof's and a UR's. Its sign is the wrist's side; it is zero where
    axes 4 and 6 line up (the wrist's singularity, where those joints turn fast for any roller motion)."""
    tf = link_transforms(chain, q, bases, np.broadcast_to(base_z, q.shape[:-1]))
    axes = [tf[..., j + 1, :3, :3] @ np.asarray(chain.axes[j], np.float64) for j in chain.movable[-3:]]
    return np.einsum("...i,...i", np.cross(axes[0], axes[2]), axes[1])


def sphere_centers(robot: Robot, transforms: np.ndarray) -> np.ndarray:
    """[..., S, 3]: the sphere model's world centres from every link's transform [..., L, 4, 4]."""
    t_s = transforms[..., robot.spheres.link, :, :]
    return (t_s[..., :3, :3] @ robot.spheres.centers[:, :, None])[..., 0] + t_s[..., :3, 3]


def least_self_clearance(robot: Robot, centers: np.ndarray) -> np.ndarray | None:
    """[...]: the least clearance of the robot's self pairs (numpy) at sphere centres [..., S, 3]; None for
    a robot without self pairs."""
    pairs, radii = robot.spheres.self_pairs, robot.spheres.radii
    if not len(pairs):
        return None
    gap = np.linalg.norm(centers[..., pairs[:, 0], :] - centers[..., pairs[:, 1], :], axis=-1)
    return np.min(gap - radii[pairs[:, 0]] - radii[pairs[:, 1]], axis=-1)


def least_pair_clearance(a: np.ndarray, b: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """[...]: the least clearance between two robots of one sphere model (numpy): over every sphere of one
    at centres a [..., S, 3] against every sphere of the other at b [..., S, 3], radii [S]."""
    gap = np.linalg.norm(a[..., :, None, :] - b[..., None, :, :], axis=-1) - radii[:, None] - radii
    return gap.min(axis=(-2, -1))


def _segment_distances(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """[...]: distance from 2-D points p to segments a-b (broadcast [..., 2])."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-300), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def polygon_clearances(boxes: np.ndarray, hull: np.ndarray) -> np.ndarray:
    """[B]: the distance between each convex polygon boxes[b] [V, 2] and the convex polygon `hull` [H, 2]
    (both counter-clockwise), negative by the penetration depth where they overlap (the least overlap
    over the separating-axis candidates: every edge normal of either)."""
    edges_h = np.roll(hull, -1, axis=0) - hull
    edges_b = np.roll(boxes, -1, axis=1) - boxes
    normals = np.concatenate(
        [
            np.broadcast_to(np.stack([edges_h[:, 1], -edges_h[:, 0]], -1), (len(boxes), len(hull), 2)),
            np.stack([edges_b[..., 1], -edges_b[..., 0]], -1),
        ],
        axis=1,
    )  # [B, A, 2] outward for counter-clockwise polygons
    normals = normals / np.linalg.norm(normals, axis=-1, keepdims=True)
    on_b = np.einsum("bvc,bac->bav", boxes, normals)
    on_h = np.einsum("hc,bac->bah", hull, normals)
    gap = np.maximum(on_b.min(-1) - on_h.max(-1), on_h.min(-1) - on_b.max(-1)).max(axis=1)  # [B]
    # Apart: the nearest pair among each polygon's vertices against the other's edges.
    hull_next = np.roll(hull, -1, axis=0)
    box_next = np.roll(boxes, -1, axis=1)
    d_bh = _segment_distances(boxes[:, :, None], hull[None, None], hull_next[None, None]).min(axis=(1, 2))
    d_hb = _segment_distances(hull[None, :, None], boxes[:, None], box_next[:, None]).min(axis=(1, 2))
    return np.where(gap > 0, np.minimum(d_bh, d_hb), gap)


def _box_polygons(bases: np.ndarray, base_size) -> np.ndarray:
    """[..., 4, 2]: each base pose's box outline in x, y, counter-clockwise."""
    hx, hy = 0.5 * float(base_size[0]), 0.5 * float(base_size[1])
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = np.cos(bases[..., 2]), np.sin(bases[..., 2])
    x = bases[..., None, 0] + local[:, 0] * c[..., None] - local[:, 1] * s[..., None]
    y = bases[..., None, 1] + local[:, 0] * s[..., None] + local[:, 1] * c[..., None]
    return np.stack([x, y], axis=-1)


def validate(
    robot: Robot,
    base_z: np.ndarray,
    bases: np.ndarray,
    joints: np.ndarray,
    waypoint_of: list[list[tuple[int, int] | None]],
    waypoints: list[np.ndarray],
    normals: list[np.ndarray],
    fixed_bases: list[np.ndarray | None],
    model: PartModel,
    limits: Limits = DEFAULT_LIMITS,
    labels: list[str] | None = None,
    times: np.ndarray | None = None,
    due=None,
) -> Report:
    """bases [T, n, 3], joints [T, n, 6]; waypoint_of[t][i] = (tool-path, m) when AIR i is active at step t;
    waypoints and normals [M_k, 3] per tool-path; fixed_bases[i] = [x, y, yaw] of a fixed base. With the
    step times [T] and `due` (execution.schedule_visits), the plan as a whole is checked too."""
    T, n = joints.shape[:2]
    sp = robot.spheres
    names = np.array(sp.link_names)
    on_part, not_base = (names != "roller") & (names != "base_top"), names != "base_top"
    radii = sp.radii
    labels = labels or [str(k) for k in range(len(waypoints))]
    tf = link_transforms(robot.chain, joints, bases, np.broadcast_to(base_z, (T, n)))  # [T, n, L, 4, 4]
    centers = sphere_centers(robot, tf)  # [T, n, S, 3]

    # Every clearance-like value per step and AIR ([T, n], at least 0), vectorised over the whole plan.
    values: dict[str, np.ndarray] = {}
    values["joint_limit_margin"] = np.min(np.minimum(joints - robot.lower, robot.upper - joints), axis=-1)
    own = least_self_clearance(robot, centers)
    if own is not None:
        values["self_clearance"] = own
    part = model.surface.clearances(centers[:, :, on_part].reshape(-1, 3), np.tile(radii[on_part], T * n))
    values["part_clearance"] = part.reshape(T, n, -1).min(axis=-1)
    if len(model.obstacles):
        dist, _ = cKDTree(model.obstacles).query(centers.reshape(-1, 3))
        values["obstacle_clearance"] = (dist.reshape(T, n, -1) - radii).min(axis=-1)
    values["floor_clearance"] = np.min(centers[:, :, not_base, 2] - radii[not_base], axis=-1)
    values["fixture_clearance"] = polygon_clearances(
        _box_polygons(bases, robot.base_size).reshape(-1, 4, 2), model.hull
    ).reshape(T, n)
    air = np.full((T, n, n), np.inf)
    for i in range(n):
        for j in range(i + 1, n):
            air[:, i, j] = air[:, j, i] = least_pair_clearance(centers[:, i], centers[:, j], radii)
    fixed = np.zeros((T, n))  # a fixed base's distance from where it stands
    for i, pose in enumerate(fixed_bases):
        if pose is not None:
            fixed[:, i] = [base_change(bases[t, i], pose) for t in range(T)]

    rows: list[tuple[int, int, int, dict]] = []  # (step, AIR, constraint's rank, row): the report's order
    worst: dict[str, float] = {}
    rank = {name: r for r, name in enumerate(CONSTRAINTS)}

    def add(name, value, bound, step, i, **extra):
        row = {"step": int(step), "air": int(i), "constraint": name, "value": float(value), "bound": float(bound)}
        rows.append((int(step), int(i), rank[name], {**row, **extra}))

    def record(name, value, bound, kind, step, i, **extra):
        """One value at one step and AIR, against its bound (kind "max": at most, "min": at least)."""
        better = max if kind == "max" else min
        worst[name] = value if name not in worst else better(worst[name], value)
        if (value > bound) if kind == "max" else (value < bound):
            add(name, value, bound, step, i, **extra)

    for name, value in values.items():  # [T, n] each, at least 0
        worst[name] = float(value.min())
        for step, i in np.argwhere(value < 0.0):
            add(name, value[step, i], 0.0, step, i)
    if n > 1:
        worst["air_clearance"] = float(air.min())
        for step, i, j in np.argwhere(air < 0.0):
            if i < j:
                add("air_clearance", air[step, i, j], 0.0, step, i, other_air=int(j))
    if any(pose is not None for pose in fixed_bases):
        worst["fixed_base_motion"] = float(fixed.max())
        for step, i in np.argwhere(fixed > BASE_TOLERANCE):
            add("fixed_base_motion", fixed[step, i], BASE_TOLERANCE, step, i)

    d_lo, d_hi = limits.deformation
    path_base: list[tuple[int, np.ndarray] | None] = [None] * n
    worst["base_motion_in_toolpath"] = 0.0
    for step in range(T):
        for i in range(n):
            active = waypoint_of[step][i]
            if active is None:
                continue
            k, m = active
            where = {"waypoint": f"{labels[k]}/{m}"}
            if m == 0 or path_base[i] is None or path_base[i][0] != k:
                path_base[i] = (k, bases[step, i].copy())
            else:
                dev = base_change(bases[step, i], path_base[i][1])
                record("base_motion_in_toolpath", dev, BASE_TOLERANCE, "max", step, i, **where)
            x_s = laying_direction(waypoints[k], normals[k], m)
            v = roller_values(tf[step, i, -1], waypoints[k][m], normals[k][m], x_s, robot.roller_radius)
            record("position_error", v["position_error"], limits.position, "max", step, i, **where)
            record("deformation_min", v["deformation"], d_lo, "min", step, i, **where)
            record("deformation_max", v["deformation"], d_hi, "max", step, i, **where)
            record("yaw_error", abs(v["yaw_error"]), limits.orientation, "max", step, i, **where)
            record("roll_error", abs(v["roll_error"]), limits.orientation, "max", step, i, **where)
            record("approach_deg", v["approach_deg"], limits.pitch_deg, "max", step, i, **where)

    complete = None
    if due is not None:
        plan_rows, plan_worst, complete = execution_rows(times, bases, joints, waypoint_of, due, labels)
        worst.update(plan_worst)
        rows += [(r["step"], r["air"], rank[r["constraint"]], r) for r in plan_rows]
    rows.sort(key=lambda r: r[:3])
    violations = [r[3] for r in rows]
    checked = {
        "steps": int(T),
        "airs": int(n),
        "active_poses": sum(v is not None for row in waypoint_of for v in row),
        "part_model": model.source,
    }
    if complete is not None:
        checked["complete"] = bool(complete)
        checked["waypoints_due"] = sum(len(d) for d in due)
    ordered = {k: float(worst[k]) for k in CONSTRAINTS if k in worst}
    return Report(not violations, ordered, violations, checked)


def resolve(plan, part, file: str = "plan") -> tuple[list[list[tuple[int, int] | None]], list[list[int]]]:
    """A PlanData's waypoint labels as (tool-path row, m) per step and AIR, and its sequences as rows,
    against the part; a label or a sequence the part does not have is an InputError naming `file`."""
    inst = part.instance
    check_sequences(plan.sequences, inst, len(plan.airs), file, "sequences")
    waypoint_of = []
    for t, row in enumerate(plan.waypoints):
        out = []
        for i, label in enumerate(row):
            if label is None:
                out.append(None)
                continue
            pid, _, m = str(label).rpartition("/")
            k = inst.index.get(pid)
            if k is None or not (m.isdigit() and m.isascii()) or int(m) >= int(inst.n_waypoints[k]):
                raise InputError(file, f"steps[{t}].poses[{i}].waypoint", f"no such waypoint in {inst.name}", label)
            out.append((k, int(m)))
        waypoint_of.append(out)
    return waypoint_of, [[inst.index[pid] for pid in seq] for seq in plan.sequences]


def validate_plan(plan, part, file: str = "plan", model: PartModel | None = None) -> dict:
    """The validator's report (FORMATS.md `report`) of a PlanData against its part (`file` names the plan
    in errors; `model`: the part as measured, when already built). A waypoint label or a sequence that
    the part does not have is an InputError."""
    inst = part.instance
    if inst.normals is None:
        raise InputError(
            file, "instance", f"{inst.name} has no normals: its waypoints cannot be checked", plan.instance
        )
    waypoint_of, sequences = resolve(plan, part, file)
    waypoints, normals = inst.path_waypoints, inst.path_normals
    prerequisites = [list(np.flatnonzero(inst.prerequisites[k])) for k in range(inst.n_paths)]
    waits = {inst.index[pid]: s for pid, s in plan.waits.items()}  # Stage 2's waits shift the schedule
    due = schedule_visits(waypoints, prerequisites, list(inst.layer), plan.airs, sequences, waits)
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
        fixed,
        model or PartModel.of(part),
        limits,
        list(inst.ids),
        plan.times,
        due,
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
        "fixed_base_motion": BASE_TOLERANCE,
        "base_motion_in_toolpath": BASE_TOLERANCE,
        "hold_motion": HOLD_TOLERANCE,
        "execution_order": 0,
        "schedule_error": TIME_TOLERANCE,
    }
