"""Transitions re-planned around the other AIRs (MODEL.md, "Executable motion"; docs/model.md, "Transitions").

A transition (transitions.py) is planned against the part and the arm itself. Where the motion check then
finds it within another AIR's spheres (an `air_clearance` row over a stretch in which either AIR is between
tool-paths), that AIR's other routes are tried against every other AIR's motion as it is, every
`sample_time` s over the transition's whole window: the same ways with the spare time spent elsewhere
(`transitions.WAITS`: folded before driving, at the top of the way onto the next tool-path or at its
stand-off, at the stand-off over the last waypoint or at the top of the way off it), then the other clear
ways off the last waypoint and onto the next first one (`TransitionPlanner.options`), the fewest changed
first, at most MAX_ROUTES. The first that keeps AVOID_CLEARANCE (more than the spheres travel between two
samples) from every other AIR and needs no more time than the window gives, or than the transition needed
already, is taken; where none of either AIR's is, the one that comes least close, if it is better. The
conflicts still left are tried once more against the others' routes as they are then, and then the two
AIRs' transitions together (`_together`: two AIRs leaving or coming down side by side at once, say). The
poses at the waypoints, the layings and every other transition stay as they were, and the motion check
measures the new motion like any other; what no route clears stays reported.
"""

from __future__ import annotations

from itertools import islice

import numpy as np

from fpjax.planning.motion import AirMotion, move_data
from fpjax.planning.motion_check import motion_states, plan_motions
from fpjax.planning.transitions import WAITS, TransitionPlanner, Window, windows
from fpjax.planning.validate import resolve

AVOID_CLEARANCE = 0.01  # m: a re-planned transition keeps this far from every other AIR at every sample
MAX_ROUTES = 64  # routes tried per transition, the first (the transition as it was) included
PASSES = 2  # the conflicts still there after every transition was tried, tried once more
PAIR_ROUTES = 24  # routes of each AIR weighed against each of the other's, where neither alone clears (`_together`)


