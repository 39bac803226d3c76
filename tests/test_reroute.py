"""Transitions re-planned around the other AIRs (planning/reroute.py) and the routes they choose from
(planning/transitions.py: the waits and the clear ways), each against the motion check (its own samples
from time 0), exact distances to the part's triangles and forward kinematics."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from fpjax.planning.motion import AirMotion, Move, MoveData
from fpjax.planning.motion_check import check_motion, validate_all
from fpjax.planning.reroute import AVOID_CLEARANCE, _best, _together, reroute, transitions_of
from fpjax.planning.transitions import CLEARANCE, WAITS, TransitionPlanner, windows
from fpjax.planning.validate import link_transforms
from fpjax.planning.validate import sphere_centers as centers_of
from tests.plan_edits import mesh_distance, sphere_centers

pytestmark = pytest.mark.xdist_group("patch_plan")  # the session's patch plan and its motion (conftest.py)


@pytest.fixture(scope="module")
def ways(patch_motion):
    _, model, plan, _ = patch_motion
    return TransitionPlanner(plan.robot, plan.base_z, model.hull, model.surface, plan.motion.limits)


def air_windows(patch_motion, air):
    part, _, _, motions = patch_motion
    layings = [p for p in motions[air].pieces if p.kind == "laying"]
    return windows([(p.path, p.times, p.poses) for p in layings], part.instance.path_normals, air)


def driving_window(patch_motion, ways, air=0):
    """AIR `air`'s first transition between two tool-paths whose base moves, and its moves as planned."""
    for window in air_windows(patch_motion, air)[1:-1]:
        moves = ways.transition(window)
        if any(m.kind == "drive" for m in moves):
            return window, moves
    raise AssertionError("no transition drives")


def test_the_default_route_is_the_planned_motion(patch_motion, ways):
    _, _, _, motions = patch_motion
    for air, motion in enumerate(motions):
        planned = [p for p in motion.pieces if p.kind != "laying"]
        got = [m for w in air_windows(patch_motion, air) for m in ways.transition(w)]
        assert [(m.kind, m.t0, m.t1) for m in got] == [(p.kind, p.t0, p.t1) for p in planned]
        assert all(np.array_equal(m.a, p.a) and np.array_equal(m.b, p.b) for m, p in zip(got, planned))


def test_each_wait_spends_the_spare_time_before_its_knot(patch_motion, ways):
    window, planned = driving_window(patch_motion, ways)
    spare = window.t1 - window.t0 - sum(m.needed for m in planned)
    assert spare > 1.0
    kinds = [m.kind for m in planned]
    assert kinds[0] == "retract" and kinds.count("lower") == 2 and kinds[-1] == "approach"
    before = {  # the move that starts after the wait
        "folded": kinds.index("lower"),
        "early": kinds.index("drive"),
        "high": kinds.index("lower") + 1,
        "above": kinds.index("approach"),
        "retracted": 1,
        "lifted": 2,
    }
    for wait in WAITS:
        moves = ways.transition(window, 0, 0, wait)
        assert [(m.kind, tuple(m.a), tuple(m.b)) for m in moves] == [(m.kind, tuple(m.a), tuple(m.b)) for m in planned]
        assert moves[0].t0 == pytest.approx(window.t0, abs=1e-9) and moves[-1].t1 == pytest.approx(window.t1, abs=1e-9)
        gaps = np.array([b.t0 - a.t1 for a, b in zip(moves, moves[1:])])
        j = before[wait] - 1
        assert gaps[j] == pytest.approx(spare, abs=1e-9)
        assert np.abs(np.delete(gaps, j)).max() < 1e-9
        assert all(m.speedup <= 1 + 1e-9 for m in moves)
    # Before an AIR's first tool-path nothing drives: no "early" wait.
    assert ways.transition(air_windows(patch_motion, 0)[0], 0, 0, "early") == []


def test_every_way_off_a_pose_keeps_off_the_part_at_its_knots(patch_motion, ways):
    part, model, plan, _ = patch_motion
    window, _ = driving_window(patch_motion, ways)
    options = ways.options(window.a, window.normal_a, 0)
    leave = ways.leave(window.a, window.normal_a, 0)
    assert len(options) > 3
    assert [(k, tuple(p)) for k, p in options[0]] == [(k, tuple(p)) for k, p in leave]
    names = np.array(plan.robot.spheres.link_names)
    radii = plan.robot.spheres.radii
    for way in options:
        assert way[0][0] == "retract" and np.allclose(way[-1][1][3:], ways.carry)
    for way in options[:2] + options[-2:]:  # the exact distances, sphere by sphere, of a few
        for kind, pose in way:
            held = (names != "base_top") & ((names != "roller") | (kind != "retract"))
            centers = sphere_centers(plan.robot, pose[:3], plan.base_z[0], pose[3:])
            least = min(mesh_distance(c, model.surface.triangles) - r for c, r in zip(centers[held], radii[held]))
            assert least >= CLEARANCE - 1e-9


