"""The executable motion of a plan (MODEL.md, "Executable motion"): every AIR's configuration, velocity and
acceleration at any time, from its poses at the waypoints and its transitions between tool-paths.

An AIR's configuration is [9]: its base (x m, y m, yaw rad) and its 6 joints (rad). Its motion is a sequence
of pieces in time order; outside them it holds still (before the first piece, at that piece's start):
- `Laying`: one tool-path, its waypoint poses at their step times joined in the joints by a monotone cubic
  (scipy's PCHIP slopes), and in the first and last segment by the least-peak-acceleration ramp from rest
  to the cubic's speed (`ramp`). Between two waypoints each joint stays between its two values, so the
  joint limits that hold at the waypoints hold between them; velocity is continuous, acceleration finite.
  The base stands still.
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
from scipy.interpolate import CubicHermiteSpline, PchipInterpolator

KINDS = ("hold", "laying", "retract", "lift", "drive", "lower", "approach")
MOVES = KINDS[2:]
ON_PART = ("laying", "retract", "approach")  # the roller may touch the part: it presses on it, or leaves or meets it
N_CONFIG = 9  # base x, y, yaw and 6 joints


@dataclass(frozen=True)
class MotionLimits:
    """How fast an AIR may move, and how it moves between tool-paths (MODEL.md, "Executable motion").

    Joint velocity limits come from the URDF's <limit velocity>; `joint_velocity` stands in where it has none."""

    joint_velocity: float = 1.0  # rad/s, for a joint whose URDF gives no velocity
    joint_acceleration: float = 2.0  # rad/s^2, every joint
    joint_jerk: float = 20.0  # rad/s^3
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
    sample_time: float = 0.01  # s: the motion check samples at least this densely
    sample_travel: float = 0.005  # m: and so that no sphere moves farther between two samples

    def to_json(self) -> dict:
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in self.__dict__.items()}


DEFAULT_MOTION = MotionLimits()


def coordinate_limits(limits: MotionLimits, joint_velocity: np.ndarray):
    """([6] joint velocity, [6] acceleration, [6] jerk) of the arm; the base's are scalars in `limits`."""
    v = np.asarray(joint_velocity, dtype=np.float64)
    return v, np.full_like(v, limits.joint_acceleration), np.full_like(v, limits.joint_jerk)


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


def ramp(delta: np.ndarray, slope: np.ndarray, h: float):
    """The least-peak-acceleration start from rest: per joint, covering `delta` [J] in h s and arriving at
    velocity `slope` [J], accelerating at a and then at -a, switching at tau (the bang-bang profile; 2.41 v / h
    at a constant speed v, where the cubic needs 4 v / h). Returns (a [J], tau [J], ok [J]): ok where such a
    profile exists with 0 <= tau <= h (else the cubic is kept)."""
    b = 4.0 * delta - 2.0 * slope * h
    root = np.sqrt(b * b + 4.0 * h * h * slope * slope)
    a = np.where(delta >= 0, b + root, b - root) / (2.0 * h * h)  # the root of the sign of the move
    safe = np.where(a != 0, a, 1.0)
    tau = np.where(a != 0, 0.5 * (slope / safe + h), 0.5 * h)
    ok = (tau >= 0) & (tau <= h) & ((a != 0) | (slope == 0))
    return a, tau, ok


def _ramp_values(a, tau, t):
    """(position change, velocity, acceleration) [K, J] of `ramp`'s profile at times t [K] from its start."""
    t = t[:, None]
    first = t <= tau
    late = t - tau
    p = np.where(first, 0.5 * a * t * t, 0.5 * a * tau * tau + a * tau * late - 0.5 * a * late * late)
    v = np.where(first, a * t, a * tau - a * late)
    return p, v, np.where(first, a, -a) * np.ones_like(t)


class Laying:
    """A tool-path laid: its waypoint poses [M, 9] at times [M] s. The joints: a monotone cubic (PCHIP's
    slopes) between waypoints, and in the first and last segment, where the roller starts and stops at rest,
    `ramp`'s least-peak profile up to (and down from) the cubic's speed wherever it exists (else the cubic,
    its slope 0 there)."""

    kind = "laying"

    def __init__(self, path: int, times, poses):
        self.path = int(path)
        self.times, self.poses = np.asarray(times, np.float64), np.asarray(poses, np.float64)
        self.t0, self.t1 = float(self.times[0]), float(self.times[-1])
        self.a, self.b = self.poses[0], self.poses[-1]
        self._spline, self._ramps = None, []
        if len(self.times) > 1:
            q, t = self.poses[:, 3:], self.times
            slopes = PchipInterpolator(t, q).derivative()(t) if len(t) > 2 else np.zeros_like(q)
            slopes[0] = slopes[-1] = 0.0
            self._spline = CubicHermiteSpline(t, q, slopes)
            # (segment start, its other end's time, sign of time: +1 forward from the first waypoint, -1
            # backward from the last) and the profile; one segment alone starts and stops at rest.
            h = t[1] - t[0]
            self._ramps.append((t[0], q[0], 1.0, *ramp(q[1] - q[0], slopes[1], h)))
            if len(t) > 2:
                h = t[-1] - t[-2]
                self._ramps.append((t[-1], q[-1], -1.0, *ramp(q[-2] - q[-1], -slopes[-2], h)))

    def evaluate(self, t: np.ndarray):
        t = np.asarray(t, np.float64)
        c = np.broadcast_to(self.a, (len(t), N_CONFIG)).copy()
        v, acc = np.zeros_like(c), np.zeros_like(c)
        if self._spline is None:
            return c, v, acc
        tt = np.clip(t, self.t0, self.t1)
        c[:, 3:], v[:, 3:], acc[:, 3:] = self._spline(tt), self._spline(tt, 1), self._spline(tt, 2)
        for (origin, q0, sign, a, tau, ok), inside in zip(self._ramps, self._segments(tt)):
            if not inside.any() or not ok.any():
                continue
            u = sign * (tt[inside] - origin)  # time from the waypoint where the roller is at rest
            dp, dv, da = _ramp_values(a, tau, u)
            rows = np.flatnonzero(inside)
            cols = 3 + np.flatnonzero(ok)
            c[np.ix_(rows, cols)] = (q0 + dp)[:, ok]
            v[np.ix_(rows, cols)] = (sign * dv)[:, ok]
            acc[np.ix_(rows, cols)] = da[:, ok]
        return c, v, acc

    def _segments(self, tt):
        """[K] masks of the first segment's times and (with 3 waypoints or more) the last's."""
        t = self.times
        if len(t) == 2:
            return [np.ones(len(tt), bool)]
        return [tt <= t[1], tt >= t[-2]]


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


def assemble(visits, moves: list[MoveData], limits: MotionLimits, joint_velocity, rest=None) -> AirMotion:
    """One AIR's motion from its tool-paths' visits [(k, times [M], poses [M, 9])] (`unwrapped` here) and its
    moves, in time order (what a plan file holds; planner and validator both read the motion so); `rest` [9]
    where it stands if it has neither."""
    pieces = [Laying(k, times, poses) for k, times, poses in unwrapped(visits) if len(times)]
    pieces += [Move(m.kind, m.t0, m.t1, m.a, m.b, limits, joint_velocity) for m in moves]
    return AirMotion(sorted(pieces, key=lambda p: (p.t0, p.t1)), None if rest is None else np.asarray(rest, float))