def reroute(plan, part, rows: list[dict], ways: TransitionPlanner) -> tuple[object, list[dict]]:
    """The plan's motion (a PlanMotion, `plan.motion` with its moves replaced) with each transition that an
    `air_clearance` row of the motion check (`rows`: its violations) overlaps re-planned around the other
    AIRs (the module's docstring), and one dict per transition tried: {"air", "after", "before" (tool-path
    ids or None), "time" (s, its start), "was" and "clearance" (m, its least clearance from the other AIRs
    before and, every re-plan done, after), "route" (off, on, wait: `TransitionPlanner.transition`'s; None:
    kept), "tried", and "together" (the other AIR) where the two were re-planned together}. `ways` is the
    plan's TransitionPlanner (its robot, base heights and limits)."""
    from fpjax.plan_file import PlanMotion

    if plan.motion.limits != ways.limits or not np.array_equal(plan.base_z, ways.base_z):
        raise ValueError("reroute: the TransitionPlanner is for other base heights or limits than the plan's")
    labels = list(part.instance.ids)
    motions, spans, pieces = transitions_of(plan, part)
    hits = sorted((r for r in rows if r["constraint"] == "air_clearance"), key=lambda r: r["from"])
    conflicts = [((r["air"], r["other_air"]), r["from"], r["to"]) for r in hits]
    report = {}  # (AIR, window) -> its entry

    def where(x, w):
        layings = [p for p in motions[x].pieces if p.kind == "laying"]
        after = None if w == 0 else labels[layings[w - 1].path]
        before = None if w == len(layings) else labels[layings[w].path]
        return {"air": x, "after": after, "before": before, "time": spans[x][w].t0}

    for _ in range(PASSES):
        done, left = set(), []
        for pair, lo, hi in conflicts:
            # Either AIR's transitions then may give way: the first re-planned clear is taken, else the one
            # re-planned least close.
            found = []
            for x, w in _overlapping(spans, pieces, pair, lo, hi):
                if (x, w) in done:
                    continue
                others = [_joined(motions[y], pieces[y]) for y in range(len(motions)) if y != x]
                got = _best(ways, spans[x][w], pieces[x][w], others, plan, x)
                if got is None:  # clear already (another's re-plan cleared it)
                    done.add((x, w))
                    continue
                found.append((x, w, *got))
                if got[1]["clearance"] >= AVOID_CLEARANCE:
                    break
            if not found:
                continue
            x, w, chosen, entry = max(found, key=lambda f: f[3]["clearance"])
            pieces[x][w] = chosen
            done.add((x, w))
            if entry["clearance"] < AVOID_CLEARANCE:
                left.append((pair, lo, hi))
            entry.update(where(x, w))
            if (x, w) in report:  # tried before: it was as the plan had it then
                entry.update(was=report[(x, w)]["was"], route=entry["route"] or report[(x, w)]["route"])
                entry["tried"] += report[(x, w)]["tried"]
            report[(x, w)] = entry
        if not left:
            break
        conflicts = left  # once more, against the others' routes as they are now
    paired = set()
    for pair, lo, hi in left:
        # Neither AIR alone found a clear route: both transitions re-planned together.
        found = {x: w for x, w in reversed(list(_overlapping(spans, pieces, pair, lo, hi)))}  # each AIR's first
        if len(found) < 2 or tuple(found.items()) in paired:
            continue
        paired.add(tuple(found.items()))
        for x, w, chosen, entry in _together(ways, spans, pieces, motions, plan, *found.items()):
            pieces[x][w] = chosen
            before = report.get((x, w), {"was": entry["was"], "route": None, "tried": 0, **where(x, w)})
            route = entry["route"] or before["route"]
            report[(x, w)] = {**before, **entry, "was": before["was"], "route": route}
            report[(x, w)]["tried"] += before["tried"]
    for (x, w), entry in report.items():  # as the motion now is: a later re-plan of another may have cleared it
        others = [_joined(motions[y], pieces[y]) for y in range(len(motions)) if y != x]
        entry["clearance"] = _clearance(ways, spans[x][w], others, plan, x)(pieces[x][w])
    moves = tuple(tuple(move_data(_joined(m, pieces[i]))) for i, m in enumerate(motions))
    return PlanMotion(plan.motion.limits, moves, plan.motion.layings), sorted(
        report.values(), key=lambda e: (e["time"], e["air"])
    )


def transitions_of(plan, part):
    """(every AIR's motion as the plan holds it (motion_check.plan_motions), per AIR its transitions
    (`transitions.windows`), per AIR and transition its moves [Move])."""
    waypoint_of, _ = resolve(plan, part)
    motions = plan_motions(plan, waypoint_of, list(part.instance.ids))
    spans, pieces = [], []
    for i, motion in enumerate(motions):
        layings = [p for p in motion.pieces if p.kind == "laying"]
        found = windows([(p.path, p.times, p.poses) for p in layings], part.instance.path_normals, i) if layings else []
        spans.append(found)
        pieces.append([[] for _ in found])
        j = 0
        for p in motion.pieces:
            if p.kind == "laying":
                j += 1
            else:
                pieces[i][j].append(p)
    return motions, spans, pieces


