"""Stage 2 of one allocated solution, as `fpjax plan` runs it: the steps (planner.py), every AIR's motion
(transitions.py) and the validator's report, with waits where a transition does not fit its window.

A transition whose moves need more time than Stage 1's schedule gives it (the motion check's
`transition_time` rows) is not played faster: the tool-path after it waits (its shortfall plus
`WAIT_MARGIN`), the schedule shifts by MODEL.md's rule (timeline.py, execution.schedule_visits) and the
steps are planned again. A re-planned step may solve other poses, so this repeats until every transition
fits, at most `WAIT_ROUNDS` times; what still does not fit is reported as before, and so are the short
transitions of a plan with unreached waypoints (not feasible in any case: it is not planned again).

Every round places each tool-path where its plan allows the motion to come (planner.Exits: a clear way on
and off, joints a laying can follow). When the motion check finds a laying too fast for the joints (their
velocity or acceleration limit: the laying speed is the schedule's, not the arm's to choose), the next
rounds time every laying at each candidate base (`Exits.timed`): every one, not only those found, since a
tool-path placed elsewhere moves the AIR's bases for the ones after it. These rounds are the waits' rounds.

In every round, a transition that the motion check finds inside another AIR is planned again around the
other AIRs (planning/reroute.py) and the plan checked again; `Stage2.rerouted` says which, per round.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass, field

from fpjax.planning.laying import LayingPlanner
from fpjax.planning.motion import DEFAULT_MOTION, MotionLimits
from fpjax.planning.motion_check import transition_waits, validate_all
from fpjax.planning.planner import Exits, Planner, PlanResult, base_heights, plan_data
from fpjax.planning.reroute import reroute
from fpjax.planning.transitions import TransitionPlanner, plan_motion
from fpjax.planning.validate import PartModel

WAIT_ROUNDS = 3  # re-plans with longer waits, at most
WAIT_MARGIN = (1.1, 0.1)  # a short transition's wait: its shortfall times 1.1, plus 0.1 s


@dataclass
class Stage2:
    """What `plan_solution` returns: the last round's steps (`result`), its PlanData (`plan`, its report
    set) and the seconds spent over every round: planning the steps, the motion, the checks."""

    result: PlanResult
    plan: object  # fpjax.plan_file.PlanData
    short: list[dict[str, float]] = field(default_factory=list)  # per round: {tool-path id: s} transitions short
    seconds: dict[str, float] = field(default_factory=dict)
    fast: list[str] = field(default_factory=list)  # tool-path ids whose laying was too fast before Exits.timed
    rerouted: list[list[dict]] = field(default_factory=list)  # per round: the transitions re-planned (reroute.py)

    @property
    def rounds(self) -> int:
        """How many times the steps were planned."""
        return len(self.short)


def plan_solution(
    planner: Planner,
    part,
    airs,
    sequences: list[list[str]],
    refs: tuple[str, str | None, str],
    *,
    seed: int = 0,
    limits: MotionLimits = DEFAULT_MOTION,
    motion: bool = True,
    max_steps: int | None = None,
    progress=None,
    file: str = "plan",
) -> Stage2:
    """Plan `sequences` (per AIR, tool-path ids) of `part` (fpjax.parts.Part) for `airs` with `planner`.
    `refs`: the plan file's (instance, instance_file, allocation) references; `motion`: plan the motion
    (always left out of a plan of the first `max_steps` steps only); `progress(tool-paths finished)` after
    each step; `file` names the plan in the validator's errors. The report (plan.report) merges the
    unreached waypoints, and `feasible` needs none."""
    model = PartModel.of(part)
    waits: dict[str, float] = {}
    seconds: dict[str, float] = {}
    short, fast, rerouted = [], [], []
    # One transition and laying planner for every round and the motion: the ways off a tool-path the
    # placements tried are not found again.
    exits = None
    if motion and max_steps is None:
        z = base_heights(planner.robot, airs)
        exits = Exits(
            TransitionPlanner(planner.robot, z, model.hull, model.surface, limits), LayingPlanner(planner.robot, limits)
        )
    while True:
        t0 = time.perf_counter()
        if exits is not None:
            exits = dataclasses.replace(exits, timed=bool(fast))
        result = planner.plan(
            airs, sequences, seed=seed, progress=progress, max_steps=max_steps, waits=waits, exits=exits
        )
        plan = plan_data(result, planner, airs, *refs)
        t1 = time.perf_counter()
        if motion and max_steps is None:
            plan.motion = plan_motion(plan, part, limits, model, exits.ways, exits.follower)
        t2 = time.perf_counter()
        report = validate_all(plan, part, file, model)
        rows = report["motion"]["violations"] if report.get("motion") else []
        t3, tried = time.perf_counter(), []
        if exits is not None and any(r["constraint"] == "air_clearance" for r in rows):
            plan.motion, tried = reroute(plan, part, rows, exits.ways)
        t4 = time.perf_counter()
        if any(e["route"] is not None for e in tried):
            report = validate_all(plan, part, file, model)
            rows = report["motion"]["violations"]
        rerouted.append(tried)
        spent = {"steps": t1 - t0, "motion": t2 - t1 + t4 - t3, "check": t3 - t2 + time.perf_counter() - t4}
        for key, value in spent.items():
            seconds[key] = seconds.get(key, 0.0) + value
        more, too_fast = transition_waits(rows), [] if fast else sorted(fast_layings(rows))
        short.append(more)
        # A plan with unreached waypoints is not feasible whatever its transitions: no re-plan for it.
        if not (more or too_fast) or result.failures or len(short) > WAIT_ROUNDS:
            break
        fast = fast or too_fast
        scale, extra = WAIT_MARGIN
        for pid, shortfall in more.items():
            waits[pid] = waits.get(pid, 0.0) + scale * shortfall + extra
    report["unreached"] = [dict(f) for f in result.failures]
    report["feasible"] = report["feasible"] and not report["unreached"]
    plan.report = report
    return Stage2(result, plan, short, seconds, fast, rerouted)


def fast_layings(violations: list[dict]) -> set[str]:
    """The tool-path ids of the motion check's rows (`violations`) whose laying moves a joint faster or
    with more acceleration than its limit ("doing": "laying ID")."""
    return {
        row["doing"].split(" ", 1)[1]
        for row in violations
        if row["constraint"] in ("joint_velocity", "joint_acceleration") and row.get("doing", "").startswith("laying ")
    }
