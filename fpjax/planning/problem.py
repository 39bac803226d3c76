"""One AIR at one step of Stage 2 as a smooth constrained problem (MODEL.md, Stage 2; the paper's Eq. 13-22).

Variables x = [base x, base y, base yaw, theta_1 .. theta_6, t]: the base pose is a variable only where the
box bounds let it move (a mobile AIR at a tool-path's first waypoint); elsewhere its bounds pin it. t is
an epigraph variable: the objective is t, with every term of the max below it as an inequality, so the
max of Eq. 13 and 14 is exact and smooth (no smoothed max):

    minimise t  s.t.  w_joint |theta_q - theta_prev_q| / theta_cap_q <= t         [13]
                      w_base ||xy - xy_prev|| / BASE_TRANSLATION_CAP <= t,
                      w_base |wrap(yaw - yaw_prev)| / BASE_YAW_CAP <= t          [14]

A first waypoint is solved twice: base motion first (w_base = 1, w_joint = 0), then joint motion with the
base pinned there (the lexicographic order of MODEL.md). Constraints g(x) <= 0 and h(x) = 0:

    h: P^ee - o (3), sin(yaw error), sin(roll error)                             [20, 21]
    g: D_min - D, D - D_max; cos(45 deg) - z_R . z_S (the approach angle)         [19, 21]
       clearance margins: self pairs [16], other AIRs' spheres at this step [15], the part (no roller, no
       base), obstacles, the floor (no base) [17], the base box outside the fixture's footprint (scene.py);
       while a base is being placed, every waypoint of its tool-path within the arm's reach (`reach_rows`)
    joint limits [22] and the base's workspace are the box bounds.

The solver keeps margins inside the validator's bounds (deformation `DEFORMATION_MARGIN`, the approach angle
`ANGLE_MARGIN`, clearances
`CLEARANCE_MARGIN`, the distance field's own error on top), so a converged step passes the float64
validator, which measures exactly.
"""

from __future__ import annotations

import dataclasses
import hashlib
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property, partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.compile_cache import Traced
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.reach import REACH_FRACTION, ArmReach, arc_frames, wrist_range
from fpjax.kinematics.robots import ARM_DOF, Robot
from fpjax.kinematics.roller import roller_contact
from fpjax.kinematics.spheres import cross_clearances, self_clearances, world_centers
from fpjax.kinematics.transforms import planar_pose
from fpjax.planning.scene import Scene, base_corners

BASE_TRANSLATION_CAP = 1.0  # m: the base translation that counts as 1 in Eq. 14
BASE_YAW_CAP = 1.0  # rad: the base turn that counts as 1 in Eq. 14
PLACING_JOINT_MARGIN = 0.25  # rad
CLEARANCE_MARGIN = 0.005  # m the solver keeps between spheres, and from the floor and points
FIELD_MARGIN = (
    0.005  # m more against the part and obstacles: with CLEARANCE_MARGIN above the field's error (6.5 mm measured)
)
DEFORMATION_MARGIN = 1e-5  # m inside [D_min, D_max]
ANGLE_MARGIN = 1e-4  # rad inside the approach-angle bound
N_BASE, N_JOINTS = 3, ARM_DOF  # the robots fpjax loads are 6R arms (kinematics/robots.py)


@dataclass(frozen=True)
class Limits:
    """The paper's Table 1 bounds (MODEL.md)."""

    deformation: tuple[float, float] = (0.0, 0.02)  # m
    position: float = 1e-4  # m: || P^ee - o ||
    orientation: float = 1e-3  # rad: yaw and roll errors
    pitch_deg: float = 45.0  # the approach angle
    joint_cap: float = 1.0  # rad: theta_cap of Eq. 13, every joint


DEFAULT_LIMITS = Limits()


class StepParams(NamedTuple):
    """Everything that changes from step to step (arrays: one compiled problem serves every step)."""

    waypoint: object  # [3] o
    normal: object  # [3] n (outward)
    direction: object  # [3] x_S
    q_prev: object  # [6] joints at the previous step
    base_prev: object  # [3] base pose at the previous step
    base_z: object  # [] height of base_top
    others: object  # [O, 3] the other AIRs' sphere centres at this step (far away: none)
    others_radii: object  # [O]
    w_joint: object  # [] weight of Eq. 13
    w_base: object  # [] weight of Eq. 14
    reach_targets: object  # [R, 3, 3] wrist arcs the base must reach (the tool-path's, at a first waypoint)
    w_reach: object  # [] 1: keep those within reach (a base being placed), 0: ignore them


