"""The roller kept on its tool-path between waypoints, and the joints that do it (MODEL.md, "Executable
motion"; docs/model.md says why each choice).

The tool-path between waypoints (`Reference`): the C2 cubic spline through the waypoints over their step
times, and through their normals; its surface frame S (x_S the spline's direction made square to the
normal, z_S = -n). The roller on it (`LayingPlanner.knots`): centre o + (r - D) n + e, orientation S R_rel,
with D, the solved poses' small residual e and R_rel = S^T R (the roller's frame in the surface frame)
blended between the waypoints' values (`_shape`), so that the path meets every solved pose exactly.
Knots every `MotionLimits.knot_spacing` m of chord, evenly along each segment, are solved by inverse
kinematics on the roller's whole frame (Gauss-Newton, batched and jitted over all of an AIR's segments,
by continuation from each segment's first waypoint, knot after knot), and joined by motion.Laying's cubic.

The time law: constant speed between waypoints (the step times lay the tool-path at v); from rest over the
first segment and to rest over the last by `start_law`, its switch chosen per tool-path for the least peak
joint acceleration along the solved joint path (`LayingPlanner._timed`), or over two by `two_segment_laws`;
where those need more than the limits, by `fitted_law`, time-optimal along the joint path itself; one
segment alone `rest_to_rest`.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np
from scipy.interpolate import CubicSpline, PchipInterpolator, make_interp_spline
from scipy.spatial.transform import Rotation, RotationSpline, Slerp

from fpjax.compile_cache import Traced, fingerprint
from fpjax.kinematics.fk import roller_frame
from fpjax.planning.motion import DEFAULT_MOTION, Laying, MotionLimits, coordinate_limits
from fpjax.planning.validate import link_transforms

FOLLOW_ITERATIONS = 12  # Gauss-Newton steps per knot, from a start a few mrad away (converges in 3 to 5)
ORIENTATION_WEIGHT = 0.3  # m: a rotation-matrix error's weight against a position error in the IK residual.
# The pitch is held to its blend too, though MODEL.md leaves it free: left free it changes knot by knot
# and shakes the joints (docs/model.md)
PROJECT_ITERATIONS = 6  # Newton steps of `Reference.project` (quadratic; from a few cm away, 3 reach 1e-12 m)
SWITCHES = np.linspace(0.1, 0.9, 17)  # start_law's switches tried at each end of a tool-path, the best kept
TURNS = np.linspace(0.1, 0.9, 5)  # two_segment_laws' f0 and f1 tried (tool-paths of 5 waypoints or more)
PASSING = np.linspace(0.6, 1.8, 7)  # and its c: the speed at the second waypoint, in laying speeds
FITTED_GRID = 201  # points along the segment at which `fitted_law` integrates its speed
SCALES = np.geomspace(0.02, 50.0, 16)  # `fitted_law`'s first acceleration scales, refined between two
SCALE_ROUNDS = 3  # times: the least scale found to 0.2 %
MAX_STEP = 0.1  # rad: the most a Gauss-Newton step moves a joint while following (a knot is 1 cm on)
POSITION_TOLERANCE = 1e-5  # m: a knot's centre farther off its point is solved again with the orientation
LOOSE = 1e-3  # weighed this much less: the centre first, the orientation only a tie-break
BATCH = 256  # knots are solved in batches of a multiple of this many (one compiled shape per multiple)
ONE_PATH_BATCH = 32  # and `peaks`' knots (one tool-path's: a knot of each segment at a time) of this many


def start_law(switch: float, h: float):
    """From rest, covering one segment (u from 0 to 1) in h s and arriving at 1 / h, the laying speed after
    it: the speed rises at a constant rate to its peak (1 + switch) / h at switch * h, then falls at a constant
    rate to 1 / h (switch = 1 / sqrt 2: the least peak of u'', (1 + sqrt 2) / h^2, where a cubic from rest
    needs 4 / h^2). Returns the law: times s [K] from the start -> (u, u', u'') [K]."""
    T = switch * h
    peak = (1.0 + switch) / h
    a1, a2 = peak / T, (peak - 1.0 / h) / (h - T)
    u_T = 0.5 * a1 * T * T

    def law(s):
        s = np.clip(np.asarray(s, np.float64), 0.0, h)
        late = s - T
        first = s <= T
        u = np.where(first, 0.5 * a1 * s * s, u_T + peak * late - 0.5 * a2 * late * late)
        return u, np.where(first, a1 * s, peak - a2 * late), np.where(first, a1, -a2)

    return law


def two_segment_laws(f0, c, f1, h0: float, h1: float, s):
    """From rest over two segments (where w from 0 to 2, the first h0 s long, the second h1 s), passing the
    second waypoint (w = 1) on time at c times the laying speed and reaching the laying speed at the third:
    in each segment the speed changes linearly to a turn at f0 h0 (f1 h1 into the second), then linearly to
    its end speed (each segment's length covered in its time). The laws [C] of f0, c, f1 [C] at times s
    [S] from the start: (w, w', w'') [C, S] (w' in segments per s: the speed jumps by h0 / h1 at the second
    waypoint, where the roller's does not), and [C] whether each law is valid (its turning speeds above 0)."""
    f0, c, f1 = (np.asarray(x, np.float64)[:, None] for x in (f0, c, f1))
    p0 = (2.0 - c * (1.0 - f0)) / h0  # the first segment's area is 1
    p1 = (1.0 + f1 - c * f1) / h1  # the second's too
    edges = [np.zeros_like(f0), f0 * h0, np.full_like(f0, h0), h0 + f1 * h1, np.full_like(f0, h0 + h1)]
    starts = [np.zeros_like(f0), p0, c / h1, p1]
    ends = [p0, c / h0, p1, np.full_like(f0, 1.0 / h1)]
    s = np.clip(np.asarray(s, np.float64)[None, :], 0.0, h0 + h1)
    w, dw, ddw, base = (np.zeros((len(f0), s.shape[1])) for _ in range(4))
    for i in range(4):
        span = edges[i + 1] - edges[i]
        a = (ends[i] - starts[i]) / span
        inside = (s >= edges[i]) & ((s < edges[i + 1]) | (i == 3))
        x = s - edges[i]
        w = np.where(inside, base + starts[i] * x + 0.5 * a * x * x, w)
        dw, ddw = np.where(inside, starts[i] + a * x, dw), np.where(inside, a, ddw)
        base = base + starts[i] * span + 0.5 * a * span * span
    return w, dw, ddw, ((p0 > 0) & (p1 > 0))[:, 0]


def fitted_law(d1, d2, h: float, acceleration, velocity, begin: float = 0.0, end: float | None = None):
    """The law over one segment (u from 0 to 1 in h s, from speed `begin` to `end` in segments per s; end
    None: 1 / h, the laying speed) that needs the least joint acceleration along its joint path: d1, d2
    [N, J] the path's dq/du and d2q/du2 at N even points of u, the joints' acceleration and velocity
    limits [J]. With x = u'^2 each joint's acceleration d1 u'' + d2 x is linear in (u'', x): the
    time-optimal law under the acceleration limits times a scale (numerical integration of the phase plane,
    as TOPP: forward from `begin` at the greatest u'' the limits allow, back from `end` at the least, the
    lower of the two and of the velocity limits; the slowest likewise, at the least u'' forward and the
    greatest back) is found for the least scale at which the fastest arrives within h and the slowest not
    before, and the two blended so that it arrives at h exactly. Returns (the
    law as `start_law`'s, the scale), or None where no scale up to 50 gives a law of h s."""
    d1, d2 = np.asarray(d1, np.float64), np.asarray(d2, np.float64)
    du = 1.0 / (len(d1) - 1)
    first, last = begin * begin, (1.0 / h if end is None else end) ** 2
    scales, best = SCALES, None
    for _ in range(SCALE_ROUNDS):
        fastest, slowest = _extremes(d1, d2, du, scales, acceleration, velocity, first, last)
        fits = np.flatnonzero((_duration(fastest, du) <= h) & (_duration(slowest, du) >= h))
        if not len(fits):
            break
        i = fits[0]
        best = (scales[i], fastest[i], slowest[i])
        if i == 0:
            break
        scales = np.geomspace(scales[i - 1], scales[i], len(SCALES))
    if best is None:
        return None
    # Exactly h: the constraints are linear in (u'', x), so a blend of the two holds within their scale.
    scale, fastest, slowest = best
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _duration(((1 - mid) * slowest + mid * fastest)[None], du)[0] > h else (lo, mid)
    x = (1 - hi) * slowest + hi * fastest
    speed = np.sqrt(x)
    dt = 2 * du / (speed[:-1] + speed[1:])
    start = np.concatenate([[0.0], np.cumsum(dt)])
    start *= h / start[-1]  # within 1e-15 already
    push = np.diff(x) / (2 * du)  # u'' of each piece: x is linear in u at a constant u''
    grid = np.arange(len(x)) * du

    def law(s):
        s = np.clip(np.asarray(s, np.float64), 0.0, h)
        i = np.clip(np.searchsorted(start, s, side="right") - 1, 0, len(dt) - 1)
        tau = s - start[i]
        return grid[i] + speed[i] * tau + 0.5 * push[i] * tau * tau, speed[i] + push[i] * tau, push[i]

    return law, float(scale)


def _extremes(d1, d2, du, scales, acceleration, velocity, first, last):
    """`fitted_law`'s fastest and slowest laws x = u'^2 [L, N] for each scale [L] of the acceleration limits,
    from x = first to last: at the greatest u'' from first and the least back from last, the lower of the
    two (each row all 0 where last cannot be reached); and at the least u'' from first and the greatest back
    from last, the higher. u'' is constant between two points (x linear in u), and every joint's limit
    holds with it at both of their ends (not only at the first, whose error grows with how fast the path
    turns)."""
    tiny = np.abs(d1) < 1e-12  # a joint the path does not move: no bound on u'', |d2 x| bounded below
    safe = np.where(tiny, 1.0, d1)
    slope = np.where(tiny, 0.0, -d2 / safe)  # [N, J]: u'' in [low + slope x, high + slope x]
    half = scales[:, None, None] * acceleration / np.abs(safe)  # [L, N, J]
    low, high = np.where(tiny, -np.inf, -half), np.where(tiny, np.inf, half)
    # The most x at which some u'' satisfies every joint: low_j + slope_j x <= high_k + slope_k x for all j, k.
    rise = slope[:, :, None] - slope[:, None, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        cross = np.where(rise > 0, (high[:, :, None, :] - low[:, :, :, None]) / rise, np.inf).min(axis=(2, 3))
        flat = np.where(tiny, scales[:, None, None] * acceleration / np.abs(d2), np.inf).min(-1)
        fast = np.where(tiny, np.inf, (velocity / np.abs(safe)) ** 2).min(-1)
    ceiling = np.minimum(np.minimum(cross, flat), fast)  # [L, N]
    L, N = ceiling.shape

    def lines(bound, other, here, there, step, unbounded):
        # A step's bound on u'' as lines in the x it starts from, a + b x: at its own point (`here`), and at
        # the point it goes to (`there`), where x moves on by step * 2 u'' du; dividing by p = 1 - step 2 du
        # slope there flips the bound (the other one's line) where p < 0; `unbounded` where p = 0.
        with np.errstate(invalid="ignore", divide="ignore"):
            p = 1.0 - step * 2 * du * slope[there]
            far = np.where(p > 0, bound[:, there], np.where(p < 0, other[:, there], np.nan)) / p
            a = np.concatenate([bound[:, here], far], -1)
            b = np.concatenate([slope[here], np.where(p != 0, slope[there] / p, 0.0)], -1)
        return np.nan_to_num(a, nan=unbounded), b

    ahead, behind = slice(0, N - 1), slice(1, N)
    most_on, least_on = lines(high, low, ahead, behind, 1.0, np.inf), lines(low, high, ahead, behind, 1.0, -np.inf)
    least_back = lines(low, high, behind, ahead, -1.0, -np.inf)
    most_back = lines(high, low, behind, ahead, -1.0, np.inf)
    on = np.zeros((2, L, N))  # from first: the fastest, the slowest
    back = np.zeros((2, L, N))  # back from last: likewise
    on[:, :, 0] = np.minimum(first, ceiling[:, 0])
    back[:, :, -1] = np.minimum(last, ceiling[:, -1])
    for i in range(N - 1):
        j = N - 2 - i
        rate = np.stack(
            [
                np.min(most_on[0][:, i] + most_on[1][i] * on[0, :, i, None], -1),
                np.max(least_on[0][:, i] + least_on[1][i] * on[1, :, i, None], -1),
            ]
        )
        on[:, :, i + 1] = np.clip(on[:, :, i] + 2 * du * rate, 0.0, ceiling[:, i + 1])
        rate = np.stack(
            [
                np.max(least_back[0][:, j] + least_back[1][j] * back[0, :, j + 1, None], -1),
                np.min(most_back[0][:, j] + most_back[1][j] * back[1, :, j + 1, None], -1),
            ]
        )
        back[:, :, j] = np.clip(back[:, :, j + 1] - 2 * du * rate, 0.0, ceiling[:, j])
    fastest, slowest = np.minimum(on[0], back[0]), np.maximum(on[1], back[1])
    reached = (on[0, :, -1] >= last * (1 - 1e-9)) & (back[0, :, 0] >= first * (1 - 1e-9))
    fastest[~reached] = 0.0
    slowest[~reached] = 0.0
    return fastest, slowest


def _duration(x, du):
    """The time [L] s of laws x = u'^2 [L, N] (u'' constant between the points; inf where one stops)."""
    speed = np.sqrt(x)
    with np.errstate(divide="ignore"):
        return np.sum(2 * du / (speed[:, :-1] + speed[:, 1:]), axis=1)


def rest_to_rest(h: float):
    """A one-segment tool-path: from rest to rest in h s, accelerating at 4 / h^2 to its middle and then
    decelerating (the least peak of u''). Returns the law as `start_law`."""

    def law(s):
        f = np.clip(np.asarray(s, np.float64), 0.0, h) / h
        first = f <= 0.5
        u = np.where(first, 2 * f * f, 1 - 2 * (1 - f) ** 2)
        return u, np.where(first, 4 * f, 4 * (1 - f)) / h, np.where(first, 4.0, -4.0) / (h * h)

    return law


class Reference:
    """A tool-path as the roller follows it (the module's docstring), from its waypoints' step times [M] s,
    waypoints [M, 3] m and normals [M, 3]: C2 cubic splines through the waypoints and through their normals
    over the step times (straight lines with one segment)."""

    def __init__(self, times, waypoints, normals):
        self.times = np.asarray(times, np.float64)
        w, n = np.asarray(waypoints, np.float64), np.asarray(normals, np.float64)
        if len(self.times) > 2:
            self._point, self._normal = CubicSpline(self.times, w), CubicSpline(self.times, n)
        else:
            self._point, self._normal = make_interp_spline(self.times, w, k=1), make_interp_spline(self.times, n, k=1)

    def project(self, points, tau):
        """tau [K]: where along the tool-path (its constant-speed time) each point [K, 3] is nearest, by
        Newton's method from the guesses tau [K] (the point's own time: the roller is never a segment away
        from its place), within the tool-path."""
        tau = np.asarray(tau, np.float64).copy()
        for _ in range(PROJECT_ITERATIONS):
            away = points - self._point(tau)
            d1, d2 = self._point(tau, 1), self._point(tau, 2)
            slope = np.sum(d1 * d1, -1) - np.sum(away * d2, -1)
            tau = np.clip(tau + np.sum(away * d1, -1) / slope, self.times[0], self.times[-1])
        return tau

    def frame(self, tau):
        """At constant-speed times tau [K]: (the point o [K, 3] m, the surface frame S [K, 3, 3] of MODEL.md:
        columns x_S, the laying direction, y_S = z_S x x_S and z_S = -n)."""
        tau = np.asarray(tau, np.float64)
        n = self._normal(tau)
        n /= np.linalg.norm(n, axis=-1, keepdims=True)
        x = self._point(tau, 1)
        x -= np.sum(x * n, -1, keepdims=True) * n
        x /= np.linalg.norm(x, axis=-1, keepdims=True)
        return self._point(tau), np.stack([x, np.cross(-n, x), -n], axis=-1)


def pose_ik(
    chain, q0, root, target_p, target_r, lower, upper, weight, iterations: int = FOLLOW_ITERATIONS, max_step=np.inf
):
    """Gauss-Newton from q0 [6] to the roller frame (centre target_p [3], orientation target_r [3, 3]) on a
    base whose frame is root [4, 4] (the identity: the chain's own), inside [lower, upper] (a joint at a limit that
    a step would push past it is held there, the others solve without it); `weight` (m) weighs a
    rotation-matrix error against a position error; a step moves no joint more than max_step rad. Returns
    (q [6], the centre's distance from target_p m, the largest entry of the orientation's error)."""

    def residual(q):
        t = roller_frame(chain, q, root)
        return jnp.concatenate([t[:3, 3] - target_p, weight * (t[:3, :3] - target_r).reshape(-1)])

    def step(jac, r):
        return jnp.linalg.solve(jac.T @ jac + 1e-12 * jnp.eye(jac.shape[1]), jac.T @ r)

    def body(_, q):
        r, jac = residual(q), jax.jacfwd(residual)(q)
        dq = step(jac, r)
        held = ((q <= lower + 1e-12) & (dq > 0)) | ((q >= upper - 1e-12) & (dq < 0))
        dq = jnp.where(held, 0.0, step(jnp.where(held[None, :], 0.0, jac), r))
        dq = dq * jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(dq)), 1e-300))
        return jnp.clip(q - dq, lower, upper)

    q = jax.lax.fori_loop(0, iterations, body, q0)
    t = roller_frame(chain, q, root)
    return q, jnp.linalg.norm(t[:3, 3] - target_p), jnp.max(jnp.abs(t[:3, :3] - target_r))


