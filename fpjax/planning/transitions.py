"""Transitions between tool-paths (MODEL.md, "Executable motion"): how each AIR leaves one tool-path and
reaches the next in the time the schedule gives it, as `motion.Move`s.

After a tool-path's last waypoint the roller retracts along the part's normal by `stand_off` and rises `lift`
further along it (both by inverse kinematics from the last pose; higher, straight up, or from farther out
where those moves come near the part); the arm folds to the carry pose (`carry_pose`); a mobile base drives
to the next tool-path's base, first straight away from the part's footprint until its box cannot touch it at
any yaw, then round the footprint's circumscribed octagon (`grown_hull`) the shortest way, and in; the arm
unfolds above the next first waypoint, comes down, and approaches along the normal. Each of these is one
straight move in configuration space, timed by ruckig. The time left over is spent waiting folded at the new
base, so that an AIR reaching over the part is there only when it works (a transition that meets another
AIR spends it elsewhere, or takes another of the clear ways: `WAITS`, `options`, planning/reroute.py). Before its first tool-path an AIR
stands folded at that tool-path's base; after its last it retracts and folds.

When the moves need more time than the window (the next start minus the last finish) they are played faster
to fit, breaking the limits by that factor; the motion check reports the transition, the time it needs and
the time it has (motion_check.transition_times).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from functools import partial

import numpy as np

from fpjax.compile_cache import Traced, fingerprint
from fpjax.kinematics.fk import link_transforms, roller_frame
from fpjax.kinematics.spheres import self_clearances, world_centers
from fpjax.planning.laying import LayingPlanner, pose_ik
from fpjax.planning.motion import (
    DEFAULT_MOTION,
    ON_PART,
    AirMotion,
    Laying,
    MotionLimits,
    Move,
    air_visits,
    laying_data,
    move_data,
    unwrapped,
)
from fpjax.planning.validate import least_self_clearance, sphere_centers
from fpjax.planning.validate import link_transforms as numpy_transforms

ORIENTATION_WEIGHTS = (0.3, 0.0)  # m: a rotation-matrix error's weight against a position error in the IK
# residual: the orientation held first, then let go (near a joint limit the roller tilts as it leaves; the
# smallest joint change then)
IK_ITERATIONS = 30
IK_TOLERANCE = 1e-6  # m: an offset pose is kept when its roller centre is this close to the target


class Offsetter:
    """The joints that move the roller by a displacement from a pose, its orientation kept where the joint
    limits allow (Gauss-Newton from that pose, inside the limits); compiled once per robot."""

    def __init__(self, robot):
        self.robot = robot
        chain = fingerprint(robot.chain)
        self._core = Traced(partial(pose_ik, robot.chain, iterations=IK_ITERATIONS), f"offset.pose_ik {chain}")
        self._frame = Traced(partial(roller_frame, robot.chain), f"offset.roller_frame {chain}")

    def __call__(self, q, yaw: float, shift_world) -> np.ndarray | None:
        """q [6] rad on a base turned by yaw; shift_world [3] m. None when no pose within the limits does it."""
        q = np.asarray(q, np.float64)
        c, s = np.cos(yaw), np.sin(yaw)
        dx, dy, dz = shift_world
        shift = np.array([c * dx + s * dy, -s * dx + c * dy, dz])
        t = np.asarray(self._frame(q))
        for weight in ORIENTATION_WEIGHTS:
            got, err, _ = self._core(
                q, np.eye(4), t[:3, 3] + shift, t[:3, :3], self.robot.lower, self.robot.upper, weight
            )
            if float(err) < IK_TOLERANCE:
                return np.asarray(got)
        return None


ROUTE_SIDES = 8  # a base drives round the footprint's circumscribed octagon: it stops at each corner it rounds,
# and the hull grown by 32-gons at its own vertices made it stop every 7 cm (the curved panel's transitions 2 s
# over their time; the dome's round footprint, one stop per vertex, 17 s)
LIFTS = (1.0, 2.0, 3.0)  # times MotionLimits.lift: the rises tried after a tool-path, the least first
STAND_OFFS = (1.0, 2.0, 3.0)  # times MotionLimits.stand_off: the retreats along the normal tried, likewise
CLEARANCE = 0.01  # m: a way of leaving a tool-path is kept when its moves keep this far from the part
SAMPLE_TURN = 0.01  # rad: no joint turns more between two of `_gaps`' samples
CARRY_STEP_DEG = 5.0  # the grid over joints 2 and 3 that `carry_pose` searches
CARRY_CLEARANCE = 0.01  # m: the carry pose's least self-clearance


def carry_pose(robot) -> np.ndarray:
    """[6] rad: the arm folded over its base, for driving: joints 2 and 3 on a grid of CARRY_STEP_DEG
    multiples (the others 0) that keeps every arm sphere as high as the upright arm's lowest one (or above
    the base's top, where that is higher: the spheres of the links below joint 2 reach below the top) and
    clear of the others by CARRY_CLEARANCE, with the least reach of any sphere from the base's axis (x, y;
    its radius included). The built-in and UR-like arms stand upright there; the KUKA-like one, whose
    shoulder is off joint 1's axis, leans back over it."""
    names = np.array(robot.spheres.link_names)
    arm = names != "base_top"
    lo, hi = robot.lower[1:3], robot.upper[1:3]
    step = np.radians(CARRY_STEP_DEG)
    axes = [np.arange(np.ceil(a / step - 1e-9), np.floor(b / step + 1e-9) + 1) * step for a, b in zip(lo, hi)]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 2)  # holds 0 exactly: upright
    q = np.zeros((len(grid), robot.chain.dof))
    q[:, 1:3] = grid
    centers = np.asarray(world_centers(robot.spheres, link_transforms(robot.chain, q)))  # [G, S, 3]
    radii = robot.spheres.radii
    reach = np.max(np.hypot(centers[:, arm, 0], centers[:, arm, 1]) + radii[arm], axis=1)
    low = np.min(centers[:, arm, 2] - radii[arm], axis=1)
    zero = np.all(grid == 0.0, axis=1)
    upright = low[zero][0] if zero.any() else 0.0
    self_gap = (
        np.asarray(self_clearances(robot.spheres, centers)).min(axis=-1) if len(robot.spheres.self_pairs) else np.inf
    )
    ok = (low >= min(0.0, upright) - 1e-9) & (self_gap >= CARRY_CLEARANCE)
    if not ok.any():
        return np.zeros(robot.chain.dof)
    score = np.where(ok, reach + 1e-6 * np.abs(grid).sum(axis=1), np.inf)  # ties: the least bent
    return q[int(np.argmin(score))]