def _wrap(angle):
    return jnp.arctan2(jnp.sin(angle), jnp.cos(angle))


@dataclass(frozen=True)
class StepProblem:
    """The functions of one AIR's step (closed over the robot and the scene; jit them once)."""

    robot: Robot
    scene: Scene
    limits: Limits = DEFAULT_LIMITS

    @property
    def n(self) -> int:
        return N_BASE + N_JOINTS + 1

    @cached_property
    def arm(self) -> ArmReach:
        return ArmReach.of(self.robot)

    @property
    def roller_lift(self) -> float:
        """m from a waypoint to the roller's centre along n, the roller pressed to mid-range."""
        return self.robot.roller_radius - 0.5 * sum(self.limits.deformation)

    def reach_targets(self, waypoints, normals, directions) -> np.ndarray:
        """[M, 3, 3]: the wrist arc of each waypoint (kinematics/reach.py)."""
        return arc_frames(waypoints, normals, directions, self.roller_lift)

    def reach_rows(self, T, p: StepParams):
        """2 R rows: some point of each waypoint's wrist arc between the folded and the stretched arm, with
        margins, the pitch kept `ANGLE_MARGIN` inside the approach limit."""
        arm = self.arm
        pitch = np.radians(self.limits.pitch_deg) - ANGLE_MARGIN
        near, far = wrist_range(T[arm.shoulder_link, :3, 3], p.reach_targets, arm.tool, pitch, xp=jnp)
        return p.w_reach * jnp.concatenate([near - REACH_FRACTION * arm.farthest, arm.nearest / REACH_FRACTION - far])

    def _masks(self):
        """(spheres checked against the part: not the roller, which presses on it, nor the base, which the
        fixture keeps off the footprint; spheres checked against the floor: not the base)."""
        names = np.array(self.robot.spheres.link_names)
        return (names != "roller") & (names != "base_top"), names != "base_top"

    @cached_property
    def _link_transforms(self):
        """Forward kinematics as a jitted function of its own: traced once and reused (with its
        derivatives) by the dozen places a solve calls it, which otherwise retraced it each time (most
        of the kernel's tracing time)."""
        chain = self.robot.chain

        def fk(x, base_z):
            return link_transforms(chain, x[N_BASE : N_BASE + N_JOINTS], planar_pose(x[0], x[1], x[2], base_z))

        return jax.jit(fk)

    def transforms(self, x, base_z):
        return self._link_transforms(x, base_z)

    def with_fields(self, fields) -> StepProblem:
        """The same problem reading its distance fields (part, obstacles) and its footprint's half-planes
        from `fields` (`scene_arguments`): inside a jitted function they are then arguments, not
        constants compiled into the program."""
        scene = dataclasses.replace(self.scene, part_field=fields[0], obstacle_field=fields[1], footprint=fields[2])
        out = dataclasses.replace(self, scene=scene)
        for name in ("arm", "_link_transforms"):  # cached once, shared: neither reads the fields
            out.__dict__[name] = getattr(self, name)
        return out

    def centers(self, x, base_z):
        return world_centers(self.robot.spheres, self.transforms(x, base_z))

    def objective(self, x, p: StepParams):
        return x[-1]

    def equality(self, x, p: StepParams):
        return self.equality_at(self.transforms(x, p.base_z), p)

    def equality_at(self, T, p: StepParams):
        """h [5] from the link transforms T [L, 4, 4] of the pose."""
        c = roller_contact(T[-1], p.waypoint, p.normal, p.direction, self.robot.roller_radius)
        y_r = T[-1, :3, 1]
        return jnp.concatenate([c.p_end_effector - p.waypoint, jnp.stack([y_r @ p.direction, y_r @ -p.normal])])

    def pose_rows(self, T, p: StepParams) -> list:
        """The rows of `inequality` that depend on the arm's pose alone (from its link transforms T [L, 4,
        4]), in its order: the roller [3], self pairs, other AIRs, the part, the floor; obstacles last
        (when the scene has them): [roller, self, air, part, floor, obstacle or None]."""
        lim, sc, sp = self.limits, self.scene, self.robot.spheres
        c = roller_contact(T[-1], p.waypoint, p.normal, p.direction, self.robot.roller_radius)
        d_lo, d_hi = lim.deformation
        roller = jnp.stack(
            [
                d_lo + DEFORMATION_MARGIN - c.deformation,
                c.deformation - d_hi + DEFORMATION_MARGIN,
                np.cos(np.radians(lim.pitch_deg) - ANGLE_MARGIN) - T[-1, :3, 2] @ -p.normal,
            ]
        )
        centers = world_centers(sp, T)
        radii = jnp.asarray(sp.radii)
        on_part, not_base = self._masks()
        margin = CLEARANCE_MARGIN
        obstacle = None
        if sc.obstacle_field is not None:
            obstacle = margin + FIELD_MARGIN - sc.obstacle_field.clearances(centers, radii)
        return [
            roller,
            margin - self_clearances(sp, centers),
            margin - cross_clearances(centers, radii, p.others, p.others_radii).ravel(),
            margin + FIELD_MARGIN - sc.part_field.clearances(centers[on_part], radii[on_part]),
            margin - (centers[not_base, 2] - radii[not_base] - sc.floor_z),
            obstacle,
        ]

    def inequality(self, x, p: StepParams):
        lim = self.limits
        t = x[-1]
        q = x[N_BASE : N_BASE + N_JOINTS]
        dq = (q - p.q_prev) / lim.joint_cap
        motion_joint = jnp.concatenate([p.w_joint * dq - t, -p.w_joint * dq - t])
        dyaw = _wrap(x[2] - p.base_prev[2])
        dxy = jnp.sqrt(jnp.sum((x[:2] - p.base_prev[:2]) ** 2) + 1e-18)
        motion_base = jnp.stack(
            [p.w_base * dxy / BASE_TRANSLATION_CAP - t, p.w_base * jnp.abs(dyaw) / BASE_YAW_CAP - t]
        )
        T = self.transforms(x, p.base_z)
        *pose, obstacle = self.pose_rows(T, p)
        parts = [motion_joint, motion_base, *pose, self.fixture_row(x), self.reach_rows(T, p)]
        if obstacle is not None:
            parts.append(obstacle)
        return jnp.concatenate(parts)

    def inequality_names(self, n_others: int, reach_count: int) -> list[str]:
        """The name of every row of `inequality` (others: how many spheres of other AIRs)."""
        sp = self.robot.spheres
        on_part, not_base = self._masks()
        names = ["joint_motion"] * (2 * N_JOINTS) + ["base_motion"] * 2
        names += ["deformation_min", "deformation_max", "approach"]
        names += ["self_clearance"] * len(sp.self_pairs) + ["air_clearance"] * (len(sp.radii) * n_others)
        names += ["part_clearance"] * int(on_part.sum()) + ["floor_clearance"] * int(not_base.sum())
        names += ["fixture_clearance"] + ["reach"] * (2 * reach_count)
        if self.scene.obstacle_field is not None:
            names += ["obstacle_clearance"] * len(sp.radii)
        return names

    EQUALITY_NAMES = ("position_x", "position_y", "position_z", "yaw_error", "roll_error")

    def fixture_row(self, x):
        """The base box beyond one of the footprint hull's edges: the largest, over the edges, of the
        corners' smallest distance past it (a convex keep-out; exact for a box facing an edge)."""
        h = jnp.asarray(self.scene.footprint)
        c, s = jnp.cos(x[2]), jnp.sin(x[2])
        local = jnp.asarray(base_corners(self.robot.base_size))
        corners = x[:2] + local @ jnp.array([[c, s], [-s, c]])
        past = corners @ h[:, :2].T - h[:, 2]  # [corner, edge]
        return jnp.atleast_1d(CLEARANCE_MARGIN - jnp.max(jnp.min(past, axis=0)))

    def bounds(self, base, base_free: bool, placing: bool | None = None):
        """lower, upper [n]: joint limits; the base pinned at `base` or free in the workspace. While a base is
        placed (`placing`, by default when it is free) the joint limits are `PLACING_JOINT_MARGIN` tighter, so
        that the tool-path's later waypoints find room to move."""
        margin = PLACING_JOINT_MARGIN if (base_free if placing is None else placing) else 0.0
        lower = np.concatenate([np.asarray(base, float), self.robot.lower + margin, [-1e3]])
        upper = np.concatenate([np.asarray(base, float), self.robot.upper - margin, [1e3]])
        if base_free:
            ws = self.scene.workspace
            lower[:3] = [ws[0, 0], ws[1, 0], -2 * np.pi]
            upper[:3] = [ws[0, 1], ws[1, 1], 2 * np.pi]
        return lower, upper