def test_a_transition_that_another_air_blocks_takes_a_way_around_it(patch_motion, ways):
    _, model, plan, _ = patch_motion
    robot, limits = plan.robot, plan.motion.limits
    window, planned = driving_window(patch_motion, ways)
    # AIR 1 stands where AIR 0's arm unfolds over the next tool-path: AIR 0's pose halfway through that move
    # turned half a turn about the vertical through its roller, so that both rollers meet there.
    unfold = next(m for m in planned if m.kind == "lower")
    pose = unfold.evaluate(np.array([0.5 * (unfold.t0 + unfold.t1)]))[0][0]
    roller = sphere_centers(robot, pose[:3], plan.base_z[0], pose[3:])[list(robot.spheres.link_names).index("roller")]
    blocker = pose.copy()
    blocker[:2], blocker[2] = 2 * roller[:2] - pose[:2], pose[2] + np.pi
    others = [AirMotion([], blocker)]

    def from_zero(moves):  # the window's moves `window.t0` earlier: the check samples from time 0
        return AirMotion(
            [Move(m.kind, m.t0 - window.t0, m.t1 - window.t0, m.a, m.b, limits, ways.velocity) for m in moves]
        )

    before = check_motion(robot, plan.base_z, [from_zero(planned)] + others, model, limits)
    hits = [r for r in before["violations"] if r["constraint"] == "air_clearance" and r["doing"] == "lower"]
    assert hits and min(r["value"] for r in hits) < -0.05

    moves, entry = _best(ways, window, planned, others, plan, 0)
    assert entry["route"] is not None and entry["was"] == pytest.approx(min(r["value"] for r in hits), abs=0.01)
    assert entry["clearance"] >= AVOID_CLEARANCE
    # The motion check agrees (AIR 1 stands wherever it was put: only AIR 0's rows and the pair's count); the
    # way taken keeps off the part and within the limits too.
    after = check_motion(robot, plan.base_z, [from_zero(moves)] + others, model, limits)
    assert [r for r in after["violations"] if r["air"] == 0 or r["constraint"] == "air_clearance"] == []
    assert after["worst"]["air_clearance"] == pytest.approx(entry["clearance"], abs=limits.sample_travel)
    # The reference: forward kinematics of both AIRs every 5 ms, every sphere pair by a broadcast difference.
    t = np.linspace(window.t0, window.t1, int((window.t1 - window.t0) / 0.005) + 1)
    q = AirMotion(moves).evaluate(t)[0]
    own = centers_of(robot, link_transforms(robot.chain, q[:, 3:], q[:, :3], np.full(len(t), plan.base_z[0])))
    other = sphere_centers(robot, blocker[:3], plan.base_z[1], blocker[3:])
    radii = robot.spheres.radii
    least = float((np.linalg.norm(own[:, :, None] - other, axis=-1) - radii[:, None] - radii).min())
    assert least >= AVOID_CLEARANCE - limits.sample_travel
    assert least == pytest.approx(entry["clearance"], abs=limits.sample_travel)
    # From the same last waypoint to the same first one, on time.
    np.testing.assert_array_equal(moves[0].a, window.a)
    np.testing.assert_allclose(moves[-1].b, window.b, atol=1e-12)
    assert moves[-1].t1 == pytest.approx(window.t1, abs=1e-9) and max(m.speedup for m in moves) <= 1 + 1e-9


def detoured(plan, motions):
    """The plan with AIR 1, where it first waits folded between two tool-paths, driving to 0.3 m beside AIR
    0's base and back."""
    moves = list(plan.motion.moves[1])
    j = next(j for j, (m, n) in enumerate(zip(moves, moves[1:])) if n.t0 - m.t1 > 2.0 and m.b[3:] == n.a[3:])
    start, end = moves[j].t1, moves[j + 1].t0
    middle = 0.5 * (start + end)
    there = np.array(moves[j].b, float)
    there[:2] = motions[0].evaluate(np.array([middle]))[0][0, :2] + [0.0, 0.3]
    moves[j + 1 : j + 1] = [
        MoveData("drive", start, middle, moves[j].b, tuple(there)),
        MoveData("drive", middle, end, tuple(there), moves[j].b),
    ]
    return dataclasses.replace(
        plan, motion=dataclasses.replace(plan.motion, moves=(plan.motion.moves[0], tuple(moves)))
    )


def test_reroute_mends_the_transition_that_the_check_finds_in_another_air(patch_motion, ways):
    part, model, plan, motions = patch_motion
    broken = detoured(plan, motions)
    rows = validate_all(broken, part, "patch", model)["motion"]["violations"]
    assert any(r["constraint"] == "air_clearance" and r["other_air"] == 1 for r in rows)

    mended, tried = reroute(broken, part, rows, ways)
    # AIR 1's transition as planned, its wait folded at its base, is the first route tried: clear.
    assert [(e["air"], e["route"]) for e in tried] == [(1, (0, 0, "folded"))]
    assert tried[0]["was"] < 0 and tried[0]["clearance"] >= AVOID_CLEARANCE
    assert mended.moves == plan.motion.moves and mended.layings == plan.motion.layings
    report = validate_all(dataclasses.replace(broken, motion=mended), part, "patch", model)
    assert report["motion"]["violations"] == [] and report["feasible"]