def _together(ways: TransitionPlanner, spans, pieces, motions, plan, a, b) -> list:
    """Two AIRs' transitions, a and b = (AIR, window), re-planned together: each one's first PAIR_ROUTES
    routes (`_routes`, its present one first) against each of the other's, and every other AIR's motion as
    it is, over both windows every `sample_time` s. Returns [(AIR, window, moves, {"was", "clearance" (m:
    the pair's least clearance from each other and the rest before and after), "route", "tried", "together":
    the other AIR})] for the two, the pair kept the one that comes least close (their present routes where
    none comes less close)."""
    radii, step, n = ways.robot.spheres.radii, ways.limits.sample_time, len(motions)
    ends = [w.t1 if w.t1 is not None else max(p.t1 for p in pieces[x][j]) for x, j in (a, b) for w in [spans[x][j]]]
    lo, hi = min(spans[a[0]][a[1]].t0, spans[b[0]][b[1]].t0), max(ends)
    t = _grid(lo, hi, step)
    rest = [k for k in range(n) if k not in (a[0], b[0])]
    fixed = (
        motion_states(ways.robot, np.asarray(plan.base_z)[rest], [_joined(motions[k], pieces[k]) for k in rest], t)[0]
        if rest
        else None
    )  # [K, n - 2, S, 3]

    def gap(own, other) -> float:
        return least_gap(own, other, radii)

    options = []
    for x, j in (a, b):
        current = pieces[x][j]
        routes = [(None, current)] + list(islice(_alternatives(ways, spans[x][j], current), PAIR_ROUTES - 1))
        got = []
        for route, moves in routes:
            trial = [moves if k == j else ps for k, ps in enumerate(pieces[x])]
            own = motion_states(ways.robot, np.asarray(plan.base_z)[[x]], [_joined(motions[x], trial)], t)[0][:, 0]
            got.append((route, moves, own, np.inf if fixed is None else gap(own, fixed)))
        options.append(got)
    was = best = min(options[0][0][3], options[1][0][3], gap(options[0][0][2], options[1][0][2][:, None]))
    pick = (0, 0)  # the present routes unless a pair comes less close
    for i, (_, _, own_a, free_a) in enumerate(options[0]):
        for k, (_, _, own_b, free_b) in enumerate(options[1]):
            value = min(free_a, free_b, gap(own_a, own_b[:, None]))
            if value > best + 1e-12:
                best, pick = value, (i, k)
    tried = len(options[0]) * len(options[1])
    out = []
    for side, ((x, j), other) in enumerate(((a, b[0]), (b, a[0]))):
        route, moves = options[side][pick[side]][:2]
        out.append((x, j, moves, {"was": was, "clearance": best, "route": route, "tried": tried, "together": other}))
    return out


def least_gap(own: np.ndarray, other: np.ndarray, radii: np.ndarray) -> float:
    """m: the least clearance over K samples between one AIR's spheres, centres own [K, S, 3], and the
    others', other [K, m, S, 3] (radii [S]; inf when m is 0), exactly: measured sphere by sphere only at the
    samples whose bound (the distance between the two AIRs' bounding spheres) could be the least."""
    if other.shape[1] == 0:
        return np.inf

    def bounding(c):  # [..., S, 3] -> centre [..., 3], radius [...]
        middle = c.mean(axis=-2)
        return middle, (np.linalg.norm(c - middle[..., None, :], axis=-1) + radii).max(axis=-1)

    (ca, ra), (cb, rb) = bounding(own), bounding(other)
    bound = (np.linalg.norm(ca[:, None] - cb, axis=-1) - ra[:, None] - rb).min(axis=1)  # [K]

    both = np.tile(radii, other.shape[1])

    def exact(k):  # squared distances by a batched matrix product, not a broadcast difference
        a, b = own[k], other[k].reshape(len(k), -1, 3)
        d2 = (
            np.einsum("ksc,ksc->ks", a, a)[:, :, None]
            + np.einsum("kpc,kpc->kp", b, b)[:, None]
            - 2 * a @ b.transpose(0, 2, 1)
        )
        return float((np.sqrt(np.maximum(d2, 0.0)) - radii[:, None] - both).min())

    order = np.argsort(bound, kind="stable")
    least = exact(order[:32])
    return min(least, exact(np.flatnonzero(bound < least))) if np.any(bound < least) else least


def _overlapping(spans, pieces, pair, lo: float, hi: float):
    """(AIR, window) of the two AIRs `pair` whose transitions overlap the stretch [lo, hi] s."""
    for x in pair:
        for w, window in enumerate(spans[x]):
            if not pieces[x][w]:
                continue
            end = window.t1 if window.t1 is not None else max(p.t1 for p in pieces[x][w])
            if window.t0 < hi and lo < end:
                yield x, w