def grown_hull(hull: np.ndarray, distance: float, sides: int = ROUTE_SIDES) -> np.ndarray:
    """[V <= sides, 2] counter-clockwise: the convex polygon of `sides` edge directions (every 360 / sides deg)
    that holds every point within `distance` m of the convex polygon `hull` [H, 2], each edge touching that
    grown hull. Few corners: a driving base stops at each one it rounds."""
    angles = 2 * np.pi * np.arange(sides) / sides
    normals = np.stack([np.cos(angles), np.sin(angles)], -1)  # outward, counter-clockwise
    offsets = np.max(hull @ normals.T, axis=0) + distance  # [sides]: the support of the grown hull
    corners = []
    for e in range(sides):  # each vertex where an edge meets the next one
        n = np.stack([normals[e], normals[(e + 1) % sides]])
        corners.append(np.linalg.solve(n, [offsets[e], offsets[(e + 1) % sides]]))
    return np.array(corners)


def crossings(p: np.ndarray, q: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """[...]: whether each segment p-q (endpoints [..., 2]) passes through the convex polygon's interior
    (Cyrus-Beck clipping against every edge, all segments at once)."""
    p, q = np.asarray(p, np.float64), np.asarray(q, np.float64)
    d = q - p
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], -1)  # outward for counter-clockwise polygons
    num = np.einsum("ec,...ec->...e", normals, polygon - p[..., None, :])  # [..., E]
    den = np.einsum("ec,...c->...e", normals, d)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    parallel = np.abs(den) < 1e-15
    lo = np.max(np.where(~parallel & (den < 0), t, 0.0), axis=-1)
    hi = np.min(np.where(~parallel & (den > 0), t, 1.0), axis=-1)
    outside = np.any(parallel & (num <= 0), axis=-1)  # parallel to an edge, and beyond it
    return ~outside & ((np.clip(hi, 0, 1) - np.clip(lo, 0, 1)) * np.linalg.norm(d, axis=-1) > 1e-9)


