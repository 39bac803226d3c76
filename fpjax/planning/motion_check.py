"""The motion check: a plan's continuous motion (planning/motion.py) sampled densely and measured by the
validator's own kinematics and geometry (validate.py), every instant, not only at the steps.

Samples (`samples`): every `sample_time` s from 0 to the last move's end, each interval divided further
where a sphere would travel more than `sample_travel` (MODEL.md: 10 ms and 5 mm). At each sample, for every
AIR: joint limits; joint velocity and acceleration against their limits, and the base's speed, yaw rate and
accelerations; self, inter-AIR, part, obstacle, floor and fixture clearances. The roller's spheres are held
against the part too, except while it lays a tool-path, retracts from it or approaches it (it presses on
the part, or leaves or meets it along the normal). Per AIR, over its pieces: a piece that starts away from
where the one before ended, or a motion away from the plan's pose at a step (`continuity`), and a
transition whose moves need more time than they have (`transition_time`, with the wait that would fit it).
Between the waypoints of every tool-path (`roller_tracking`): the roller's distance across the tool-path
and its compaction D, against their bounds, and its yaw and roll, reported.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fpjax.errors import InputError, key_path
from fpjax.planning.execution import schedule_visits
from fpjax.planning.laying import Reference
from fpjax.planning.motion import KINDS, ON_PART, AirMotion, MotionLimits, air_visits, assemble, coordinate_limits
from fpjax.planning.validate import (
    CONSTRAINTS,
    PartModel,
    _box_polygons,
    least_pair_clearance,
    least_self_clearance,
    link_transforms,
    polygon_clearances,
    resolve,
    sphere_centers,
    validate_plan,
)

ANCHOR = 10  # samples: the part's exact clearance at every ANCHOR-th one, bounded in between (`_part_clearances`)
MAX_DIVISION = 64  # an interval of the coarse grid is divided at most this many times (`samples`)
JUMP = 1e-9  # m and rad: a piece starts where the one before it ended, within this (`continuity`)
TIME_MATCH = 1e-9  # s: a laying's knot time that is a waypoint's step time equals it within this
TRACK_SAMPLES = 8  # samples at least inside each segment of a tool-path (`roller_tracking`)
LATERAL_BOUND = 5e-4  # m: the roller's largest distance across the tool-path between waypoints (docs/model.md)
DEFORMATION_SLACK = 1e-4  # m: D between waypoints within its range by MODEL.md's 0.1 mm on the roller's point
CHUNK = 4096  # samples measured at once (memory: CHUNK x AIRs x spheres x AIRs x spheres floats)
MOTION_CONSTRAINTS = (
    "joint_limit_margin",
    "joint_velocity",
    "joint_acceleration",
    "base_speed",
    "base_acceleration",
    "yaw_rate",
    "yaw_acceleration",
    *CONSTRAINTS[CONSTRAINTS.index("self_clearance") : CONSTRAINTS.index("fixture_clearance") + 1],  # the steps'
    "roller_lateral",
    "roller_deformation_min",
    "roller_deformation_max",
    "roller_yaw",
    "roller_roll",
    "transition_time",
    "continuity",
)
RATIOS = ("joint_velocity", "joint_acceleration", "base_speed", "base_acceleration", "yaw_rate", "yaw_acceleration")
RATIO_TOLERANCE = 1e-6  # a ratio to its limit counts as over it beyond 1 + this (ruckig's own rounding)


def samples(motions: list[AirMotion], limits: MotionLimits, robot, base_z):
    """The samples, CHUNK intervals at a time: from 0 to the last piece's end every `sample_time` s, each
    interval in which a sphere travels more than `sample_travel` m divided evenly by the ratio (travel is
    near linear over 10 ms), at most MAX_DIVISION times (more is a jump: `continuity` reports it); the
    coarse samples' states are kept and only the added ones measured. Yields (times [K], the samples'
    `motion_states`)."""
    end = max((m.pieces[-1].t1 for m in motions if m.pieces), default=0.0)
    coarse = np.linspace(0.0, end, max(int(np.ceil(end / limits.sample_time)) + 1, 2))
    for start in range(0, len(coarse) - 1, CHUNK):
        t = coarse[start : start + CHUNK + 1]  # the next chunk's first sample closes this one
        got = motion_states(robot, base_z, motions, t)
        travel = np.linalg.norm(np.diff(got[0], axis=0), axis=-1).max(axis=(1, 2))  # [K - 1]
        parts = np.clip(np.ceil(travel / limits.sample_travel), 1, MAX_DIVISION).astype(int)
        if parts.max() > 1:
            at = np.concatenate([[0], np.cumsum(parts)])  # the coarse samples' places among the refined
            interval = np.repeat(np.arange(len(parts)), parts)
            fraction = (np.arange(at[-1]) - at[interval]) / parts[interval]
            added = np.flatnonzero(fraction > 0)  # the added samples' places
            refined = np.empty(at[-1] + 1)
            refined[at] = t
            refined[added] = t[interval[added]] + fraction[added] * np.diff(t)[interval[added]]
            more = motion_states(robot, base_z, motions, refined[added])
            states = []
            for old, new in zip(got, more):
                both = np.empty((len(refined),) + old.shape[1:], old.dtype)
                both[at], both[added] = old, new
                states.append(both)
            t, got = refined, tuple(states)
        last = start + CHUNK >= len(coarse) - 1
        keep = slice(None) if last else slice(0, -1)
        yield t[keep], tuple(g[keep] for g in got)


def continuity(motion: AirMotion) -> list[dict]:
    """Where an AIR's piece does not start where the one before it ended (a jump: the yaw by whole turns
    aside): {"constraint": "continuity", "time", "value": the largest coordinate's jump, "bound": JUMP}."""
    rows = []
    for before, piece in zip(motion.pieces, motion.pieces[1:]):
        jump = np.abs(np.asarray(piece.a) - np.asarray(before.b))
        jump[2] = abs(np.arctan2(np.sin(jump[2]), np.cos(jump[2])))
        if jump.max() > JUMP:
            rows.append({"constraint": "continuity", "time": piece.t0, "value": float(jump.max()), "bound": JUMP})
    return rows


def motion_states(robot, base_z, motions, t):
    """At times t [K]: the spheres' centres [K, n, S, 3], configurations, velocities, accelerations [K, n, 9]
    and the kinds' indices in KINDS [K, n]."""
    evaluated = [m.evaluate(t) for m in motions]
    c = np.stack([e[0] for e in evaluated], axis=1)
    v = np.stack([e[1] for e in evaluated], axis=1)
    a = np.stack([e[2] for e in evaluated], axis=1)
    kind = np.stack([e[3] for e in evaluated], axis=1)
    tf = link_transforms(robot.chain, c[..., 3:], c[..., :3], np.broadcast_to(base_z, c.shape[:2]))
    return sphere_centers(robot, tf), c, v, a, kind


def check_motion(
    robot,
    base_z: np.ndarray,
    motions: list[AirMotion],
    model: PartModel,
    limits: MotionLimits,
    labels: list[str] | None = None,
) -> dict:
    """The motion report: {"feasible", "worst" per constraint, "violations": one row per constraint, AIR (and
    other AIR) and stretch of consecutive failing samples, at its worst sample, "checked"}. Clearances are
    bounded by 0, ratios to a limit by 1, joint-limit margins by 0; a transition whose moves need more time
    than they have is a `transition_time` row (`transition_times`)."""
    n = len(motions)
    sp = robot.spheres
    names = np.array(sp.link_names)
    radii = sp.radii
    roller, not_base = names == "roller", names != "base_top"
    velocity = robot.joint_velocity(limits.joint_velocity)
    _, acceleration, _ = coordinate_limits(limits, velocity)
    worst: dict[str, float] = {}
    failing: dict[tuple, list] = {}  # (constraint, air, other) -> [(time, value, bound, sample)]
    count, spacing, fixture = 0, np.inf, {}

    def take(name, values, bound, kind, t):
        """values [K, n] (or [K, n, n] for pairs) against `bound`: at most (kind "max") or at least ("min")."""
        better = np.max if kind == "max" else np.min
        got = float(better(values)) if values.size else None
        if got is not None and np.isfinite(got):
            worst[name] = got if name not in worst else (max if kind == "max" else min)(worst[name], got)
        bad = values > bound if kind == "max" else values < bound
        for index in np.argwhere(bad):
            s, i = int(index[0]), int(index[1])
            other = int(index[2]) if values.ndim == 3 else None
            if other is not None and other <= i:
                continue
            failing.setdefault((name, i, other), []).append(
                (float(t[s]), float(values[tuple(index)]), bound, count + s)
            )

    for t, (centers, c, v, a, kind) in samples(motions, limits, robot, base_z):
        K = len(t)
        if K > 1:
            spacing = min(spacing, float(np.min(np.diff(t))))
        take(
            "joint_limit_margin",
            np.min(np.minimum(c[..., 3:] - robot.lower, robot.upper - c[..., 3:]), -1),
            0.0,
            "min",
            t,
        )
        take("joint_velocity", np.max(np.abs(v[..., 3:]) / velocity, -1), 1 + RATIO_TOLERANCE, "max", t)
        take(
            "joint_acceleration",
            np.max(np.abs(a[..., 3:]) / acceleration, -1),
            1 + RATIO_TOLERANCE,
            "max",
            t,
        )
        take("base_speed", np.hypot(v[..., 0], v[..., 1]) / limits.base_speed, 1 + RATIO_TOLERANCE, "max", t)
        take(
            "base_acceleration",
            np.hypot(a[..., 0], a[..., 1]) / limits.base_acceleration,
            1 + RATIO_TOLERANCE,
            "max",
            t,
        )
        take("yaw_rate", np.abs(v[..., 2]) / limits.yaw_rate, 1 + RATIO_TOLERANCE, "max", t)
        take("yaw_acceleration", np.abs(a[..., 2]) / limits.yaw_acceleration, 1 + RATIO_TOLERANCE, "max", t)
        own = least_self_clearance(robot, centers)
        if own is not None:
            take("self_clearance", own, 0.0, "min", t)
        # The part: every sphere but the base's; the roller's only where it neither lays, retracts nor approaches.
        on_part = np.isin(kind, [KINDS.index(k) for k in ON_PART])  # [K, n]
        held = not_base[None, None, :] & ~(roller[None, None, :] & on_part[..., None])  # [K, n, S]
        take(
            "part_clearance", _part_clearances(model, centers, radii, held, worst.get("part_clearance")), 0.0, "min", t
        )
        if len(model.obstacles):
            dist, _ = cKDTree(model.obstacles).query(centers.reshape(-1, 3))
            take("obstacle_clearance", (dist.reshape(K, n, -1) - radii).min(-1), 0.0, "min", t)
        take("floor_clearance", np.min(centers[..., not_base, 2] - radii[not_base], -1), 0.0, "min", t)
        fixture_clearance = _fixture_clearances(
            model, c[..., :3], robot.base_size, fixture, worst.get("fixture_clearance")
        )
        take("fixture_clearance", fixture_clearance, 0.0, "min", t)
        if n > 1:
            take("air_clearance", _air_clearances(centers, radii, worst.get("air_clearance")), 0.0, "min", t)
        count += K
        end = float(t[-1])

    violations = []
    for (name, i, other), hits in failing.items():
        # One row per stretch of consecutive failing samples, at its worst value.
        stretch = [hits[0]]
        for hit in hits[1:] + [None]:
            if hit is not None and hit[3] == stretch[-1][3] + 1:
                stretch.append(hit)
                continue
            pick = (max if name in RATIOS else min)(stretch, key=lambda h: h[1])
            row = {"time": pick[0], "from": stretch[0][0], "to": stretch[-1][0], "air": i, "constraint": name}
            row.update({"value": pick[1], "bound": pick[2]})
            if other is not None:
                row["other_air"] = other
            row["doing"] = _doing(motions[i], pick[0], labels)
            violations.append(row)
            stretch = [hit] if hit is not None else []
    for i, motion in enumerate(motions):
        for row in continuity(motion):
            worst["continuity"] = max(worst.get("continuity", 0.0), row["value"])
            violations.append({"air": i, **row, "doing": _doing(motion, row["time"], labels)})
        for row in transition_times(motion, labels):
            worst["transition_time"] = max(worst.get("transition_time", 0.0), row["value"] - row["bound"])
            violations.append({"air": i, **row})
    violations.sort(key=lambda r: (r.get("time", -1.0), r["air"], MOTION_CONSTRAINTS.index(r["constraint"])))
    ordered = {k: float(worst[k]) for k in MOTION_CONSTRAINTS if k in worst}
    checked = {"samples": count, "least_spacing": spacing if np.isfinite(spacing) else 0.0, "end": end}
    return {"feasible": not violations, "worst": ordered, "violations": violations, "checked": checked}


def transition_times(motion: AirMotion, labels=None) -> list[dict]:
    """The transitions (the moves between two layings, or before the first, or after the last) that need more
    time than they are given: {"constraint": "transition_time", "value": the time their moves need at the
    limits, "bound": the time they have, "wait": the difference, "after", "before": the tool-paths' labels or
    None}."""
    rows, moves, after = [], [], None

    def close(before):
        if moves and any(m.speedup > 1 + 1e-12 for m in moves):
            needed, span = sum(m.needed for m in moves), sum(m.t1 - m.t0 for m in moves)
            row = {"constraint": "transition_time", "value": needed, "bound": span, "wait": needed - span}
            rows.append({**row, "time": moves[0].t0, "after": _label(after, labels), "before": _label(before, labels)})

    for piece in motion.pieces:
        if piece.kind == "laying":
            close(piece.path)
            moves, after = [], piece.path
        else:
            moves.append(piece)
    close(None)
    return rows


def _label(k, labels):
    return None if k is None else (labels[k] if labels else k)


def _anchored(exact, travel, held, least) -> np.ndarray:
    """[K, ...]: a clearance at every sample where `held` [K, ...] (inf elsewhere), exact at every ANCHOR-th
    sample and, in between, the anchor's value less how far the things measured have moved since it (a
    lower bound, since a distance moves by at most that), measured exactly where that bound falls below 0
    or below `least` (the least found so far) or the anchors' least, and where the anchor is not held:
    every negative value, and the least, are exact. `exact(where)`: the values at the index arrays
    `where`; `travel(anchor)` [K, ...]: how far each sample's things have moved since its anchor [K]."""
    K = held.shape[0]
    out = np.full(held.shape, np.inf)
    anchor = (np.arange(K) // ANCHOR) * ANCHOR
    first = held & (np.arange(K) == anchor).reshape((K,) + (1,) * (held.ndim - 1))
    where = np.nonzero(first)
    if len(where[0]):
        out[where] = exact(where)
    # A sample held where its anchor is not (the roller leaving the part) has no bound: it is measured.
    bound = np.where(held[anchor], out[anchor], -np.inf) - travel(anchor)
    threshold = float(out[where].min()) if len(where[0]) else np.inf
    threshold = max(0.0, threshold if least is None else min(threshold, least))
    need = held & ~first & (bound <= threshold + 1e-12)
    lower = np.where(held & ~first, bound, out)
    where = np.nonzero(need)
    if len(where[0]):
        lower[where] = exact(where)
    return lower


def _part_clearances(model: PartModel, centers, radii, held, least) -> np.ndarray:
    """[K, n]: each sample's least clearance from the part over the spheres `held` [K, n, S] (inf: none),
    `_anchored` on each sphere's travel: every negative value, and the least, are exact."""
    got = _anchored(
        lambda where: model.surface.clearances(centers[where], radii[where[2]]),
        lambda anchor: np.linalg.norm(centers - centers[anchor], axis=-1),
        held,
        least,
    )
    return got.min(-1)


def _air_clearances(centers, radii, least) -> np.ndarray:
    """[K, n, n]: each sample's least clearance between the spheres of every two AIRs (inf on the diagonal)
    from centres [K, n, S, 3], `_anchored` on the two AIRs' farthest travelled spheres."""
    K, n = centers.shape[:2]
    i, j = np.triu_indices(n, 1)

    def exact(where):
        k, p = where
        return least_pair_clearance(centers[k, i[p]], centers[k, j[p]], radii)

    def travel(anchor):
        moved = np.linalg.norm(centers - centers[anchor], axis=-1).max(-1)  # [K, n]
        return moved[:, i] + moved[:, j]

    got = _anchored(exact, travel, np.ones((K, len(i)), bool), least)
    air = np.full((K, n, n), np.inf)
    air[:, i, j] = air[:, j, i] = got
    return air


def _fixture_clearances(model: PartModel, poses, base_size, known: dict, least) -> np.ndarray:
    """[K, n]: each base's box clearance from the fixture (the part's footprint hull) at base poses [K, n, 3],
    `_anchored` on how far any point of the box has moved (the centre's travel plus the half-diagonal times
    the turn); exact values are kept in `known` by pose, as the base stands still most of the time."""
    reach = 0.5 * float(np.hypot(base_size[0], base_size[1]))

    def exact(where):
        distinct, inverse = np.unique(poses[where], axis=0, return_inverse=True)
        keys = list(map(tuple, distinct))
        new = np.array([p for p in keys if p not in known]).reshape(-1, 3)
        if len(new):
            known.update(zip(map(tuple, new), polygon_clearances(_box_polygons(new, base_size), model.hull)))
        return np.array([known[p] for p in keys])[inverse.reshape(-1)]

    def travel(anchor):
        d = poses - poses[anchor]
        return np.hypot(d[..., 0], d[..., 1]) + reach * np.abs(np.arctan2(np.sin(d[..., 2]), np.cos(d[..., 2])))

    return _anchored(exact, travel, np.ones(poses.shape[:2], bool), least)


def _doing(motion: AirMotion, t: float, labels) -> str:
    """What an AIR does at time t: "laying ID", a move's kind, or "holding"."""
    for piece in motion.pieces:
        if piece.t0 <= t <= piece.t1:
            if piece.kind == "laying":
                return f"laying {labels[piece.path] if labels else piece.path}"
            return piece.kind
    return "holding"


def plan_motions(plan, waypoint_of, labels=None, file: str = "plan", visits=None) -> list[AirMotion]:
    """Every AIR's motion as a PlanData holds it: its layings' knots on the bases of its steps
    (waypoint_of[t][i] = (k, m) or None, `validate.resolve`; `labels` the tool-paths' ids; `visits` their
    `motion.air_visits`, when computed already) and its moves. A laying that is not the AIR's next
    tool-path by the steps, or lacks one of its waypoints' step times among its knot times, is an
    InputError naming `motion.layings[i][j]`."""
    velocity = plan.robot.joint_velocity(plan.motion.limits.joint_velocity)
    if visits is None:
        visits = air_visits(plan.times, plan.bases, plan.joints, waypoint_of, len(plan.airs))
    rests = np.concatenate([plan.bases[0], plan.joints[0]], axis=-1)  # an AIR with nothing to lay stays there
    out = []
    for i, (air, moves, rest) in enumerate(zip(visits, plan.motion.moves, rests)):
        layings = plan.motion.layings[i]
        if len(layings) != len(air):
            raise InputError(
                file, key_path("motion.layings", i), f"expected {len(air)} layings, as the steps", len(layings)
            )
        dense = []
        for j, ((k, times, poses), lay) in enumerate(zip(air, layings)):
            where = key_path(key_path("motion.layings", i), j)
            if labels is not None and lay.path != labels[k]:
                raise InputError(
                    file, f"{where}.path", f"expected {labels[k]}, the AIR's next tool-path by the steps", lay.path
                )
            knot_times = np.asarray(lay.times)
            at = np.searchsorted(knot_times, times - TIME_MATCH)
            if np.any(at >= len(knot_times)) or np.any(
                np.abs(knot_times[np.minimum(at, len(knot_times) - 1)] - times) > TIME_MATCH
            ):
                raise InputError(
                    file,
                    f"{where}.times",
                    "expected every step time of the tool-path's waypoints among them",
                    list(times),
                )
            base = np.broadcast_to(poses[0, :3], (len(knot_times), 3))
            dense.append((k, knot_times, np.concatenate([base, np.asarray(lay.joints)], axis=1)))
        lower, upper = plan.robot.lower, plan.robot.upper
        out.append(assemble(dense, list(moves), plan.motion.limits, velocity, rest, lower, upper))
    return out


def step_mismatches(plan, motions, waypoint_of) -> list[dict]:
    """Where an AIR's motion at a step's time is not its pose in the step (the plan's two parts disagree):
    one `continuity` row per AIR, at its largest difference above JUMP (m and rad)."""
    rows = []
    for i, motion in enumerate(motions):
        steps = [t for t in range(len(plan.times)) if waypoint_of[t][i] is not None]
        if not steps:
            continue
        got = motion.evaluate(plan.times[steps])[0]
        want = np.concatenate([plan.bases[steps, i], plan.joints[steps, i]], axis=-1)
        diff = np.abs(got - want)
        diff[:, 2] = np.abs(np.arctan2(np.sin(diff[:, 2]), np.cos(diff[:, 2])))
        worst = diff.max(axis=1)
        if worst.max() > JUMP:
            s = int(np.argmax(worst))
            row = {"constraint": "continuity", "time": float(plan.times[steps[s]]), "value": float(worst[s])}
            rows.append({"air": i, **row, "bound": JUMP, "doing": f"at step {steps[s]}, off its pose"})
    return rows


def validate_all(plan, part, file: str = "plan", model: PartModel | None = None) -> dict:
    """`validate.validate_plan`'s report of a PlanData and, when it holds a motion, that motion's check under
    `motion` (`check_motion`); `feasible` then needs both."""
    model = model or PartModel.of(part)
    report = validate_plan(plan, part, file, model)
    if plan.motion is None:
        return report
    waypoint_of, _ = resolve(plan, part, file)
    labels = list(part.instance.ids)
    visits = air_visits(plan.times, plan.bases, plan.joints, waypoint_of, len(plan.airs))
    motions = plan_motions(plan, waypoint_of, labels, file, visits)
    motion = check_motion(plan.robot, plan.base_z, motions, model, plan.motion.limits, labels)
    inst = part.instance
    tracks = roller_tracking(
        plan.robot,
        plan.base_z,
        motions,
        [[(k, t) for k, t, _ in air] for air in visits],
        inst.path_waypoints,
        inst.path_normals,
        plan.motion.limits.sample_time,
    )
    worst, rows = tracking_rows(tracks, tuple(plan.deformation), labels)
    mismatched = step_mismatches(plan, motions, waypoint_of)
    if mismatched:
        worst["continuity"] = max([motion["worst"].get("continuity", 0.0)] + [r["value"] for r in mismatched])
    merged = {**motion["worst"], **worst}
    motion["worst"] = {k: merged[k] for k in MOTION_CONSTRAINTS if k in merged}
    if rows or mismatched:
        motion["violations"] = sorted(
            motion["violations"] + rows + mismatched,
            key=lambda r: (r.get("time", -1.0), r["air"], MOTION_CONSTRAINTS.index(r["constraint"])),
        )
        motion["feasible"] = False
    waits = transition_waits(motion["violations"])
    if waits:  # the makespan were each short transition given its wait too (MODEL.md's schedule, shifted)
        more = {pid: plan.waits.get(pid, 0.0) + s for pid, s in waits.items()}
        motion["makespan"], motion["shifted_makespan"] = (
            _makespan(plan, part, w) for w in (plan.waits, plan.waits | more)
        )
    report["motion"] = motion
    report["feasible"] = report["feasible"] and motion["feasible"]
    return report


def transition_waits(violations: list[dict]) -> dict[str, float]:
    """{tool-path id: s}: the wait before each tool-path that would fit the short transition into it, from
    the motion check's `transition_time` rows (the largest, where several AIRs' rows name one)."""
    waits: dict[str, float] = {}
    for row in violations:
        if row["constraint"] == "transition_time" and row["before"] is not None:
            waits[row["before"]] = max(waits.get(row["before"], 0.0), row["wait"])
    return waits


def _makespan(plan, part, waits: dict[str, float]) -> float:
    """s: the last waypoint's time of the plan's sequences by execution.schedule_visits, with `waits` {id: s}."""
    inst = part.instance
    waypoints = inst.path_waypoints
    prerequisites = [list(np.flatnonzero(inst.prerequisites[k])) for k in range(inst.n_paths)]
    sequences = [[inst.index[p] for p in seq] for seq in plan.sequences]
    shift = {inst.index[pid]: s for pid, s in waits.items()}
    due = schedule_visits(waypoints, prerequisites, list(inst.layer), plan.airs, sequences, shift)
    return max((d[-1].time for d in due if d), default=0.0)


def tracking_rows(tracks, deformation: tuple[float, float], labels) -> tuple[dict, list[dict]]:
    """From `roller_tracking`'s per-AIR samples and the plan's D range: the worst of each measure (lateral
    and D against their bounds, D's range widened by DEFORMATION_SLACK; yaw and roll reported: see
    docs/model.md) and one violation row per AIR, tool-path segment and measure where a bound breaks, at
    its worst sample: {"time", "from", "to", "air", "constraint", "value", "bound", "doing": "laying ID/m"}."""
    lo, hi = deformation[0] - DEFORMATION_SLACK, deformation[1] + DEFORMATION_SLACK
    checks = (
        ("roller_lateral", "lateral", LATERAL_BOUND, "max"),
        ("roller_deformation_min", "deformation", lo, "min"),
        ("roller_deformation_max", "deformation", hi, "max"),
    )
    worst, rows = {}, []
    for i, track in enumerate(tracks):
        if not len(track["time"]):
            continue
        for name, key in (("roller_yaw", "yaw"), ("roller_roll", "roll")):
            worst[name] = max(worst.get(name, 0.0), float(np.abs(track[key]).max()))
        for name, key, bound, kind in checks:
            values = track[key]
            pick = np.max if kind == "max" else np.min
            worst[name] = float(pick([worst.get(name, pick(values)), pick(values)]))
            bad = values > bound if kind == "max" else values < bound
            where = track["path"] * 100000 + track["segment"]  # one row per segment
            for seg in np.unique(where[bad]):
                hits = np.flatnonzero(bad & (where == seg))
                j = hits[np.argmax(values[hits]) if kind == "max" else np.argmin(values[hits])]
                label = labels[track["path"][j]] if labels else str(track["path"][j])
                rows.append(
                    {
                        "time": float(track["time"][j]),
                        "from": float(track["time"][hits[0]]),
                        "to": float(track["time"][hits[-1]]),
                        "air": i,
                        "constraint": name,
                        "value": float(values[j]),
                        "bound": float(bound),
                        "doing": f"laying {label}/{track['segment'][j]}",
                    }
                )
    return worst, rows


def roller_tracking(robot, base_z, motions, visits, waypoints, normals, sample_time: float):
    """The roller against the tool-path it lays (laying.Reference: the curve through the waypoints that the
    laying follows, at its point nearest the roller's centre), between waypoints, every `sample_time` s and
    at least TRACK_SAMPLES times a segment: `lateral`, the roller centre's distance from the tool-path across it
    (along y_S; with the roller upright on the surface, its contact point's too), `deformation`, D of
    MODEL.md with the tool-path's point and normal there, and the yaw and roll errors of MODEL.md against
    its surface frame. visits: per AIR [(k, the step times [M] s of tool-path k's waypoints)], in order;
    waypoints and normals [M_k, 3] per tool-path. Returns per AIR a dict of [K] arrays: time, lateral (m),
    deformation (m), yaw, roll (rad), path (k) and segment (m)."""
    out = []
    r = robot.roller_radius
    keys = ("time", "lateral", "deformation", "yaw", "roll", "path", "segment")
    for i, motion in enumerate(motions):
        rows = []
        for k, times in visits[i]:
            if len(times) < 2:
                continue
            reference = Reference(times, waypoints[k], normals[k])
            h = np.diff(times)
            count = np.maximum(TRACK_SAMPLES, np.ceil(h / sample_time).astype(int))
            t = np.concatenate([times[m] + h[m] * np.arange(1, c) / c for m, c in enumerate(count)])
            pose = motion.evaluate(t)[0]
            tf = link_transforms(robot.chain, pose[:, 3:], pose[:, :3], np.full(len(t), base_z[i]))[:, -1]
            tau = reference.project(tf[:, :3, 3], t)
            m = np.clip(np.searchsorted(times, tau, side="right") - 1, 0, len(times) - 2)
            o, frame = reference.frame(tau)
            away, y_r = tf[:, :3, 3] - o, tf[:, :3, 1]
            x_s, y_s, z_s = frame[:, :, 0], frame[:, :, 1], frame[:, :, 2]
            rows.append(
                (
                    t,
                    np.abs(np.sum(away * y_s, -1)),
                    r + np.sum(away * z_s, -1),  # r - (P^COM - o) . n
                    np.arcsin(np.clip(np.sum(y_r * x_s, -1), -1, 1)),
                    np.arcsin(np.clip(np.sum(y_r * z_s, -1), -1, 1)),
                    np.full(len(t), k),
                    m,
                )
            )
        out.append(
            {
                key: np.concatenate(parts) if rows else np.zeros(0)
                for key, parts in zip(keys, zip(*rows) if rows else [()] * 7)
            }
        )
    return out