def _joined(motion: AirMotion, moves: list[list]) -> AirMotion:
    """An AIR's motion with its layings and the moves of its windows as they are now."""
    if not motion.pieces:
        return motion
    got = [p for p in motion.pieces if p.kind == "laying"] + [p for ps in moves for p in ps]
    return AirMotion(sorted(got, key=lambda p: (p.t0, p.t1)))


def _clearance(ways: TransitionPlanner, window: Window, others: list, plan, air: int):
    """A function of a transition's moves: m, their least clearance from the other AIRs' motions `others`
    (every one but `air`, in order), every `sample_time` s over the window."""
    order = [air] + [y for y in range(len(plan.airs)) if y != air]
    base_z, radii, step = np.asarray(plan.base_z)[order], ways.robot.spheres.radii, ways.limits.sample_time
    seen = {}  # the other AIRs' spheres [K, n - 1, S, 3], by the window's end: they do not change here

    def clearance(moves) -> float:
        end = window.t1 if window.t1 is not None else max(p.t1 for p in moves)
        t = _grid(window.t0, end, step)
        if end not in seen:
            seen[end] = motion_states(ways.robot, base_z[1:], others, t)[0]
        own = motion_states(ways.robot, base_z[:1], [AirMotion(sorted(moves, key=lambda p: (p.t0, p.t1)))], t)[0][:, 0]
        return least_gap(own, seen[end], radii)

    return clearance


def _best(ways: TransitionPlanner, window: Window, current: list, others: list, plan, air: int):
    """(the moves chosen, its report entry) for one transition whose moves are `current`, against the other
    AIRs' motions `others`; None when the transition as it is keeps clear of them (at least 0 m)."""
    clearance = _clearance(ways, window, others, plan, air)

    was = clearance(current)
    if was >= 0.0:
        return None
    best, best_clearance, tried, route = None, was, 1, None
    for alternative, moves in islice(_alternatives(ways, window, current), MAX_ROUTES - 1):
        tried += 1
        got = clearance(moves)
        if got > best_clearance:
            best, best_clearance, route = moves, got, alternative
        if got >= AVOID_CLEARANCE:
            break
    entry = {"was": was, "clearance": best_clearance, "route": route, "tried": tried}
    return (current if best is None else best), entry


def _routes(ways: TransitionPlanner, window: Window):
    """(off, on, wait) in the order tried: the ways as they are with each wait, then the other ways, the
    fewest changed first."""
    waits = WAITS if window.b is not None else WAITS[:1]
    yield from ((0, 0, w) for w in waits)
    n_off = 1 if window.a is None else len(ways.options(window.a, window.normal_a, window.air))
    n_on = 1 if window.b is None else len(ways.options(window.b, window.normal_b, window.air))
    pairs = sorted(((f, o) for f in range(n_off) for o in range(n_on) if f or o), key=lambda p: (p[0] + p[1], p))
    for f, o in pairs:
        yield from ((f, o, w) for w in waits)


def _alternatives(ways: TransitionPlanner, window: Window, current: list):
    """((off, on, wait), moves) of the routes other than `current` (a transition's moves) in `_routes`' order,
    those that apply and need no more time than `current` does."""
    short = max((m.speedup for m in current), default=1.0)
    for route in _routes(ways, window):
        moves = ways.transition(window, *route)
        if moves and max(m.speedup for m in moves) <= short + 1e-12 and not _same(moves, current):
            yield route, moves


def _grid(lo: float, hi: float, step: float) -> np.ndarray:
    """[K] s: lo to hi at most `step` apart."""
    return np.linspace(lo, hi, max(int(np.ceil((hi - lo) / step)) + 1, 2))


def _same(a: list, b: list) -> bool:
    return len(a) == len(b) and all(
        x.kind == y.kind and abs(x.t0 - y.t0) < 1e-12 and np.array_equal(x.a, y.a) and np.array_equal(x.b, y.b)
        for x, y in zip(a, b)
    )
