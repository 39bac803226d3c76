"""The plan as a whole, for the validator: which waypoint each AIR executes at each step, and when, against
the allocation's sequences and MODEL.md's schedule; and that an AIR with no waypoint at a step holds its pose.

The schedule is written again here in plain Python (MODEL.md, Stage 1), sharing nothing with the planner's
timeline: the validator must not agree with the planner because they run the same code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fpjax.geometry import arc_lengths

TIME_TOLERANCE = 1e-6  # s: the planner merges waypoint times closer than this into one step
HOLD_TOLERANCE = 1e-9  # m and rad: an AIR that holds its pose moves less than this


@dataclass(frozen=True)
class Due:
    """A waypoint an AIR must execute: tool-path row k, waypoint m, at `time` (s)."""

    k: int
    m: int
    time: float


def schedule_visits(
    waypoints: list[np.ndarray], prerequisites: list[list[int]], layer: list[int], airs, sequences, waits=None
):
    """Per AIR, the waypoints it executes in order with their times (MODEL.md's schedule: release, start,
    finish; waypoint m of tool-path k at start_k + arc length to m / v_i). `waypoints[k]` [M_k, 3],
    `prerequisites[k]` the rows laid before k, `layer[k]` its layer, `sequences[i]` AIR i's rows in order
    (layer by layer); `waits` {k: s}: a wait added before row k's start (the schedule shifted so). Returns
    [n][...] lists of Due."""
    waits = waits or {}
    finish: dict[int, float] = {}
    free = [0.0] * len(airs)
    start: dict[int, float] = {}
    # Layer by layer, every AIR's tool-paths of that layer in its order: a prerequisite is always in an
    # earlier layer, so its finish is known when it is needed.
    for z in sorted(set(layer)):
        for i, seq in enumerate(sequences):
            for k in seq:
                if layer[k] != z:
                    continue
                length = float(arc_lengths(waypoints[k])[-1])
                release = max((finish[j] for j in prerequisites[k]), default=0.0)
                start[k] = max(free[i] + airs[i].transition_time, release) + waits.get(k, 0.0)
                finish[k] = start[k] + length / airs[i].speed
                free[i] = finish[k]
    out = []
    for i, seq in enumerate(sequences):
        due = []
        for k in seq:
            arcs = arc_lengths(waypoints[k])
            due += [Due(k, m, start[k] + float(arcs[m]) / airs[i].speed) for m in range(len(arcs))]
        out.append(due)
    return out


def base_change(a, b) -> float:
    """The larger of the x, y shifts (m) and the turn (rad, wrapped) between two base poses [x, y, yaw]."""
    turn = np.arctan2(np.sin(a[2] - b[2]), np.cos(a[2] - b[2]))
    return float(max(np.max(np.abs(np.asarray(a[:2]) - b[:2])), abs(turn)))


def pose_change(a_base, a_joints, b_base, b_joints) -> float:
    """The largest change between two poses: the base's (`base_change`) and the joints' (rad)."""
    return max(base_change(a_base, b_base), float(np.max(np.abs(a_joints - b_joints))))


def execution_rows(times, bases, joints, waypoint_of, due, labels):
    """Violations of the plan as a whole, as validator rows, and the worst values.

    `times` [T], `bases` [T, n, 3], `joints` [T, n, dof]; `waypoint_of[t][i]` = (k, m) when AIR i executes
    waypoint m of tool-path k at step t; `due` from `schedule_visits`; `labels[k]` tool-path ids.
    - execution_order: a waypoint that is not the next one of the AIR's sequence (another AIR's, one
      executed again, one out of order), and a waypoint the AIR should have executed by the plan's last
      step but did not (a plan of the first steps only is partial, not wrong);
    - schedule_error: the step's time against the schedule's time of the waypoint executed there;
    - hold_motion: the pose change of an AIR that executes nothing at a step, since the step before.
    Returns (rows, worst, complete)."""
    T, n = len(times), len(due)
    rows, worst = [], {"schedule_error": 0.0, "hold_motion": 0.0, "execution_order": 0}

    def row(t, i, name, value, bound, k=None, m=None, detail=None):
        out = {"step": int(t), "air": int(i), "constraint": name, "value": float(value), "bound": float(bound)}
        if k is not None:
            out["waypoint"] = f"{labels[k]}/{m}"
        if detail:
            out["detail"] = detail
        rows.append(out)

    def nearest_step(time):
        return int(np.argmin(np.abs(np.asarray(times) - time))) if T else 0

    last = float(times[-1]) if T else -np.inf
    for i in range(n):
        expected = due[i]
        where = {(d.k, d.m): r for r, d in enumerate(expected)}
        done = 0  # expected[:done] are executed (or reported missed)
        for t in range(T):
            got = waypoint_of[t][i]
            if got is None:
                if t > 0:
                    change = pose_change(bases[t, i], joints[t, i], bases[t - 1, i], joints[t - 1, i])
                    worst["hold_motion"] = max(worst["hold_motion"], change)
                    if change > HOLD_TOLERANCE:
                        row(t, i, "hold_motion", change, HOLD_TOLERANCE, detail="moved while executing no waypoint")
                continue
            k, m = got
            r = where.get((k, m))
            if r is None or r < done:
                why = "not in this AIR's sequence" if r is None else "executed again"
                row(t, i, "execution_order", 1, 0, k, m, why)
                continue
            for skipped in expected[done:r]:
                row(nearest_step(skipped.time), i, "execution_order", 1, 0, skipped.k, skipped.m, "never executed")
            done = r + 1
            error = abs(float(times[t]) - expected[r].time)
            worst["schedule_error"] = max(worst["schedule_error"], error)
            if error > TIME_TOLERANCE:
                row(t, i, "schedule_error", error, TIME_TOLERANCE, k, m, f"scheduled at {expected[r].time:.6f} s")
        for skipped in expected[done:]:
            if skipped.time - last < TIME_TOLERANCE:  # due by the plan's last step
                row(nearest_step(skipped.time), i, "execution_order", 1, 0, skipped.k, skipped.m, "never executed")
    worst["execution_order"] = sum(r["constraint"] == "execution_order" for r in rows)
    end = max((d.time for seq in due for d in seq), default=-np.inf)
    complete = end - last < TIME_TOLERANCE
    return rows, worst, complete
