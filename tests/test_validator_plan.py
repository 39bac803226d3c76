"""The validator's checks of the plan as a whole, each broken on purpose: an AIR that moves while it
executes nothing, a step at the wrong time, a waypoint executed again, by another AIR, or never, a plan
cut short; and its schedule against the plain-Python reference of Stage 1 (tests/reference_allocation)."""

import json

import numpy as np
import pytest

from fpjax.cli import main
from fpjax.planning.execution import schedule_visits
from fpjax.planning.validate import validate_plan
from tests import reference_allocation as ref
from tests.plan_edits import edited, set_pose

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan


@pytest.fixture(scope="module")
def feasible(patch_plan):
    part, _, _, _, plan = patch_plan
    return part, plan


def rows_of(plan, part):
    report = validate_plan(plan, part)
    return report, [
        (r["constraint"], r["step"], r["air"], r.get("detail"), r.get("waypoint")) for r in report["violations"]
    ]


def idle_before_active(plan, air):
    """A step where `air` executes nothing and executes a later waypoint of the same tool-path next."""
    for t in range(1, len(plan.times) - 1):
        nxt = plan.waypoints[t + 1][air]
        if plan.waypoints[t][air] is None and nxt is not None and not nxt.endswith("/0"):
            return t
    raise AssertionError("no such step")


def test_the_schedule_is_the_reference_schedule(feasible):
    part, plan = feasible
    inst = part.instance
    seqs = [[inst.index[p] for p in seq] for seq in plan.sequences]
    toolpaths = [inst.toolpath(k) for k in range(inst.n_paths)]
    prereqs = [list(np.flatnonzero(inst.prerequisites[k])) for k in range(inst.n_paths)]
    due = schedule_visits([tp.waypoints for tp in toolpaths], prereqs, list(inst.layer), plan.airs, seqs)
    lengths = [float(inst.lengths[k]) for k in range(inst.n_paths)]
    start, finish, _ = ref.schedule(
        seqs, lengths, [set(p) for p in prereqs], [a.speed for a in plan.airs], [a.transition_time for a in plan.airs]
    )
    for i, seq in enumerate(seqs):
        firsts = [d for d in due[i] if d.m == 0]
        assert [d.k for d in firsts] == seq
        assert [d.time for d in firsts] == pytest.approx([start[k] for k in seq], abs=1e-9)
        lasts = [d for d in due[i] if d.m == inst.n_waypoints[d.k] - 1]
        assert [d.time for d in lasts] == pytest.approx([finish[k] for k in seq], abs=1e-9)
    # ... and the planned steps are at those times, every waypoint once.
    planned = sorted((t, i, label) for t, row in enumerate(plan.waypoints) for i, label in enumerate(row) if label)
    assert len(planned) == sum(len(d) for d in due) == int(inst.n_waypoints.sum())


def test_an_idle_air_that_moves(feasible):
    part, plan = feasible
    t = idle_before_active(plan, 0)
    broken = edited(plan)
    broken.joints[t, 0, 5] += 0.07  # the roller spun on its axis between two of its waypoints
    report, rows = rows_of(broken, part)
    assert rows == [("hold_motion", t, 0, "moved while executing no waypoint", None)]
    assert report["violations"][0]["value"] == pytest.approx(0.07, abs=1e-12)


def test_a_step_at_the_wrong_time(feasible):
    part, plan = feasible
    t = idle_before_active(plan, 0) + 1  # AIR 0 executes a waypoint here, AIR 1 nothing
    broken = edited(plan)
    broken.times[t] += 0.01
    report, rows = rows_of(broken, part)
    assert [r[:3] for r in rows] == [("schedule_error", t, 0)]
    assert report["violations"][0]["value"] == pytest.approx(0.01, abs=1e-9)


def test_a_waypoint_executed_again(feasible):
    part, plan = feasible
    t = idle_before_active(plan, 0) + 1
    label = plan.waypoints[t][0]
    pid, _, m = label.rpartition("/")
    broken = edited(plan)
    broken.waypoints[t][0] = f"{pid}/{int(m) - 1}"
    _, rows = rows_of(broken, part)
    order = [r for r in rows if r[0] == "execution_order"]
    assert order == [
        ("execution_order", t, 0, "executed again", f"{pid}/{int(m) - 1}"),
        ("execution_order", t, 0, "never executed", label),
    ]
    # Its pose is measured against the waypoint it names: the roller is a waypoint (8 cm) off.
    assert ("position_error", t, 0) in [r[:3] for r in rows]


def test_a_waypoint_executed_by_the_other_air(feasible):
    part, plan = feasible
    t = idle_before_active(plan, 0) + 1
    label = plan.waypoints[t][0]
    broken = edited(plan)
    broken.waypoints[t] = [None, label]
    _, rows = rows_of(broken, part)
    assert ("execution_order", t, 1, "not in this AIR's sequence", label) in rows
    assert ("execution_order", t, 0, "never executed", label) in rows
    assert ("hold_motion", t, 0, "moved while executing no waypoint", None) in rows  # AIR 0 took its pose


def test_a_waypoint_never_executed(feasible):
    part, plan = feasible
    t = idle_before_active(plan, 0) + 1
    label = plan.waypoints[t][0]
    broken = edited(plan)
    broken.waypoints[t][0] = None
    set_pose(broken, t, 0, base=plan.bases[t - 1, 0], joints=plan.joints[t - 1, 0])  # it holds still
    report, rows = rows_of(broken, part)
    assert rows == [("execution_order", t, 0, "never executed", label)]
    assert report["checked"]["complete"]


def test_a_plan_cut_short_is_partial_and_says_so(feasible, tmp_path, capsys):
    part, plan = feasible
    short = edited(plan)
    keep = 10
    short.times, short.bases, short.joints = plan.times[:keep], plan.bases[:keep], plan.joints[:keep]
    short.waypoints = short.waypoints[:keep]
    report = validate_plan(short, part)
    assert report["feasible"] and report["checked"]["complete"] is False
    assert report["checked"]["waypoints_due"] == int(part.instance.n_waypoints.sum())
    # From the command line: written with the part's instance file beside it, then validated.
    from fpjax.instance_file import save_instance
    from fpjax.plan_file import save_plan

    save_instance(part.instance, tmp_path / "patch.json")
    short.instance_file = "patch.json"
    save_plan(short, tmp_path / "short.plan.json")
    assert main(["validate", str(tmp_path / "short.plan.json")]) == 0
    out = capsys.readouterr().out
    assert f"partial plan: {keep} steps, {keep} of the {report['checked']['waypoints_due']} waypoints" in out
    assert "feasible so far: every constraint holds on the steps planned (not a whole plan)" in out
    data = json.loads((tmp_path / "short.plan.json").read_text())
    assert data["format"] == "fpjax-plan/5" and data["sequences"] == plan.sequences
