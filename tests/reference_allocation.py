"""An independent plain-Python reading of MODEL.md's Stage 1 (schedule and objectives), for the tests.
It shares no code with fpjax: lists, floats and math only."""

import math


def decode(perm, counts, layer_sizes):
    """Per AIR, its tool-paths in execution order (layer by layer, chunk order)."""
    n = len(counts)
    seqs = [[] for _ in range(n)]
    offset = 0
    for z, size in enumerate(layer_sizes):
        layer = list(perm[offset : offset + size])
        at = 0
        for i in range(n):
            seqs[i] += layer[at : at + counts[i][z]]
            at += counts[i][z]
        assert at == size
        offset += size
    return seqs


def schedule(seqs, lengths, prereqs, speed, transition):
    """start, finish, idle per tool-path; tool-paths are processed in an order that respects both each
    AIR's sequence and the prerequisites (repeatedly take any AIR whose next task is released)."""
    start, finish, idle = {}, {}, {}
    nxt = [0] * len(seqs)
    free = [0.0] * len(seqs)
    remaining = sum(len(s) for s in seqs)
    while remaining:
        progressed = False
        for i, seq in enumerate(seqs):
            if nxt[i] == len(seq):
                continue
            k = seq[nxt[i]]
            if any(j not in finish for j in prereqs[k]):
                continue
            release = max([finish[j] for j in prereqs[k]], default=0.0)
            ready = free[i] + transition[i]
            start[k] = max(ready, release)
            idle[k] = start[k] - ready
            finish[k] = start[k] + lengths[k] / speed[i]
            free[i] = finish[k]
            nxt[i] += 1
            remaining -= 1
            progressed = True
        assert progressed, "deadlock"
    return start, finish, idle


def completion(seqs, lengths, idle, speed, transition, weight):
    return [sum(lengths[k] / speed[i] + transition[i] + weight[i] * idle[k] for k in seq) for i, seq in enumerate(seqs)]


def _lerp(a, b, w):
    return [a[c] + w * (b[c] - a[c]) for c in range(3)]


def _on_polyline(points, arc):
    for a, b in zip(points, points[1:]):
        seg = math.dist(a, b)
        if arc <= seg:
            return _lerp(a, b, arc / seg if seg > 0 else 0.0)
        arc -= seg
    return list(points[-1])


def position(t, seq, start, finish, waypoints, speed, transition):
    """o_i(t) of MODEL.md, or None once the AIR has finished (or has nothing to do)."""
    if not seq or t > finish[seq[-1]]:
        return None
    if t < start[seq[0]]:
        return list(waypoints[seq[0]][0])
    for r, k in enumerate(seq):
        if start[k] <= t <= finish[k]:
            return _on_polyline(waypoints[k], speed * (t - start[k]))
        nxt = seq[r + 1] if r + 1 < len(seq) else None
        if nxt is not None and finish[k] < t < start[nxt]:
            if t <= finish[k] + transition:
                w = (t - finish[k]) / transition if transition > 0 else 1.0
                return _lerp(waypoints[k][-1], waypoints[nxt][0], w)
            return list(waypoints[nxt][0])
    raise AssertionError("unreachable")


def hausdorff(a, b):
    ab = max(min(math.dist(p, q) for q in b) for p in a)
    ba = max(min(math.dist(p, q) for q in a) for p in b)
    return max(ab, ba)


def objectives(seqs, waypoints, prereqs, speed, transition, weight, dt, bases=None):
    """All four objectives (min_distance in its own sense: larger is better)."""
    lengths = [sum(math.dist(a, b) for a, b in zip(w, w[1:])) for w in waypoints]
    start, finish, idle = schedule(seqs, lengths, prereqs, speed, transition)
    t_i = completion(seqs, lengths, idle, speed, transition, weight)
    t_end = max(finish.values())
    best, reach = math.inf, 0.0
    for j in range(math.ceil(t_end / dt) + 1):
        tau = j * dt
        pos = [position(tau, s, start, finish, waypoints, speed[i], transition[i]) for i, s in enumerate(seqs)]
        for i in range(len(seqs)):
            for h in range(i + 1, len(seqs)):
                if pos[i] is not None and pos[h] is not None:
                    best = min(best, math.dist(pos[i], pos[h]))
            if bases is not None and pos[i] is not None:
                reach += math.dist(pos[i], bases[i])
    if best == math.inf:
        pts = [p for w in waypoints for p in w]
        best = math.dist([min(p[c] for p in pts) for c in range(3)], [max(p[c] for p in pts) for c in range(3)])
    consecutive = sum(hausdorff(waypoints[a], waypoints[b]) for s in seqs for a, b in zip(s, s[1:]))
    return {
        "makespan": max(t_i),
        "min_distance": best,
        "consecutive_distance": consecutive,
        "reachability": reach,
        "start": start,
        "finish": finish,
        "idle": idle,
        "completion": t_i,
    }