def padded_rows(m: int, count: int) -> np.ndarray:
    """Row indices that pad a tool-path's m rows to `count` (the instance's most waypoints; at least m),
    repeating the last: every tool-path then has one shape, and a kernel compiles once for all of them."""
    return np.minimum(np.arange(max(count, m)), m - 1)


FOOTPRINT_ROWS = 256  # the footprint's half-planes are padded to a multiple of this many rows


def scene_arguments(scene) -> tuple:
    """What a kernel reads of the scene, as its arguments: (part field, obstacle field or None, [F', 3]
    footprint half-planes, padded with copies of the first to F' a multiple of FOOTPRINT_ROWS: a copy
    changes no maximum over the edges, and parts whose hulls differ in their number of edges share
    one compiled kernel)."""
    h = np.asarray(scene.footprint, np.float64)
    rows = -(-len(h) // FOOTPRINT_ROWS) * FOOTPRINT_ROWS
    footprint = jnp.asarray(np.concatenate([h, np.repeat(h[:1], rows - len(h), axis=0)]))
    return scene.part_field, scene.obstacle_field, footprint


KERNELS_KEPT = 64  # compiled kernels a process keeps (each for every shape it was called with)
_kernels: OrderedDict = OrderedDict()  # (function, problem_key) -> jitted kernel, least recently used first


def problem_key(problem: StepProblem) -> tuple:
    """What a kernel of `problem` reads besides its scene's fields: the robot's kinematics, spheres, roller
    and base (a digest of their numbers), the limits, the floor's height and whether there are obstacles.
    Problems with equal keys share their compiled kernels (`jit_with_fields`)."""
    r, ch, sp = problem.robot, problem.robot.chain, problem.robot.spheres
    digest = hashlib.sha256()
    for a in (ch.origins, ch.axes, ch.lower, ch.upper, sp.link, sp.centers, sp.radii, sp.self_pairs):
        digest.update(np.ascontiguousarray(a, np.float64).tobytes())
    digest.update(repr((ch.link_names, ch.joint_names, ch.joint_types, sp.link_names)).encode())
    digest.update(np.asarray([r.roller_radius, r.roller_length, *r.base_size], np.float64).tobytes())
    return digest.hexdigest(), problem.limits, float(problem.scene.floor_z), problem.scene.obstacle_field is None


def _function_name(fn) -> str:
    """fn's module, name and bound arguments (a partial's), as a `Traced` key: the arguments are plain values
    and frozen configurations, whose reprs say all they hold."""
    if isinstance(fn, partial):
        return f"{_function_name(fn.func)} {fn.args!r} {sorted(fn.keywords.items())!r}"
    return f"{fn.__module__}.{fn.__qualname__}"


def _function_key(fn):
    if isinstance(fn, partial):
        return fn.func, fn.args, tuple(sorted(fn.keywords.items()))
    return fn


def jit_with_fields(problem: StepProblem, fn):
    """`jax.jit` of fn(problem, *args) that passes what the problem reads of its scene as arguments
    (`scene_arguments`), not as constants compiled in: the distance fields would make every cached
    kernel tens of megabytes (the dome's 1 cm field is 26 MB), and the footprint would make the kernels
    of one part and robot differ with the part's points (a mesh read back from its STL has other hull
    edges), so that none is read back from the compilation cache.
    The jitted kernel is shared by every problem of the same `problem_key` in this process (the planner
    of a study's warm-up and of its plan, the plans of a sweep): traced once, not once per planner. It
    sees a problem whose scene holds its fields alone, so a kernel that read anything else of the scene
    (which the key does not cover) fails as it is traced."""
    key = (_function_key(fn), problem_key(problem))
    compiled = _kernels.get(key)
    if compiled is None:
        bare = dataclasses.replace(
            problem.scene,
            part_points=None,
            obstacle_points=None,
            part_field=None,
            obstacle_field=None,
            footprint=None,
            workspace=None,
        )
        view = dataclasses.replace(problem, scene=bare)

        def kernel(fields, *args):
            return fn(view.with_fields(fields), *args)

        kernel.__name__ = getattr(fn, "__name__", None) or getattr(getattr(fn, "func", None), "__name__", "kernel")
        compiled = Traced(kernel, f"{_function_name(fn)} {key[1]}")
        _kernels[key] = compiled
        while len(_kernels) > KERNELS_KEPT:
            _kernels.popitem(last=False)
    else:
        _kernels.move_to_end(key)
    fields = scene_arguments(problem.scene)
    return lambda *args: compiled(fields, *args)