def route(a: np.ndarray, b: np.ndarray, polygon: np.ndarray) -> list[np.ndarray]:
    """The shortest path [P, 2] from a to b (both outside the convex polygon [V, 2]) that does not pass through
    it: a, the polygon's vertices it goes round (pushed 1 um out), b (Dijkstra over the visibility graph)."""
    centre = polygon.mean(axis=0)
    spread = np.maximum(np.linalg.norm(polygon - centre, axis=1, keepdims=True), 1e-12)
    corners = centre + (polygon - centre) * (1 + 1e-6 / spread)
    nodes = np.concatenate([np.asarray(a, float)[None], np.asarray(b, float)[None], corners])
    open_ = ~crossings(nodes[:, None], nodes[None], polygon)  # [N, N]
    length = np.linalg.norm(nodes[:, None] - nodes[None], axis=-1)
    dist, before, heap = {0: 0.0}, {}, [(0.0, 0)]
    while heap:
        d, u = heapq.heappop(heap)
        if u == 1:
            break
        if d > dist.get(u, np.inf):
            continue
        for w in np.flatnonzero(open_[u]):
            w = int(w)
            nd = d + float(length[u, w])
            if w != u and nd < dist.get(w, np.inf):
                dist[w], before[w] = nd, u
                heapq.heappush(heap, (nd, w))
    if 1 not in dist:
        return [nodes[0], nodes[1]]
    path, u = [1], 1
    while u != 0:
        u = before[u]
        path.append(u)
    return [nodes[u] for u in reversed(path)]