class LayingPlanner:
    """Every AIR's laying knots for a plan's poses (the module's docstring); compiled once per robot."""

    def __init__(self, robot, limits: MotionLimits = DEFAULT_MOTION):
        self.robot, self.limits = robot, limits
        self._velocity, self._acceleration, _ = coordinate_limits(limits, robot.joint_velocity(limits.joint_velocity))
        chain = fingerprint(robot.chain)  # what the programs hold besides this module's constants
        core = partial(pose_ik, robot.chain, weight=ORIENTATION_WEIGHT, max_step=MAX_STEP)
        self._solve = Traced(jax.vmap(core, in_axes=(0, 0, 0, 0, None, None)), f"laying.pose_ik {chain}")
        loose = partial(pose_ik, robot.chain, weight=ORIENTATION_WEIGHT * LOOSE, max_step=MAX_STEP)
        self._solve_loose = Traced(jax.vmap(loose, in_axes=(0, 0, 0, 0, None, None)), f"laying.loose {chain}")

    def knots(self, visits, base_z: float, waypoints, normals, batch: int = BATCH):
        """One AIR's visits [(k, times [M], poses [M, 9])] (motion.air_visits, every waypoint of each
        tool-path, in order) on bases at height base_z m, the tool-paths' waypoints and normals [M_k, 3]:
        the same visits with the knots in between, (k, times [K], poses [K, 9]), and the largest IK
        residuals over the knots (the centre's, m; the orientation's, a rotation-matrix entry). The knots'
        solves are padded to a multiple of `batch` lanes."""
        plans, starts, depth, roots, targets_p, targets_r = [], [], [], [], [], []
        r = self.robot.roller_radius
        for k, times, poses in visits:
            w, nrm = np.asarray(waypoints[k], np.float64), np.asarray(normals[k], np.float64)
            M = len(times)
            if M != len(w):
                raise ValueError(f"tool-path {k}: {M} waypoints visited of {len(w)}")
            tf = link_transforms(self.robot.chain, poses[:, 3:], poses[:, :3], np.full(M, base_z))
            frames = tf[:, -1]  # [M, 4, 4]: the solved roller frames
            centre = frames[:, :3, 3]
            deformation = r - np.sum((centre - w) * nrm, axis=-1)
            residual = centre - (w + (r - deformation)[:, None] * nrm)
            reference = Reference(times, w, nrm)
            _, surface = reference.frame(times)
            relative = np.einsum("mji,mjk->mik", surface, frames[:, :3, :3])  # S^T R: pitch, mostly
            shape = _shape(times, relative, deformation, residual)
            rows = [(0.0, None)]  # (u: segment index + fraction, knot index in the batch or None: a waypoint)
            for m in range(M - 1):
                h = times[m + 1] - times[m]
                count = max(2, int(np.ceil(np.linalg.norm(w[m + 1] - w[m]) / self.limits.knot_spacing)))
                u = np.arange(1, count) / count
                tau = times[m] + u * h  # the knots evenly along the segment
                o, s_frame = reference.frame(tau)
                turn, d, e = shape(tau)
                first = len(starts)
                starts.extend(np.broadcast_to(poses[m, 3:], (len(u), 6)))  # the first knot's; the rest continue
                depth.extend(range(len(u)))
                roots.extend(np.broadcast_to(tf[0, 0], (len(u), 4, 4)))
                targets_p.extend(o - (r - d)[:, None] * s_frame[:, :, 2] + e)  # z_S = -n
                targets_r.extend(s_frame @ turn)
                rows += [(m + u[j], first + j) for j in range(len(u))] + [(m + 1.0, None)]
            plans.append((k, times, poses, rows))
        solved, worst = self._continued(starts, np.array(depth, int), roots, targets_p, targets_r, batch)
        out = []
        for k, times, poses, rows in plans:
            waypoint = iter(poses)
            knots = np.array(
                [next(waypoint) if j is None else np.concatenate([poses[0, :3], solved[j]]) for _, j in rows]
            )
            t, q = self._timed(times, np.array([u for u, _ in rows]), knots[:, 3:])
            q[[u == int(u) for u, _ in rows]] = poses[:, 3:]  # the waypoints exactly
            out.append((k, t, np.concatenate([knots[:, :3], q], axis=1)))
        return out, worst

    def peaks(self, k: int, times, poses, base_z: float, waypoints, normals) -> tuple[float, float]:
        """Tool-path k laid through its waypoints' poses [M, 9] at times [M] s (one base pose), as `knots`
        and motion.Laying lay it: its joints' largest velocity and acceleration, each over its limit (the
        most of any joint), sampled every quarter of `sample_time`. Above 1: the motion check reports it."""
        ((_, t, q),), _ = self.knots(
            [(k, np.asarray(times, np.float64), np.asarray(poses, np.float64))],
            base_z,
            waypoints,
            normals,
            ONE_PATH_BATCH,
        )
        lay = Laying(k, t, q, self.robot.lower, self.robot.upper)
        count = int(np.ceil((lay.t1 - lay.t0) / (0.25 * self.limits.sample_time))) + 1
        _, velocity, acceleration = lay.evaluate(np.linspace(lay.t0, lay.t1, count))
        return (
            float(np.max(np.abs(velocity[:, 3:]) / self._velocity)),
            float(np.max(np.abs(acceleration[:, 3:]) / self._acceleration)),
        )

    def _timed(self, times, where, q):
        """The knots in time, from where they lie (where [K]: segment index + fraction, waypoints at the
        whole numbers) and their joints q [K, 6]: inner segments at constant speed; over the first and the
        last, the `start_law` (mirrored: the stop) of SWITCHES whose joints' peak acceleration, as ratios to
        their limits, is least along the joint path's own shape (q' u'' + q'' u'^2, a spline of q over
        where), its knots moved to even times (their joints from that spline: the law would crowd them near
        rest); one segment alone `rest_to_rest`. Returns (times [K] s, joints [K, 6])."""
        M = len(times)
        h = np.diff(times)
        m = np.minimum(where.astype(int), M - 2)
        geometry = CubicSpline(where, q)
        if M == 2:
            law = rest_to_rest(h[0])
            s = np.linspace(0.0, h[0], len(where))
            return times[0] + s, self._inside(geometry(law(s)[0]))
        out_t, out_q = times[m] + (where - m) * h[m], q.copy()
        for sign in (1.0, -1.0):
            options = self._starts(geometry, times, sign)
            # The laws' own peaks ignore the spline through the knots, which rounds each jump in u'' (down for
            # one segment, up for two, by up to a quarter): the option kept is the one whose laying needs less.
            laid = [self._laid(out_t, out_q, where, times, geometry, spans, law, sign, M) for spans, law in options]
            if min(p for _, _, p in laid) > 1.0:  # none within the limits: the laws fitted to this path too
                more = self._fitted(geometry, times, sign)
                laid += [self._laid(out_t, out_q, where, times, geometry, spans, law, sign, M) for spans, law in more]
            peaks = [p for _, _, p in laid]
            out_t, out_q, _ = laid[int(np.argmin(peaks))]
        return out_t, out_q

    def _inside(self, q):
        """Joints [K, 6] clipped to the arm's limits: the spline through knots at a limit (a joint the IK held
        there) overshoots it between them."""
        return np.clip(q, self.robot.lower, self.robot.upper)

    def _starts(self, geometry, times, sign):
        """The starts tried at a tool-path's first waypoint (sign 1) or, mirrored, its last (sign -1), along
        the joint path `geometry` (a spline of q over where) with waypoints at times [M]: [(segments from the
        rest end, law)], the `start_law` of SWITCHES whose own peak joint acceleration is least and, with 5
        waypoints or more, likewise the `two_segment_laws` of TURNS x PASSING x TURNS. A law maps times s
        [S] from the rest end to (where from it, its first and second derivatives)."""
        M = len(times)
        h = np.diff(times)
        end = 0 if sign > 0 else M - 2
        s = np.linspace(0.0, h[end], 201)
        best, pick = np.inf, None
        for switch in SWITCHES:
            law = start_law(switch, h[end])
            u, du, ddu = law(s)
            peak = self._peak(geometry, u, du, ddu, sign, M)
            if peak < best - 1e-12:
                best, pick = peak, law
        options = [([end], pick)]
        if M >= 5:  # over two segments, when the start and the stop do not share one
            near = end + int(sign)  # the second segment from the rest end
            h0, h1 = h[end], h[near]
            s = np.linspace(0.0, h0 + h1, 201)
            grid = np.stack(np.meshgrid(TURNS, PASSING, TURNS, indexing="ij"), -1).reshape(-1, 3)
            u, du, ddu, valid = two_segment_laws(grid[:, 0], grid[:, 1], grid[:, 2], h0, h1, s)
            f = grid[int(np.argmin(np.where(valid, self._peak(geometry, u, du, ddu, sign, M, axis=1), np.inf)))]

            def two(t, f=f, h0=h0, h1=h1):
                return tuple(x[0] for x in two_segment_laws(f[:1], f[1:2], f[2:], h0, h1, t)[:3])

            options.append((sorted([end, near]), two))
        return options

    def _fitted(self, geometry, times, sign):
        """The `fitted_law` starts at a tool-path's first waypoint (sign 1) or, mirrored, its last (sign -1),
        along the joint path `geometry` with waypoints at times [M]: [(segments from the rest end, law)],
        within the first segment and, with 5 waypoints or more, over the first two (passing the second
        waypoint at c times the laying speed, c of PASSING, the one whose larger scale of the two is least)."""
        M = len(times)
        h = np.diff(times)
        end = 0 if sign > 0 else M - 2
        u = np.linspace(0.0, 1.0, FITTED_GRID)

        def fit(segment, begin=0.0, speed=None):  # along segment (0: the rest end's, 1: the next) of h[index]
            at = segment + u if sign > 0 else M - 1 - segment - u
            index = end + int(sign) * segment
            got = fitted_law(
                sign * geometry(at, 1), geometry(at, 2), h[index], self._acceleration, self._velocity, begin, speed
            )
            return got if got is not None else (None, np.inf)

        options = []
        law, _ = fit(0)
        if law is not None:
            options.append(([end], law))
        if M >= 5:
            near = end + int(sign)
            h0, h1 = h[end], h[near]
            pairs = [(fit(0, 0.0, c / h0), fit(1, c / h1)) for c in PASSING]
            (first, a), (second, b) = min(pairs, key=lambda pair: max(pair[0][1], pair[1][1]))
            if max(a, b) < np.inf:

                def two(t, first=first, second=second, h0=h0):
                    t = np.asarray(t, np.float64)
                    one, other = first(t), second(t - h0)
                    late = t > h0
                    return tuple(np.where(late, y + (i == 0), x) for i, (x, y) in enumerate(zip(one, other)))

                options.append((sorted([end, near]), two))
        return options

    def _laid(self, out_t, out_q, where, times, geometry, spans, law, sign, M):
        """The knots (out_t [K] s, out_q [K, 6]) with those of the segments `spans` from the rest end (the
        first waypoint for sign 1, the last for -1) moved to even times on `law`, their joints from
        `geometry`, and the peak joint acceleration (a ratio to the limits) of motion.Laying through them
        over those segments. Returns (times, joints, peak)."""
        t, q = out_t.copy(), out_q.copy()
        lo, hi = spans[0], spans[-1] + 1
        inside = np.flatnonzero((where > lo) & (where < hi) & (np.abs(where - np.round(where)) > 1e-12))
        if sign > 0:
            even = _even(t[inside] - times[0], times[lo : hi + 1] - times[0])
            t[inside], q[inside] = times[0] + even, self._inside(geometry(law(even)[0]))
        else:
            even = _even(times[-1] - t[inside], times[-1] - times[lo : hi + 1][::-1])
            t[inside], q[inside] = times[-1] - even, self._inside(geometry(M - 1 - law(even)[0]))
        poses = np.concatenate([np.zeros((len(t), 3)), q], axis=1)
        lay = Laying(0, t, poses, self.robot.lower, self.robot.upper)
        acc = lay.evaluate(np.linspace(times[lo], times[hi], 40 * (hi - lo) * 10 + 1))[2][:, 3:]
        return t, q, float(np.max(np.abs(acc) / self._acceleration))

    def _peak(self, geometry, u, du, ddu, sign, M, axis=None):
        """The largest joint acceleration, as a ratio to its limit, of laws (u, u', u'') [..., S] along the
        joint path `geometry` (a spline of q over where) from its first waypoint (sign 1) or, backwards, its
        last (sign -1, of M). Over all when axis is None, else per law along axis 1."""
        at = u if sign > 0 else M - 1 - u
        acc = geometry(at, 1) * (sign * ddu)[..., None] + geometry(at, 2) * (du * du)[..., None]
        ratio = np.abs(acc) / self._acceleration
        return float(ratio.max()) if axis is None else ratio.max(axis=(1, 2))

    def _continued(self, starts, depth, roots, targets_p, targets_r, batch: int = BATCH):
        """The knots' IK by continuation along each segment: the knots at depth d (the d-th of their segment,
        depth [K]) solved together, each from the one before it (the first from its segment's waypoint,
        starts [K, 6]), so that a knot 1 cm on keeps its branch of the arm's inverse kinematics; steps of at
        most MAX_STEP rad. Batches padded to a multiple of `batch`. Returns (q [K, 6], (the worst position
        m, orientation))."""
        K = len(starts)
        q = np.asarray(starts, np.float64).reshape(K, -1).copy()
        if K == 0:
            return q, (0.0, 0.0)
        roots, targets_p, targets_r = (np.asarray(a, np.float64) for a in (roots, targets_p, targets_r))
        position, rotation = np.zeros(K), np.zeros(K)

        def solve(kernel, lanes, start):  # knots `lanes` from joints start [len(lanes), 6], padded to `batch`
            pad = np.concatenate([lanes, np.full(batch * int(np.ceil(len(lanes) / batch)) - len(lanes), lanes[0])])
            first = np.concatenate([start, start[:1].repeat(len(pad) - len(lanes), 0)])
            got = kernel(first, roots[pad], targets_p[pad], targets_r[pad], self.robot.lower, self.robot.upper)
            q[lanes], position[lanes], rotation[lanes] = (np.asarray(g)[: len(lanes)] for g in got)

        for d in range(int(depth.max()) + 1):
            lanes = np.flatnonzero(depth == d)
            solve(self._solve, lanes, q[lanes] if d == 0 else q[lanes - 1])  # a segment's knots lie in order
            # Where the orientation cannot be held with the roller on its point (a joint held at its limit),
            # the point comes first: MODEL.md bounds the orientation at the waypoints only.
            off = lanes[position[lanes] > POSITION_TOLERANCE]
            if len(off):
                solve(self._solve_loose, off, q[off])
        return q, (float(position.max()), float(rotation.max()))


