"""The executable motion of a plan (MODEL.md, "Executable motion"): every AIR's configuration, velocity and
acceleration at any time, from its poses at the waypoints and its transitions between tool-paths.

An AIR's configuration is [9]: its base (x m, y m, yaw rad) and its 6 joints (rad). Its motion is a sequence
of pieces in time order; outside them it holds still (before the first piece, at that piece's start):
- `Laying`: one tool-path, the poses at its waypoints' step times and at the knots between them that keep
  the roller on it (planning/laying.py), joined joint by joint by the C2 cubic spline through them
  (`laying_slopes`; a monotone cubic, PCHIP's, for a joint the spline would carry past its limits).
  Velocity is continuous, acceleration finite; the base stands still.
- `Move` (a retract, lift, drive, lower or approach): a straight line in configuration space from a to b over
  [t0, t1], c(t) = a + s(t) (b - a), with s a rest-to-rest, jerk-limited time law from 0 to 1 computed by ruckig
  for one degree of freedom limited by the tightest coordinate (v_s = min over coordinates of v_d / |b_d - a_d|,
  the base's x, y together by the base speed; likewise acceleration and jerk). A move given more time than the
  law needs is stretched to it (ruckig's minimum duration); one given less plays the law faster, which breaks
  the limits by that factor (and the motion check says so).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import InputParameter, Result, Ruckig, Trajectory
from scipy.interpolate import CubicHermiteSpline, CubicSpline, PchipInterpolator, PPoly

KINDS = ("hold", "laying", "retract", "lift", "drive", "lower", "approach")
MOVES = KINDS[2:]
ON_PART = ("laying", "retract", "approach")  # the roller may touch the part: it presses on it, or leaves or meets it
N_CONFIG = 9  # base x, y, yaw and 6 joints


@dataclass(frozen=True)
class MotionLimits:
    """How fast an AIR may move, and how it moves between tool-paths (MODEL.md, "Executable motion").

    Joint velocity limits come from the URDF's <limit velocity>; `joint_velocity` stands in where it has none."""

    joint_velocity: float = 1.0  # rad/s, for a joint whose URDF gives no velocity
    joint_acceleration: float | tuple[float, ...] = 2.0  # rad/s^2: every joint, or one per joint
    joint_jerk: float | tuple[float, ...] = 20.0  # rad/s^3: every joint, or one per joint
    base_speed: float = 0.5  # m/s in x, y together
    base_acceleration: float = 0.5  # m/s^2
    base_jerk: float = 2.0  # m/s^3
    yaw_rate: float = 0.5  # rad/s
    yaw_acceleration: float = 0.5  # rad/s^2
    yaw_jerk: float = 2.0  # rad/s^3
    stand_off: float = 0.05  # m: the roller retracts this far along the normal after a tool-path, approaches from it
    lift: float = 0.25  # m: then rises this far further along it before the arm folds (transitions.py)
    carry: tuple[float, ...] | None = None  # rad: the joints while the base drives (None: transitions.carry_pose)
    route_margin: float = 0.05  # m: a driving base's box keeps this far from the part's footprint
    knot_spacing: float = 0.01  # m of chord between the knots that keep the roller on a tool-path (laying.py)
    sample_time: float = 0.01  # s: the motion check samples at least this densely
    sample_travel: float = 0.005  # m: and so that no sphere moves farther between two samples

    def to_json(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


DEFAULT_MOTION = MotionLimits()


def coordinate_limits(limits: MotionLimits, joint_velocity: np.ndarray):
    """([6] joint velocity, [6] acceleration, [6] jerk) of the arm; the base's are scalars in `limits`."""
    v = np.asarray(joint_velocity, dtype=np.float64)
    per_joint = (
        np.broadcast_to(np.asarray(x, np.float64), v.shape).copy()
        for x in (limits.joint_acceleration, limits.joint_jerk)
    )
    return (v, *per_joint)


class Move:
    """A straight move from a [9] to b [9] over [t0, t1] s (the module's docstring)."""

    def __init__(self, kind: str, t0: float, t1: float, a, b, limits: MotionLimits, joint_velocity):
        self.kind, self.t0, self.t1 = kind, float(t0), float(t1)
        self.a, self.b = np.asarray(a, np.float64), np.asarray(b, np.float64)
        delta = self.b - self.a
        jv, ja, jj = coordinate_limits(limits, joint_velocity)
        planar = float(np.hypot(delta[0], delta[1]))
        rates = []
        for lim_base, lim_yaw, lim_joint in (
            (limits.base_speed, limits.yaw_rate, jv),
            (limits.base_acceleration, limits.yaw_acceleration, ja),
            (limits.base_jerk, limits.yaw_jerk, jj),
        ):
            bounds = [lim_base / planar if planar > 0 else np.inf, lim_yaw / abs(delta[2]) if delta[2] else np.inf]
            moving = np.abs(delta[3:]) > 0
            bounds += list(lim_joint[moving] / np.abs(delta[3:][moving]))
            rates.append(min(bounds))
        self.still = not np.isfinite(rates[0])
        self.needed = 0.0
        if not self.still:
            inp = InputParameter(1)
            inp.current_position, inp.target_position = [0.0], [1.0]
            inp.max_velocity, inp.max_acceleration, inp.max_jerk = [rates[0]], [rates[1]], [rates[2]]
            otg, law = Ruckig(1), Trajectory(1)
            if otg.calculate(inp, law) not in (Result.Working, Result.Finished):
                raise ValueError(f"ruckig found no time law for a {kind} move")
            self.needed = float(law.duration)
            if self.t1 - self.t0 > self.needed:
                inp.minimum_duration = self.t1 - self.t0
                otg.calculate(inp, law)
            self._law = law
        span = self.t1 - self.t0
        self.speedup = max(1.0, self.needed / span) if span > 0 else (np.inf if self.needed > 0 else 1.0)

    def evaluate(self, t: np.ndarray):
        """(c, c', c'') [K, 9] at times t [K] within [t0, t1]."""
        t = np.asarray(t, np.float64)
        delta = self.b - self.a
        if self.still or not np.isfinite(self.speedup):
            c = np.broadcast_to(self.b if not self.still else self.a, (len(t), N_CONFIG)).copy()
            return c, np.zeros_like(c), np.zeros_like(c)
        f = self.speedup
        duration = float(self._law.duration)
        s, ds, dds = np.zeros(len(t)), np.zeros(len(t)), np.zeros(len(t))
        for r, tau in enumerate(np.clip((t - self.t0) * f, 0.0, duration)):
            p, v, a = self._law.at_time(float(tau))
            s[r], ds[r], dds[r] = p[0], v[0] * f, a[0] * f * f
        return self.a + s[:, None] * delta, ds[:, None] * delta, dds[:, None] * delta


def laying_slopes(times: np.ndarray, q: np.ndarray, lower=None, upper=None) -> np.ndarray:
    """The joints' velocities [M, J] (rad/s) at a laying's knots, joints q [M, J] at times [M] s: per joint,
    the C2 cubic spline's through them, clamped to rest at both ends (of all interpolants that start and
    stop at rest, the one of least integrated squared acceleration; it also follows a smooth joint path
    closest, O(h^4)); for a joint whose spline leaves [lower, upper] [J] between knots, PCHIP's, whose cubic
    stays between its two knots' values, so within the limits that hold at them. 0 at both ends."""
    times, q = np.asarray(times, np.float64), np.asarray(q, np.float64)
    slopes = np.zeros_like(q)
    if len(times) < 3:
        return slopes
    spline = CubicSpline(times, q, bc_type="clamped")  # every joint's in one solve
    slopes[:] = spline(times, 1)
    if lower is not None:
        turn = spline.derivative()
        for j in range(q.shape[1]):
            turns = PPoly.construct_fast(turn.c[:, :, j], turn.x).roots(extrapolate=False)  # its peaks
            values = np.concatenate([q[:, j], PPoly.construct_fast(spline.c[:, :, j], spline.x)(turns)])
            if values.min() < lower[j] or values.max() > upper[j]:
                slopes[:, j] = PchipInterpolator(times, q[:, j]).derivative()(times)
    slopes[0] = slopes[-1] = 0.0
    return slopes


class Laying:
    """A tool-path laid: the AIR's poses [K, 9] at times [K] s, its waypoints' and the knots between them
    (planning/laying.py), joined joint by joint by Hermite cubics with `laying_slopes`' velocities, the
    joint limits `lower`, `upper` [6] rad (None: unlimited). At rest at both ends; the base stands still."""

    kind = "laying"

    def __init__(self, path: int, times, poses, lower=None, upper=None):
        self.path = int(path)
        self.times, self.poses = np.asarray(times, np.float64), np.asarray(poses, np.float64)
        self.t0, self.t1 = float(self.times[0]), float(self.times[-1])
        self.a, self.b = self.poses[0], self.poses[-1]
        self._spline = None
        if len(self.times) > 1:
            q = self.poses[:, 3:]
            self._spline = CubicHermiteSpline(self.times, q, laying_slopes(self.times, q, lower, upper))

    def evaluate(self, t: np.ndarray):
        """(c, c', c'') [K, 9] at times t [K] (held at the ends outside [t0, t1])."""
        t = np.asarray(t, np.float64)
        c = np.broadcast_to(self.a, (len(t), N_CONFIG)).copy()
        v, acc = np.zeros_like(c), np.zeros_like(c)
        if self._spline is None:
            return c, v, acc
        tt = np.clip(t, self.t0, self.t1)
        inside = (t >= self.t0) & (t <= self.t1)
        c[:, 3:] = self._spline(tt)
        v[:, 3:] = self._spline(tt, 1) * inside[:, None]
        acc[:, 3:] = self._spline(tt, 2) * inside[:, None]
        return c, v, acc


@dataclass
class AirMotion:
    """One AIR's pieces (Laying and Move), in time order, none overlapping; `rest` [9]: where an AIR with no
    pieces (nothing to lay) stands."""

    pieces: list
    rest: np.ndarray | None = None

    def evaluate(self, t: np.ndarray):
        """(c, c', c'') [K, 9] and the kind's index in KINDS [K] and the piece's index (-1: holding) [K], at
        times t [K] sorted ascending."""
        t = np.asarray(t, np.float64)
        K = len(t)
        c, v, a = np.zeros((K, N_CONFIG)), np.zeros((K, N_CONFIG)), np.zeros((K, N_CONFIG))
        kind, index = np.zeros(K, int), np.full(K, -1)
        if not self.pieces:
            if self.rest is not None:
                c[:] = self.rest
            return c, v, a, kind, index
        starts = np.array([p.t0 for p in self.pieces])
        # Holding: the latest piece's end pose (before the first piece, its start pose).
        latest = np.searchsorted(starts, t, side="right") - 1
        ends = np.stack([p.b for p in self.pieces])
        c[:] = ends[np.maximum(latest, 0)]
        c[latest < 0] = self.pieces[0].a
        for j, piece in enumerate(self.pieces):
            inside = np.flatnonzero((t >= piece.t0) & (t <= piece.t1))
            if len(inside):
                c[inside], v[inside], a[inside] = piece.evaluate(t[inside])
                kind[inside], index[inside] = KINDS.index(piece.kind), j
        return c, v, a, kind, index


@dataclass(frozen=True)
class MoveData:
    """A move as a plan file holds it: its kind, times (s) and end configurations [9]."""

    kind: str
    t0: float
    t1: float
    a: tuple[float, ...]
    b: tuple[float, ...]


@dataclass(frozen=True)
class LayingData:
    """A laying as a plan file holds it: its tool-path's id, the knot times [K] s (its waypoints' step times
    among them) and the joints [K][6] rad there; the base stands where the plan's steps put it."""

    path: str
    times: tuple[float, ...]
    joints: tuple[tuple[float, ...], ...]


def laying_data(visits, ids) -> list[LayingData]:
    """One AIR's layings as a plan file holds them, from its visits with their knots [(k, times [K], poses
    [K, 9])] and the tool-paths' ids."""
    return [
        LayingData(ids[k], tuple(float(x) for x in times), tuple(tuple(float(x) for x in p[3:]) for p in poses))
        for k, times, poses in visits
    ]


def move_data(motion: AirMotion) -> list[MoveData]:
    """An AIR's moves (its pieces but the layings, which the plan's steps give)."""
    return [
        MoveData(p.kind, p.t0, p.t1, tuple(map(float, p.a)), tuple(map(float, p.b)))
        for p in motion.pieces
        if p.kind != "laying"
    ]


def air_visits(times, bases, joints, waypoint_of, n: int) -> list[list[tuple[int, np.ndarray, np.ndarray]]]:
    """Per AIR, its tool-paths in the order it lays them: (tool-path k, the times [M] s of its waypoints'
    steps, its poses [M, 9] there), from a plan's step times [T], bases [T, n, 3], joints [T, n, 6] and
    waypoint_of[t][i] = (k, m) or None."""
    out: list[list] = [[] for _ in range(n)]
    for t, row in enumerate(waypoint_of):
        for i, visit in enumerate(row):
            if visit is None:
                continue
            k, m = visit
            if m == 0 or not out[i] or out[i][-1][0] != k:
                out[i].append((k, [], []))
            out[i][-1][1].append(float(times[t]))
            out[i][-1][2].append(np.concatenate([bases[t, i], joints[t, i]]))
    return [[(k, np.array(ts), np.array(ps)) for k, ts, ps in air] for air in out]


def unwrapped(visits):
    """The visits (`air_visits`' of one AIR) with each tool-path's base yaw moved by whole turns to within
    half a turn of the tool-path's before: the yaw an AIR's motion turns through, continuously."""
    out, previous = [], None
    for k, times, poses in visits:
        poses = poses.copy()
        if previous is not None:
            poses[:, 2] += 2 * np.pi * np.round((previous - poses[0, 2]) / (2 * np.pi))
        previous = poses[0, 2]
        out.append((k, times, poses))
    return out


def assemble(visits, moves: list[MoveData], limits: MotionLimits, joint_velocity, rest=None, lower=None, upper=None):
    """One AIR's AirMotion from its tool-paths' visits [(k, times [M], poses [M, 9])] (`unwrapped` here) and
    its moves, in time order (what a plan file holds; planner and validator both read the motion so); `rest`
    [9] where it stands if it has neither; `lower`, `upper` [6] the joint limits (rad) the layings keep to."""
    pieces = [Laying(k, times, poses, lower, upper) for k, times, poses in unwrapped(visits) if len(times)]
    pieces += [Move(m.kind, m.t0, m.t1, m.a, m.b, limits, joint_velocity) for m in moves]
    return AirMotion(sorted(pieces, key=lambda p: (p.t0, p.t1)), None if rest is None else np.asarray(rest, float))