def _outside(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The point pushed straight away from the convex polygon's nearest edge until it lies outside (itself if
    it does)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    normals = np.stack([edges[:, 1], -edges[:, 0]], -1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    depth = np.einsum("ec,ec->e", polygon - point, normals)  # > 0 for every edge: inside
    if np.any(depth <= 0):
        return point
    e = int(np.argmin(depth))
    return point + (depth[e] + 1e-6) * normals[e]


WAITS = ("folded", "early", "high", "above", "retracted", "lifted")  # where a transition spends its spare
# time: folded at the next base before it unfolds (the default: over the part only to work), folded before it
# drives, at the top of the way onto the next tool-path, at its stand-off over the first waypoint, at the
# stand-off over the last waypoint, at the top of the way off it (planning/reroute.py tries them in turn)


@dataclass(frozen=True)
class Window:
    """One transition of AIR `air`: from pose a [9] (a last waypoint's; None before its first tool-path) at
    t0 s to pose b [9] (a first waypoint's; None after its last) by t1 s (None: as soon as it can), with
    the part's normals [3] there."""

    air: int
    t0: float
    t1: float | None
    a: np.ndarray | None
    normal_a: np.ndarray | None
    b: np.ndarray | None
    normal_b: np.ndarray | None


class TransitionPlanner:
    """Every AIR's motion for a plan's poses (the module's docstring)."""

    def __init__(self, robot, base_z, hull: np.ndarray, surface=None, limits: MotionLimits = DEFAULT_MOTION):
        """base_z [n] m: each AIR's base top height; hull [H, 2]: the part's footprint, counter-clockwise;
        surface: the part's triangles (fpjax.triangles.Surface), against which each way of leaving a tool-path
        is tried (the lifts of LIFTS, the first clear one kept); None: the first taken unchecked."""
        self.robot, self.limits, self.surface = robot, limits, surface
        self.base_z = np.asarray(base_z, np.float64)
        self.velocity = robot.joint_velocity(limits.joint_velocity)
        half = 0.5 * np.hypot(robot.base_size[0], robot.base_size[1])  # the base box's circumscribed radius
        self.hull = np.asarray(hull, np.float64)
        self.polygon = grown_hull(self.hull, half + limits.route_margin)
        self.carry = carry_pose(robot) if limits.carry is None else np.asarray(limits.carry, np.float64)
        self.offset = Offsetter(robot)
        self._ways: dict[tuple, tuple[list, bool]] = {}  # `way_off`'s answers, by pose
        self._all_ways: dict[tuple, list] = {}  # `ways`' answers, by pose

    def _move(self, kind, a, b, t0=0.0, t1=0.0):
        return Move(kind, t0, t1, a, b, self.limits, self.velocity)

    def leave(self, pose, normal, air: int = 0) -> list[tuple[str, np.ndarray]]:
        """The knots (kind of the move that reaches it, pose [9]) from a last waypoint's pose [9] of AIR `air`
        to the carry pose at its base: retract `stand_off` along the normal [3], rise `lift` further along it,
        fold. Where those moves come within CLEARANCE of the part or the arm's spheres overlap: the rise twice
        and three times as far, then straight up, and then all again from twice and three times the
        stand-off (the first clear one; else the one whose least clearance, from the part or of the arm from
        itself, is greatest)."""
        return self.way_off(pose, normal, air)[0]

    def way_off(self, pose, normal, air: int = 0) -> tuple[list[tuple[str, np.ndarray]], bool]:
        """(`leave`'s knots, whether they keep CLEARANCE from the part and the arm's spheres apart; True
        without a surface to check). Answered once per pose (to 1e-9, the yaw by whole turns aside): the
        planner asks at every placement it weighs, the motion again for the ones it keeps."""
        pose, normal = np.asarray(pose, np.float64), np.asarray(normal, np.float64)
        key = self._key(pose, normal, air)
        if key not in self._ways:
            self._ways[key] = self._way_off(pose, normal, air)
        knots, clear = self._ways[key]
        return self._at(pose, knots), clear

    def ways(self, pose, normal, air: int = 0) -> list[list[tuple[str, np.ndarray]]]:
        """Every way off a pose [9] that keeps CLEARANCE from the part and the arm's spheres apart, in the order
        `leave` tries them (its own first), each as `leave`'s knots; `way_off`'s alone when none is clear. What
        a transition re-planned around the other AIRs chooses from (planning/reroute.py); answered once per
        pose, like `way_off`."""
        pose, normal = np.asarray(pose, np.float64), np.asarray(normal, np.float64)
        key = self._key(pose, normal, air)
        if key not in self._all_ways:
            clear = [knots for knots, part, arm in self._candidates(pose, normal, air) if _is_clear(part, arm)]
            self._all_ways[key] = clear or [self.way_off(pose, normal, air)[0]]
        return [self._at(pose, knots) for knots in self._all_ways[key]]

    @staticmethod
    def _key(pose, normal, air):
        return (air, np.round(np.concatenate([pose[:2], [np.mod(pose[2], 2 * np.pi)], pose[3:], normal]), 9).tobytes())

    @staticmethod
    def _at(pose, knots):
        """The knots on this pose's base (a pose met again by whole turns of the yaw keeps its own)."""
        return [(kind, np.concatenate([pose[:3], b[3:]])) for kind, b in knots]

    def _candidates(self, pose, normal, air: int):
        """The ways off a pose [9], in the order `leave` tries them: (knots, least part clearance m, least
        self-clearance m) each (inf, inf without a surface); the fold alone where no offset pose is within
        the limits."""
        q, yaw = pose[3:], pose[2]
        up_z, normal, found = np.array([0.0, 0.0, 1.0]), np.asarray(normal), False
        for retreat in STAND_OFFS:
            up = self.offset(q, yaw, retreat * self.limits.stand_off * normal)
            if up is None:
                continue
            for direction, factor in [(d, f) for d in (normal, up_z) for f in LIFTS]:
                knots = [("retract", np.concatenate([pose[:3], up]))]
                high = self.offset(up, yaw, factor * self.limits.lift * direction)
                if high is not None:
                    knots.append(("lift", np.concatenate([pose[:3], high])))
                knots.append(("lift", np.concatenate([pose[:3], self.carry])))
                found = True
                yield (knots, *(self._gaps(pose, knots, air) if self.surface is not None else (np.inf, np.inf)))
        if not found:  # no offset pose within the limits: folded from where it lays
            knots = [("lift", np.concatenate([pose[:3], self.carry]))]
            yield (knots, *(self._gaps(pose, knots, air) if self.surface is not None else (np.inf, np.inf)))

    def _way_off(self, pose, normal, air: int) -> tuple[list[tuple[str, np.ndarray]], bool]:
        """`way_off`'s answer, found: the first clear candidate, else the one whose least clearance (from the
        part or of the arm from itself) is greatest."""
        tried = []
        for knots, part, arm in self._candidates(pose, normal, air):
            if _is_clear(part, arm):
                return knots, True
            tried.append((min(part, arm), knots))
        return max(tried, key=lambda t: t[0])[1], False

    def _gaps(self, pose, knots, air: int) -> tuple[float, float]:
        """m: along the straight moves through `knots` from `pose`, sampled so that no joint turns more than
        SAMPLE_TURN between two samples, the least clearance from the part of the spheres that must keep off
        it (not the base's; not the roller's during the retract) up to CLEARANCE (min(clearance, CLEARANCE):
        all that `_is_clear` and the least unclear way need), and the arm's least self-clearance."""
        names = np.array(self.robot.spheres.link_names)
        radii, part, arm, a = self.robot.spheres.radii, [], [np.inf], pose
        for kind, b in knots:
            count = int(np.ceil(np.max(np.abs(b[3:] - a[3:])) / SAMPLE_TURN)) + 1
            c = a + np.linspace(0.0, 1.0, count + 1)[:, None] * (b - a)
            tf = numpy_transforms(self.robot.chain, c[:, 3:], c[:, :3], np.full(len(c), self.base_z[air]))
            centers = sphere_centers(self.robot, tf)
            held = (names != "base_top") & ((names != "roller") | (kind not in ON_PART))
            points, r = centers[:, held].reshape(-1, 3), np.tile(radii[held], len(c))
            part.append(self.surface.clearances(points, r, below=CLEARANCE).min())
            own = least_self_clearance(self.robot, centers)
            if own is not None:
                arm.append(float(own.min()))
            a = b
        return float(min(part)), float(min(arm))

    def arrive(self, pose, normal, air: int = 0) -> list[tuple[str, np.ndarray]]:
        """The knots from the carry pose at a first waypoint's base to that pose [9]: `leave` backwards."""
        return _backwards(pose, self.leave(pose, normal, air))

    def drive(self, a, b) -> list[tuple[str, np.ndarray]]:
        """The knots from base a to base b [3] (the arm folded; the yaw turns by b's minus a's): out from the
        footprint, around, in."""
        out_a, out_b = _outside(a[:2], self.polygon), _outside(b[:2], self.polygon)
        path = [a[:2]] + route(out_a, out_b, self.polygon) + [b[:2]]
        path = [p for j, p in enumerate(path) if j == 0 or np.linalg.norm(p - path[j - 1]) > 1e-9]
        if len(path) == 1:
            path.append(b[:2])
        lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        turn = b[2] - a[2]
        share = lengths / lengths[-1] if lengths[-1] > 0 else np.linspace(0, 1, len(path))
        return [("drive", np.concatenate([p, [a[2] + turn * f], self.carry])) for p, f in zip(path[1:], share[1:])]

    def motion(self, visits: list[tuple[int, np.ndarray, np.ndarray]], normals, air: int = 0, rest=None) -> AirMotion:
        """AIR `air`'s motion from its visits in order: (tool-path k, times [M], poses [M, 9]) per tool-path;
        normals[k] [M_k, 3]; `rest` [9] where it stands with no visits. A transition short of time is played
        faster (motion_check.transition_times)."""
        if not visits:
            return AirMotion([], rest)
        visits = unwrapped(visits)  # the base turns the short way
        pieces = []
        for window, laying in zip(windows(visits, normals, air), visits + [None]):
            pieces += self.transition(window)
            if laying is not None:
                pieces.append(Laying(laying[0], laying[1], laying[2], self.robot.lower, self.robot.upper))
        return AirMotion(pieces)

    def transition(self, window: Window, off: int = 0, on: int = 0, wait: str = WAITS[0]) -> list[Move]:
        """The moves of a transition (`Window`), timed: off the pose a by its `off`-th way (`options`; 0:
        `leave`'s), onto b by its `on`-th way backwards, the spare time waited where `wait` (WAITS) says.
        Before the first tool-path the AIR waits folded at its base ("folded") or at the way's knots; after
        the last it leaves at once. Empty when that wait does not apply (no such knot)."""
        out = [] if window.a is None else self._option(window.a, window.normal_a, window.air, off)
        back = [] if window.b is None else _backwards(window.b, self._option(window.b, window.normal_b, window.air, on))
        if window.a is None:
            start, mid = np.concatenate([window.b[:3], self.carry]), []
        else:
            start, mid = window.a, []
            if window.b is not None and np.linalg.norm(window.a[:3] - window.b[:3]) > 1e-12:
                mid = self.drive(out[-1][1], np.concatenate([window.b[:3], self.carry]))
        if window.b is None:
            return self._place([], start, out, window.t0, None) if wait == WAITS[0] else []
        at = {
            "folded": len(out) + len(mid),
            "early": len(out) if mid else None,  # folded before it drives: only where it drives
            "high": len(out) + len(mid) + 1 if len(back) > 2 else None,
            "above": len(out) + len(mid) + len(back) - 1 if len(back) > 1 else None,
            "retracted": 1 if len(out) > 1 else None,
            "lifted": 2 if len(out) > 2 else None,
        }[wait]
        return [] if at is None else self._place([], start, out + mid + back, window.t0, window.t1, at)

    def _option(self, pose, normal, air: int, index: int):
        return self.leave(pose, normal, air) if index == 0 else self.options(pose, normal, air)[index]

    def options(self, pose, normal, air: int = 0) -> list[list[tuple[str, np.ndarray]]]:
        """The ways off a pose [9] a transition may take: `leave`'s first, then the other clear ones (`ways`)."""
        first = self.leave(pose, normal, air)
        return [first] + [w for w in self.ways(pose, normal, air) if not _same_knots(w, first)]

    def _place(self, pieces, pose, knots, t0, t1, wait_at=None):
        """Append the moves through `knots` from `pose`, starting at t0 and, when t1 is given, ending there:
        the spare time waited before knot `wait_at`, or every move played faster when there is none."""
        moves, a = [], pose
        for kind, b in knots:
            if np.max(np.abs(b - a)) > 1e-12:
                moves.append(self._move(kind, a, b))
            a = b
        durations = np.array([m.needed for m in moves])
        total = float(durations.sum())
        available = total if t1 is None else t1 - t0
        begin = np.concatenate([[0.0], np.cumsum(durations)])
        if total > available:
            scale = available / total
            begin, durations = begin * scale, durations * scale
        else:
            split = len(moves) if wait_at is None else _moves_before(knots, pose, wait_at)
            begin[split:] += available - total
        for m, b0, d in zip(moves, begin, durations):
            pieces.append(self._move(m.kind, m.a, m.b, t0 + b0, t0 + b0 + d))
        return pieces


def windows(visits, normals, air: int = 0) -> list[Window]:
    """An AIR's transitions from its visits [(k, times [M], poses [M, 9])] (`motion.unwrapped`'s) and the
    tool-paths' normals [M_k, 3]: before its first tool-path, between each two, after its last."""
    out, before = [], None
    for k, times, poses in visits:
        a = None if before is None else before[2][-1]
        normal_a = None if before is None else normals[before[0]][-1]
        t0 = 0.0 if before is None else float(before[1][-1])
        out.append(Window(air, t0, float(times[0]), a, normal_a, poses[0], normals[k][0]))
        before = (k, times, poses)
    k, times, poses = before
    out.append(Window(air, float(times[-1]), None, poses[-1], normals[k][-1], None, None))
    return out


def _backwards(pose, way) -> list[tuple[str, np.ndarray]]:
    """A way off `pose` [9] (`leave`'s knots) taken the other way: from its last knot to the pose."""
    poses = [pose] + [k[1] for k in way]
    kinds = {"retract": "approach", "lift": "lower"}
    return [(kinds[way[j][0]], poses[j]) for j in range(len(way) - 1, -1, -1)]


def _same_knots(a, b) -> bool:
    return len(a) == len(b) and all(x == y and np.array_equal(p, q) for (x, p), (y, q) in zip(a, b))


def _is_clear(part: float, arm: float) -> bool:
    return part >= CLEARANCE and arm >= 0.0


def _moves_before(knots, pose, count) -> int:
    """How many of the first `count` knots are reached by a move (a knot equal to the one before is none)."""
    a, moves = pose, 0
    for _, b in knots[:count]:
        if np.max(np.abs(b - a)) > 1e-12:
            moves += 1
        a = b
    return moves


def plan_motion(plan, part, limits: MotionLimits = DEFAULT_MOTION, model=None, ways=None, follower=None):
    """Every AIR's motion for a PlanData (fpjax.plan_file) of `part`: a PlanMotion (its `motion`), the
    layings' knots (planning/laying.py) and the moves between tool-paths. `model`: the part as the validator
    measures it (validate.PartModel), when built already; `ways`, `follower`: a TransitionPlanner and a
    LayingPlanner of the plan's robot, base heights and `limits` to use (None: new ones)."""
    from fpjax.plan_file import PlanMotion
    from fpjax.planning.validate import PartModel, resolve

    model = model or PartModel.of(part)
    inst = part.instance
    waypoint_of, _ = resolve(plan, part)
    waypoints, normals = inst.path_waypoints, inst.path_normals
    planner = ways or TransitionPlanner(plan.robot, plan.base_z, model.hull, model.surface, limits)
    follower = follower or LayingPlanner(plan.robot, limits)
    if not np.array_equal(planner.base_z, plan.base_z) or planner.limits != limits or follower.limits != limits:
        raise ValueError("plan_motion: the planners given are for other base heights or limits than the plan's")
    visits = air_visits(plan.times, plan.bases, plan.joints, waypoint_of, len(plan.airs))
    moves, layings = [], []
    for i, v in enumerate(visits):
        dense, _ = follower.knots(v, float(plan.base_z[i]), waypoints, normals)
        moves.append(tuple(move_data(planner.motion(dense, normals, i))))
        layings.append(tuple(laying_data(dense, inst.ids)))
    return PlanMotion(limits, tuple(moves), tuple(layings))
