"""Waits (planning/stage2.py): a transition that does not fit its window makes the next tool-path wait, the
schedule shifts by MODEL.md's rule, the steps are planned again; the plan file carries the waits and the
validator checks the steps against the schedule they shift (execution.schedule_visits)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from fpjax.config import AIRSpec
from fpjax.errors import InputError
from fpjax.plan_file import load_plan, parse_plan, plan_to_json, save_plan
from fpjax.planning.execution import schedule_visits
from fpjax.planning.stage2 import WAIT_MARGIN
from fpjax.planning.validate import validate_plan

pytestmark = pytest.mark.xdist_group("patch_plan")  # the patch's planner is compiled on that worker

# tight_patch_plan (conftest.py): the patch planned by `fpjax plan` with transitions too short for their moves.


def test_short_transitions_get_waits_and_the_replanned_motion_fits_them(tight_patch_plan):
    part, got, printed, path = tight_patch_plan
    plan, report = got.plan, got.plan.report
    assert load_plan(path).waits == plan.waits  # what the command wrote
    # The first round's motion had transitions short of their windows; the waits are their shortfalls with
    # the margin, summed over the rounds, and the last round's motion fits every one.
    assert got.rounds >= 2 and got.short[0] and not got.short[-1]
    scale, extra = WAIT_MARGIN
    expected = {}
    for short in got.short:
        for pid, s in short.items():
            expected[pid] = expected.get(pid, 0.0) + scale * s + extra
    assert plan.waits == pytest.approx(expected, abs=1e-12)
    motion = report["motion"]
    assert not [r for r in motion["violations"] if r["constraint"] == "transition_time"]
    assert report["feasible"] and report["violations"] == [] and report["unreached"] == []
    # The steps follow MODEL.md's schedule with those waits (written here from the rule, in plain numpy):
    # each waited tool-path starts its wait after max(ready, release).
    inst = part.instance
    airs = plan.airs
    finish, free = {}, [0.0] * len(airs)
    starts = {}
    for z in sorted(set(inst.layer)):
        for i, seq in enumerate(plan.sequences):
            for pid in seq:
                k = inst.index[pid]
                if inst.layer[k] != z:
                    continue
                release = max((finish[j] for j in np.flatnonzero(inst.prerequisites[k])), default=0.0)
                starts[pid] = max(free[i] + airs[i].transition_time, release) + plan.waits.get(pid, 0.0)
                finish[k] = free[i] = starts[pid] + float(inst.lengths[k]) / airs[i].speed
    first = {}
    for t, row in enumerate(plan.waypoints):
        for label in row:
            if label is not None and label.endswith("/0"):
                first[label[:-2]] = plan.times[t]
    assert first == pytest.approx(starts, abs=1e-6)  # steps merge times 1e-6 apart
    assert plan.times[-1] == pytest.approx(max(finish.values()), abs=1e-9)
    # The command says so: the rounds, how many tool-paths wait and for how long, the new makespan (the
    # allocation file's is 0: a stand-in).
    assert f"over {got.rounds} rounds (below) (scene" in printed
    longest = max(plan.waits, key=plan.waits.get)
    assert (
        f"waits: {len(plan.waits)} tool-paths wait for a transition that did not fit, {sum(plan.waits.values()):.1f} s "
        f"in all (the longest {plan.waits[longest]:.2f} s, before {longest}); makespan {plan.times[-1]:.1f} s "
        "(the allocation's 0.0 s)"
    ) in printed
    assert "feasible: every constraint holds" in printed


def test_the_validator_checks_the_steps_against_the_waits(tight_patch_plan):
    part, got, _, _ = tight_patch_plan
    plan = got.plan
    dropped = next(iter(plan.waits))
    edited = dataclasses.replace(plan, waits={p: s for p, s in plan.waits.items() if p != dropped})
    rows = [r for r in validate_plan(edited, part)["violations"] if r["constraint"] == "schedule_error"]
    # Every waypoint of the tool-path that lost its wait is off its schedule by that wait, or more where an
    # earlier wait of the same AIR was dropped with it; nothing else moved.
    assert rows and {r["waypoint"].split("/")[0] for r in rows} >= {dropped}
    m_count = int(part.instance.waypoint_mask[part.instance.index[dropped]].sum())
    off = [r["value"] for r in rows if r["waypoint"].split("/")[0] == dropped]
    assert len(off) == m_count and min(off) == pytest.approx(plan.waits[dropped], abs=1e-6)


def test_waits_round_trip_through_the_plan_file_and_bad_ones_are_named(tight_patch_plan, tmp_path):
    _, got, _, _ = tight_patch_plan
    path = tmp_path / "tight.plan.json"
    save_plan(got.plan, path)
    back = load_plan(path)
    assert back.waits == got.plan.waits and list(back.waits) == list(got.plan.waits)
    data = json.loads(path.read_text())
    assert data["format"] == "fpjax-plan/5" and data["waits"] == got.plan.waits
    pid = next(iter(got.plan.waits))
    for edit, message in [
        (lambda d: d["waits"].update({"L9-P99": 1.0}), r"waits\.L9-P99.*not a tool-path of the plan's sequences"),
        (lambda d: d["waits"].update({pid: -1.0}), rf"waits\.{pid}.*positive"),
        (lambda d: d["waits"].update({pid: "1"}), rf"waits\.{pid}.*finite number"),
        (lambda d: d.update(waits=[1.0]), r"waits.*expected an object"),
        (lambda d: d.update(format="fpjax-plan/4"), r"waits.*fpjax-plan/4 plan has none"),
    ]:
        bad = json.loads(json.dumps(data))
        edit(bad)
        with pytest.raises(InputError, match=message):
            parse_plan(bad, "bad.json")
    # A version 4 plan (no waits) is still read, with none.
    old = {k: v for k, v in data.items() if k != "waits"} | {"format": "fpjax-plan/4"}
    assert parse_plan(old, "old.json").waits == {}
    assert "waits" not in plan_to_json(dataclasses.replace(got.plan, waits={}))


def test_schedule_visits_adds_each_wait_after_the_max_of_ready_and_release():
    # Two AIRs, speed 1, t^t 1: A (1 m) then C (1 m, after B) for AIR 0, B (4 m) for AIR 1; hand-worked.
    waypoints = [
        np.array([[0.0, 0, 0], [1, 0, 0]]),
        np.array([[0.0, 0, 0], [4, 0, 0]]),
        np.array([[0.0, 0, 0], [1, 0, 0]]),
    ]
    airs = [AIRSpec("a", speed=1.0, transition_time=1.0)] * 2
    due = schedule_visits(waypoints, [[], [], [1]], [0, 0, 1], airs, [[0, 2], [1]], {1: 2.0})
    # B: 1 + 2 = 3 to 7; A: 1 to 2; C: max(2 + 1, 7) = 7 to 8.
    assert [(d.k, d.time) for d in due[0]] == [(0, 1.0), (0, 2.0), (2, 7.0), (2, 8.0)]
    assert [(d.k, d.time) for d in due[1]] == [(1, 3.0), (1, 7.0)]


def test_once_a_laying_is_too_fast_the_next_round_times_every_laying(patch_plan, monkeypatch):
    # stage2.plan_solution's rounds: the first finds L1-P01's laying too fast (the motion check's rows as
    # stage2.fast_layings reads them, made so here); the second round places every tool-path with its
    # laying timed (Exits.timed): each placement asks the LayingPlanner's peaks of the tool-path laid at
    # its waypoints' step times (the segments' lengths at the AIR's speed). Peaks within the limits
    # (stood in for here: the real ones, tests/test_motion.py) are accepted, and no third round runs.
    from fpjax.planning import stage2
    from fpjax.planning.laying import LayingPlanner
    from tests.instances import PATCH_SEQUENCES

    part, planner, airs, _, _ = patch_plan
    inst = part.instance
    timed, asked = [], []
    plan = planner.plan

    def recorded(*args, exits=None, **kwargs):
        timed.append(exits.timed)
        return plan(*args, exits=exits, **kwargs)

    def peaks(self, k, times, poses, base_z, waypoints, normals):
        asked.append((k, np.asarray(times), np.asarray(poses)))
        return 0.5, 0.5

    monkeypatch.setattr(planner, "plan", recorded)
    monkeypatch.setattr(LayingPlanner, "peaks", peaks)
    monkeypatch.setattr(stage2, "fast_layings", lambda rows: {"L1-P01"})  # asked after the first round only
    got = stage2.plan_solution(planner, part, airs, PATCH_SEQUENCES, ("dome-patch", None, "patch.alloc.json#0"))
    assert timed == [False, True] and got.rounds == 2 and got.fast == ["L1-P01"]
    assert got.plan.report["feasible"]
    assert {inst.ids[k] for k, _, _ in asked} == set(inst.ids)  # every tool-path's placement asked
    for k, times, poses in asked:
        m = int(inst.waypoint_mask[k].sum())
        i = next(i for i, seq in enumerate(PATCH_SEQUENCES) if inst.ids[k] in seq)
        assert poses.shape == (m, 9)
        np.testing.assert_allclose(np.diff(times), inst.segment_lengths[k, : m - 1] / airs[i].speed, atol=1e-6)