def test_plan_solution_re_plans_the_transitions_the_check_finds_in_another_air(patch_plan, patch_motion, monkeypatch):
    from fpjax.planning import stage2
    from tests.instances import PATCH_SEQUENCES

    part, planner, airs, result, _ = patch_plan
    _, _, plan, motions = patch_motion
    broken = detoured(plan, motions).motion
    monkeypatch.setattr(planner, "plan", lambda *args, **kwargs: result)  # the session's steps, not again
    monkeypatch.setattr(stage2, "plan_motion", lambda *args, **kwargs: broken)
    got = stage2.plan_solution(planner, part, airs, PATCH_SEQUENCES, ("dome-patch", None, "patch.alloc.json#0"))
    assert [[(e["air"], e["route"]) for e in tried] for tried in got.rerouted] == [[(1, (0, 0, "folded"))]]
    assert got.plan.motion.moves == plan.motion.moves
    assert got.plan.report["feasible"] and got.plan.report["motion"]["violations"] == []


def test_two_transitions_re_planned_together_clear_each_other_as_measured(patch_motion, ways, monkeypatch):
    from fpjax.planning import reroute as module

    monkeypatch.setattr(module, "PAIR_ROUTES", 6)  # 6 x 6 pairs: enough to weigh them, in CI's time
    part, _, plan, motions = patch_motion
    robot, radii = plan.robot, plan.robot.spheres.radii
    broken = detoured(plan, motions)
    got_motions, spans, pieces = transitions_of(broken, part)
    detour = next(m for m in broken.motion.moves[1] if m.kind == "drive")  # AIR 1 drives only for the detour
    windows_of = {
        x: next(w for w, s in enumerate(spans[x]) if s.t1 is not None and s.t0 < detour.t1 and detour.t0 < s.t1)
        for x in (0, 1)
    }
    got = _together(ways, spans, pieces, got_motions, broken, *windows_of.items())
    assert [(x, w) for x, w, _, _ in got] == list(windows_of.items())
    (_, _, moves_0, entry), (_, _, moves_1, _) = got
    assert entry["was"] < 0 and entry["clearance"] >= AVOID_CLEARANCE and entry["together"] == 1
    assert entry["tried"] == 36
    # The reference: both AIRs' motions with the routes chosen, every sphere pair's distance (a plain
    # broadcast difference) every 5 ms over both windows.
    chosen = []
    for x, route in ((0, moves_0), (1, moves_1)):
        trial = [route if w == windows_of[x] else ps for w, ps in enumerate(pieces[x])]
        layings = [p for p in got_motions[x].pieces if p.kind == "laying"]
        chosen.append(AirMotion(sorted(layings + [p for ps in trial for p in ps], key=lambda p: (p.t0, p.t1))))
    lo = min(spans[x][w].t0 for x, w in windows_of.items())
    hi = max(spans[x][w].t1 for x, w in windows_of.items())
    t = np.linspace(lo, hi, int((hi - lo) / 0.005) + 1)
    c = [
        centers_of(robot, link_transforms(robot.chain, q[:, 3:], q[:, :3], np.full(len(t), z)))
        for q, z in ((m.evaluate(t)[0], z) for m, z in zip(chosen, plan.base_z))
    ]
    least = float((np.linalg.norm(c[0][:, :, None] - c[1][:, None], axis=-1) - radii[:, None] - radii).min())
    assert least >= AVOID_CLEARANCE - plan.motion.limits.sample_travel
    assert least == pytest.approx(entry["clearance"], abs=plan.motion.limits.sample_travel)


def test_plan_command_checks_candidates_numerically_when_asked(dome_part, tmp_path, monkeypatch):
    from fpjax.cli import main
    from fpjax.instance_file import save_instance
    from fpjax.planning import planner as planner_module
    from tests.instances import patch_instance
    from tests.test_planner import write_patch_allocation

    save_instance(patch_instance(dome_part), tmp_path / "patch.json")
    alloc = write_patch_allocation(tmp_path, [{"base": {"mobile": True}}, {"base": {"mobile": True}}])
    seen = []

    class Stop(Exception):
        pass

    def planner(instance, mesh, robot, config):  # what `fpjax plan` builds, and no more
        seen.append((robot.name, config.check.numerical))
        raise Stop

    monkeypatch.setattr(planner_module, "Planner", planner)
    ur = str(Path(__file__).parent / "robots" / "ur-like.urdf")
    for extra in ([], ["--numerical-check"]):
        with pytest.raises(Stop):
            main(["plan", alloc, "--robot", ur, *extra, "-o", str(tmp_path / "p.json")])
    assert [numerical for _, numerical in seen] == [False, True]
