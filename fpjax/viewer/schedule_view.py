"""A schedule as the viewer reads it (pure numpy): each AIR's state at time t, where its roller is
(MODEL.md's o_i(t)) and the bars of its Gantt chart.

MODEL.md's schedule, per AIR: after finishing tool-path k (or at 0, before its first) the AIR is in
transition for t^t, then waits until the next start, lays the tool-path from start to finish, and is
done after its last finish.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fpjax.config import AIRSpec
from fpjax.geometry import points_along
from fpjax.instance import Instance


@dataclass(frozen=True)
class Task:
    """One row of a schedule (FORMATS.md)."""

    toolpath: str
    air: int
    start: float  # s
    finish: float  # s
    idle: float  # s: waiting before start, after the transition


@dataclass(frozen=True)
class AirState:
    state: str  # transition, waiting, laying or done
    toolpath: str | None  # laying: the one laid; transition or waiting: the next one; done: None

    def describe(self) -> str:
        if self.state == "laying":
            return f"laying {self.toolpath}"
        if self.state == "transition":
            return f"transition to {self.toolpath}"
        if self.state == "waiting":
            return f"waiting for {self.toolpath}"
        return "done"


@dataclass(frozen=True)
class Bar:
    """A span of the Gantt chart."""

    air: int
    kind: str  # transition, idle or laying
    begin: float  # s
    end: float  # s
    toolpath: str


def solution_tasks(
    solution: dict, instance: Instance, airs: tuple[AIRSpec, ...], waits: dict[str, float] | None = None
) -> list[Task]:
    """A solution's schedule: its rows when the file has them, else Stage 1's simulation of its sequences;
    with `waits` {tool-path id: s} (a plan's, docs/model.md "Waits") that simulation shifted by them, whose
    idle time includes the waits."""
    if "schedule" in solution and not waits:
        return [Task(r["toolpath"], int(r["air"]), r["start"], r["finish"], r["idle"]) for r in solution["schedule"]]
    from fpjax.planning.timeline import build_timeline  # jax: only for files written without a schedule

    shift = {instance.index[pid]: s for pid, s in (waits or {}).items()}
    timeline = build_timeline(instance, airs, solution["sequences"], shift)
    tasks = []
    for i, seq in enumerate(timeline.sequences):
        free_at = 0.0
        for k in seq:
            ready = free_at + airs[i].transition_time
            tasks.append(Task(instance.ids[k], i, timeline.start[k], timeline.finish[k], timeline.start[k] - ready))
            free_at = timeline.finish[k]
    return tasks


def tasks_by_air(tasks: list[Task], n_airs: int) -> list[list[Task]]:
    """Per AIR, its tasks in the order it lays them."""
    out: list[list[Task]] = [[] for _ in range(n_airs)]
    for task in sorted(tasks, key=lambda r: r.start):
        out[task.air].append(task)
    return out


def makespan(tasks: list[Task]) -> float:
    return max((r.finish for r in tasks), default=0.0)


def air_state(tasks: list[Task], transition_time: float, t: float) -> AirState:
    """One AIR's state at time t from its tasks (in order)."""
    free_at = 0.0  # finish_0 = 0: the first transition starts at time 0
    for task in tasks:
        if t < task.start:
            return AirState("transition" if t < free_at + transition_time else "waiting", task.toolpath)
        if t < task.finish:
            return AirState("laying", task.toolpath)
        free_at = task.finish
    return AirState("done", None)


def roller_position(tasks: list[Task], instance: Instance, air: AIRSpec, t: float) -> np.ndarray | None:
    """[3] MODEL.md's o_i(t): at the first waypoint before the first start, on the polyline while
    laying, moving straight to the next first waypoint during t^t, then waiting there; None when done."""
    previous_end = None
    for task in tasks:
        k = instance.index[task.toolpath]
        points = instance.toolpath(k).waypoints
        if t < task.start:
            if previous_end is None or air.transition_time <= 0:
                return points[0].copy()
            ready = task.start - task.idle
            frac = np.clip(1.0 - (ready - t) / air.transition_time, 0.0, 1.0)
            return previous_end + frac * (points[0] - previous_end)
        if t < task.finish:
            return points_along(points, air.speed * (t - task.start))
        previous_end = points[-1]
    return None


def gantt_bars(tasks: list[Task], airs: tuple[AIRSpec, ...]) -> list[Bar]:
    """Per task: the transition before it, its idle wait (when any) and its laying."""
    bars = []
    for r in tasks:
        ready = r.start - r.idle
        bars.append(Bar(r.air, "transition", ready - airs[r.air].transition_time, ready, r.toolpath))
        if r.idle > 0:
            bars.append(Bar(r.air, "idle", ready, r.start, r.toolpath))
        bars.append(Bar(r.air, "laying", r.start, r.finish, r.toolpath))
    return bars