def _even(from_rest, edges):
    """Times [K] from the rest end for knots at times from_rest [K]: the same number of knots as each
    segment (edges [n + 1], its ends' times from the rest end) holds, spread evenly inside it."""
    out = np.empty_like(from_rest)
    for a, b in zip(edges[:-1], edges[1:]):
        inside = np.flatnonzero((from_rest > a + 1e-12) & (from_rest < b - 1e-12))
        out[inside] = np.sort(np.linspace(a, b, len(inside) + 2)[1:-1])[np.argsort(np.argsort(from_rest[inside]))]
    return out


def _shape(times, relative, deformation, residual):
    """The roller's orientation in the surface frame, D and the residual e along a tool-path, as functions
    of the constant-speed time tau, from the waypoints' values at their step times [M] (relative [M, 3, 3]
    = S^T R, deformation [M], residual [M, 3]): the orientation by a C2 rotation spline (with the surface
    frame, C2 in its normal and C1 in its direction, the roller turns without a jump in angular velocity
    at a waypoint); D and e by monotone cubics (PCHIP), which stay between their values at the two
    waypoints, so within D's bounds and the 0.1 mm. One segment: straight blends. Returns f(tau [K]) -> (S^T R [K, 3, 3], D [K], e [K, 3])."""
    rotation = Rotation.from_matrix(relative)
    if len(times) == 2:
        turn = Slerp(times, rotation)
        press, fit = make_interp_spline(times, deformation, k=1), make_interp_spline(times, residual, k=1)
    else:
        turn = RotationSpline(times, rotation)
        press, fit = PchipInterpolator(times, deformation), PchipInterpolator(times, residual)
    return lambda tau: (turn(tau).as_matrix(), press(tau), fit(tau))
