"""Stage 2 end to end on a small patch of the dome: planned, validated independently, and the reports of
a plan that breaks a constraint and of a tool-path out of reach."""

import dataclasses
import json

import jax.numpy as jnp
import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.cli import main
from fpjax.config import identical_airs
from fpjax.instance_file import save_instance
from fpjax.kinematics.robots import load_robot
from fpjax.planning import problem as problem_module
from fpjax.planning.planner import Planner, SoFar, plan_data, visit_steps
from fpjax.planning.problem import N_BASE, N_JOINTS, problem_key
from fpjax.planning.validate import validate_plan
from tests.instances import PATCH_SEQUENCES, patch_instance, save_patch

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan


@pytest.fixture(scope="module")
def planned(patch_plan):
    part, planner, airs, result, _ = patch_plan
    return part, planner, airs, result


def plan_pose(result, t, a):
    """[10]: AIR a's pose at step t of a PlanResult."""
    return np.concatenate([result.bases[t, a], result.joints[t, a], [0.0]])


def least_gap(planner, xa, za, xb, zb) -> float:
    """m: the least clearance between the spheres of pose xa (base top za) and pose xb (zb)."""
    radii = planner.robot.spheres.radii
    ca, cb = (np.asarray(planner.solver.centers(jnp.asarray(x), zz)) for x, zz in ((xa, za), (xb, zb)))
    return (np.linalg.norm(ca[:, None] - cb[None], axis=-1) - radii[:, None] - radii[None, :]).min()


def test_patch_is_planned_completely_and_validates(planned):
    part, planner, airs, result = planned
    assert result.failures == []
    n_waypoints = sum(int(part.instance.waypoint_mask[k].sum()) for k in range(part.instance.n_paths))
    assert sum(v is not None for row in result.waypoint_of for v in row) == n_waypoints
    report = validate_plan(plan_data(result, planner, airs, "dome-patch", None, "test#0"), part)
    assert report["feasible"], report["violations"][:5]
    assert report["worst"]["position_error"] <= 1e-4
    assert report["worst"]["air_clearance"] > 0 and report["worst"]["part_clearance"] > 0
    assert 0.0 <= report["worst"]["deformation_min"] and report["worst"]["deformation_max"] <= 0.02
    # The previous base is tried first: L1-P02 (beside L1-P01) is laid from the same base, L1-P08 is not.
    base_at = {row[0]: result.bases[t, 0] for t, row in enumerate(result.waypoint_of) if row[0] is not None}
    np.testing.assert_array_equal(base_at[(1, 0)], base_at[(0, 0)])
    assert np.linalg.norm(base_at[(2, 0)][:2] - base_at[(1, 0)][:2]) > 0.3


def test_same_seed_same_plan(planned):
    part, planner, airs, result = planned
    again = planner.plan(airs, PATCH_SEQUENCES)
    np.testing.assert_array_equal(again.joints, result.joints)
    np.testing.assert_array_equal(again.bases, result.bases)


def test_padded_path_solve_equals_the_unpadded_one(ur_patch_plan):
    # solve_path pads a tool-path to the instance's most waypoints (one compilation for all); the waypoints
    # it returns are the ones the step kernel gives solved one after another, each from the last (the
    # scan's definition, without compiling an unpadded scan). On the UR-like arm's plan of the patch: an
    # arm the closed form does not fit, whose tool-paths are checked by solve_path (its kernels compiled).
    part, planner, _, result, _ = ur_patch_plan
    s = planner.solver
    k = next(k for k in range(part.instance.n_paths) if part.instance.waypoint_mask[k].sum() < s.reach_count)
    w, nm, d = planner.path_arrays(k)
    t = next(t for t, row in enumerate(result.waypoint_of) if row[0] == (k, 0) or row[1] == (k, 0))
    i = 0 if result.waypoint_of[t][0] == (k, 0) else 1
    x0 = jnp.asarray(plan_pose(result, t, i))
    lower, upper = planner.problem.bounds(result.bases[t, i], base_free=False)
    # The other AIR's spheres at that step, as the planner passes them (the shapes its kernels compiled for).
    other = jnp.asarray(plan_pose(result, t, 1 - i))
    others = np.asarray(s.centers(other, result.base_z[1 - i]))
    params = s.params(w[0], nm[0], d[0], result.joints[t, i], result.bases[t, i], result.base_z[i], others)
    padded = s.solve_path(x0, lower, upper, params, w, nm, d)
    assert padded.x.shape == (len(w), 10)
    x, one_by_one = x0, []
    for m in range(len(w)):
        p = params._replace(waypoint=jnp.asarray(w[m]), normal=jnp.asarray(nm[m]), direction=jnp.asarray(d[m]))
        x = s.solve_step(x, lower, upper, p._replace(q_prev=x[N_BASE : N_BASE + N_JOINTS])).x
        one_by_one.append(np.asarray(x))
    np.testing.assert_allclose(np.asarray(padded.x), np.array(one_by_one), atol=1e-7)
    assert float(np.max(padded.violation)) <= 1e-6
    # It stops at the first waypoint it cannot solve: from a base 3 m farther out the first one fails,
    # the later ones are not tried (violation inf) and hold that failed solution.
    far = result.bases[t, i] + np.array([3.0, 0.0, 0.0])
    far_lower, far_upper = planner.problem.bounds(far, base_free=False)
    failed = s.solve_path(x0.at[0].add(3.0), far_lower, far_upper, params, w, nm, d)
    assert 1e-6 < float(failed.violation[0]) < np.inf
    assert np.all(np.isinf(np.asarray(failed.violation[1:])))
    np.testing.assert_array_equal(np.asarray(failed.x[1:]), np.broadcast_to(failed.x[0], failed.x[1:].shape))


def test_a_second_planner_of_the_same_robot_traces_no_kernel_and_plans_the_same(planned):
    # A study warms a Planner up and then plans with another of the same part and robot; a sweep plans one
    # part several times: the kernels are traced once a process (problem.jit_with_fields), and the plan
    # from the second planner is the first one's, bit for bit.
    import jax

    part, planner, airs, result = planned
    traced = []

    def listener(event, duration, fun_name=None, **_):
        if event == "/jax/core/compile/jaxpr_trace_duration":
            traced.append(fun_name)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        second = Planner(part.instance, part.mesh, load_robot())
        again = second.plan(airs, PATCH_SEQUENCES, max_steps=8)
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    # Nor is the distance field built again (the same points and settings: the same field).
    assert Planner(part.instance, part.mesh, load_robot()).scene.part_field is second.scene.part_field
    kernels = {"_solve_waypoints", "check_paths", "_check_search", "_search", "_violation"}
    assert kernels <= {k.__name__ for k in problem_module._kernels.values()}  # they are the shared ones
    assert not kernels & set(traced), sorted(set(traced) & kernels)
    np.testing.assert_array_equal(again.joints, result.joints[:8])
    np.testing.assert_array_equal(again.bases, result.bases[:8])
    # Another robot (the roller 1 cm larger) gets kernels of its own.
    robot = load_robot()
    other = Planner(part.instance, part.mesh, dataclasses.replace(robot, roller_radius=robot.roller_radius + 0.01))
    assert problem_key(other.problem) != problem_key(planner.problem)


def test_one_frozen_config_sets_every_part_of_stage_2(planned):
    # PlannerConfig reaches the step problem's limits, the solver's budgets, the batched check's sampling
    # and the base placement's settings; it is frozen, and its defaults are what `plan` used before.
    from fpjax.planning.base import BasePlacer, base_guess, local_bases
    from fpjax.planning.candidates import PathCheckConfig
    from fpjax.planning.config import PlacementConfig, PlannerConfig
    from fpjax.planning.problem import Limits
    from fpjax.planning.solver import SolverConfig

    part, planner, _, _ = planned
    assert planner.config == PlannerConfig()
    config = PlannerConfig(
        limits=Limits(pitch_deg=40.0),
        solver=SolverConfig(outer_iterations=7),
        check=PathCheckConfig(pitches=5),
        placement=PlacementConfig(stand_off=1.2, local_steps=(0.3,), local_bearings_deg=(0.0, 90.0)),
    )
    other = Planner(part.instance, part.mesh, load_robot(), config)
    assert other.problem.limits.pitch_deg == 40.0 and other.solver.config.outer_iterations == 7
    assert other.checker.config.pitches == 5
    assert BasePlacer(other.solver, 0, other.checker, config.placement).config.stand_off == 1.2
    w = part.instance.waypoints[0, 0]
    centre = np.zeros(2)
    assert np.linalg.norm(base_guess(centre, w, config.placement)[:2] - w[:2]) == pytest.approx(1.2)
    assert np.linalg.norm(base_guess(centre, w)[:2] - w[:2]) == pytest.approx(0.9)  # the default stand-off
    assert len(local_bases(np.zeros(3), w, config.placement)) == 4  # 1 step x 2 bearings x (kept, turned)
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.placement.stand_off = 1.0


def test_warm_up_compiles_every_kernel_a_plan_uses(dome_part, monkeypatch):
    # Experiments warm a Planner up in a thread while Stage 1 runs; the plan must then compile nothing
    # big (its kernels compile in seconds; what is left are tiny programs such as a key split). A program
    # read from the session's persistent cache counts with the time its compiling took (it would have
    # been compiled without the cache). The kernels earlier tests traced in this process are set aside,
    # so that the warm-up has to build every one.
    from collections import OrderedDict

    import jax

    monkeypatch.setattr(problem_module, "_kernels", OrderedDict())
    inst = patch_instance(dome_part)
    planner = Planner(inst, dome_part[1], load_robot())
    planner.warm_up(2)
    durations, saved = [], []

    def listener(event, duration, **_):
        if event.endswith("backend_compile_duration"):
            durations.append(duration)
        elif event == "/jax/compilation_cache/compile_time_saved_sec":
            saved.append(duration)
        elif event == "/jax/compilation_cache/cache_retrieval_time_sec":
            durations.append(saved.pop() + duration)

    jax.monitoring.register_event_duration_secs_listener(listener)
    try:
        result = planner.plan(identical_airs(2, transition_time=19.72), PATCH_SEQUENCES, max_steps=6)
    finally:
        jax.monitoring.unregister_event_duration_listener(listener)
    assert len(result.waypoint_of) == 6 and not result.failures
    assert max(durations, default=0.0) < 0.5


def test_fixed_bases_plan_the_patch_completely_and_never_move(patch_fixed_plan):
    part, plan = patch_fixed_plan
    report = validate_plan(plan, part)
    assert report["feasible"], report["violations"][:5]
    at = np.array([a.position[:2] for a in plan.airs])
    np.testing.assert_allclose(plan.bases[:, :, :2], np.broadcast_to(at, plan.bases[:, :, :2].shape))


def write_patch_allocation(folder, airs: list[dict]) -> str:
    """An allocation file of the patch (instance file patch.json in `folder`): one solution, the patch's
    sequences, the AIRs `airs` (airs-file entries). Returns its path."""
    alloc = {
        "format": "fpjax-allocation/1",
        "instance": "dome-patch",
        "instance_file": "patch.json",
        "airs": airs,
        "objectives": ["makespan"],
        "solutions": [{"objectives": {"makespan": 0.0}, "sequences": PATCH_SEQUENCES}],
        "chosen": 0,
    }
    (folder / "a.json").write_text(json.dumps(alloc))
    return str(folder / "a.json")


def test_the_command_plans_the_whole_patch_feasibly(patch_plan, tmp_path, capsys):
    # `fpjax plan` on the patch's allocation (its instance file naming the dome's mesh): exit 0, every
    # waypoint planned, every constraint holds; the file validates on its own to the same report.
    from fpjax.plan_file import plan_to_json

    part, _, airs, _, planned_data = patch_plan
    save_patch(tmp_path, part.instance, part.mesh)
    alloc = write_patch_allocation(tmp_path, plan_to_json(planned_data)["airs"])
    out = tmp_path / "plan.json"
    assert main(["plan", alloc, "--quiet", "-o", str(out)]) == 0
    assert "feasible: every constraint holds" in capsys.readouterr().out
    report = json.loads(out.read_text())["report"]
    assert report["feasible"] and report["unreached"] == [] and report["checked"]["complete"]
    assert report["checked"]["active_poses"] == report["checked"]["waypoints_due"] == 37
    assert report["checked"]["part_model"] == "mesh"
    assert main(["validate", str(out)]) == 0


def test_unreachable_tool_path_is_reported_written_and_exits_1(dome_part, tmp_path, capsys):
    inst = patch_instance(dome_part, lift=("L2-P13", 3.0))  # three metres above the part
    save_patch(tmp_path, inst, dome_part[1])  # the part: the dome
    # Transitions of 8 s, too short for their moves (conftest.TIGHT): a plan with unreached waypoints is not
    # planned again with waits (planning/stage2.py), its short transitions only reported.
    airs = [
        {"name": f"air{i + 1}", "speed": 0.1, "transition_time": 8.0, "idle_weight": 1.0, "base": {"mobile": True}}
        for i in range(2)
    ]
    alloc = write_patch_allocation(tmp_path, airs)
    out = tmp_path / "plan.json"
    assert main(["plan", alloc, "--quiet", "-o", str(out)]) == 1
    text = capsys.readouterr().out
    assert "rounds" not in text and "waits:" not in text and "a wait of" in text
    # Three metres up: out of reach of any base pose the mobile AIR may take, proven by its reach bound.
    assert "unreached: AIR 1 tool-path L2-P13 waypoint 0 (step 10): out of reach of every base pose (proven)" in text
    assert "NOT feasible" in text
    plan = json.loads(out.read_text())
    assert plan["format"] == "fpjax-plan/5" and plan["report"]["feasible"] is False and "waits" not in plan
    assert any(r["constraint"] == "transition_time" for r in plan["report"]["motion"]["violations"])
    assert {u["toolpath"] for u in plan["report"]["unreached"]} == {"L2-P13"}
    assert {(u["reason"], u["of"]) for u in plan["report"]["unreached"]} == {("out of reach", "every base")}
    names = {v["constraint"] for v in plan["report"]["violations"] if v.get("waypoint", "").startswith("L2-P13/")}
    assert "position_error" in names
    assert all(not v.get("waypoint", "").startswith("L1-") for v in plan["report"]["violations"])
    # the written plan validates the same way on its own
    assert main(["validate", str(out)]) == 1
    assert "position_error" in capsys.readouterr().out


def test_an_unreached_waypoint_says_why(planned):
    # A waypoint AIR 0 lays in the patch plan, with AIR 1's spheres on AIR 0's own planned pose there
    # (holding): blocked by AIR 1, at a first waypoint (a base placed anew) and at a later one (the base
    # pinned). AIR 1 3 m to the side is in nobody's way. The tool-path lifted 3 m: out of reach of
    # every base pose (mobile) and of its base (fixed), by the arm's reach bound.
    from fpjax.planning.base import BasePlacer

    _, planner, _, result = planned
    s, z = planner.solver, result.base_z[0]
    placer = BasePlacer(s, 0, planner.checker, planner.config.placement)

    def pose(t):
        return plan_pose(result, t, 0)

    def why(t, mobile=True, lift=0.0, aside=0.0):
        k, m = result.waypoint_of[t][0]
        w, nm, d = planner.path_arrays(k)
        mine, on_it = (np.asarray(s.centers(jnp.asarray(pose(u)), z)) for u in (t - 1, t))
        centers = np.stack([mine, on_it + np.array([aside, 0.0, 0.0])])
        lifted = w + np.array([0.0, 0.0, lift])
        return planner.why_unreached(placer, 0, m, pose(t - 1), z, mobile, centers, {0}, None, lifted, nm, d)

    later = next(t for t, row in enumerate(result.waypoint_of) if t and row[0] is not None and row[0][1] > 0)
    first = next(t for t, row in enumerate(result.waypoint_of) if t and row[0] is not None and row[0][1] == 0)
    blocked = {"reason": "blocked", "by": [{"air": 1, "laying": False}]}
    assert why(later) == blocked
    assert why(first) == blocked
    assert why(later, aside=3.0) == {"reason": "no solution found"}
    assert why(later, lift=3.0) == {"reason": "out of reach", "of": "every base"}
    assert why(later, lift=3.0, mobile=False) == {"reason": "out of reach", "of": "its base"}


def check_relaid(part, planner, result, room, mover, k, step, m, blocker):
    """What `_make_room` must give when AIR `mover` lays its tool-path k again, clear of the other AIR at
    pose `blocker` at `step` (where mover is at waypoint m): the tool-path from its first waypoint (from
    step 0 when it is mover's first, held before it), one new base, the pose at the step the chain's
    waypoint m and clear of the blocker by the margin, every rewritten pose clear of the other AIR where
    it stood at its step, and the validator (numpy kinematics, the part's mesh) passing the chain.
    Returns the chain's poses before the step [., 10]."""
    from fpjax.planning.problem import CLEARANCE_MARGIN
    from tests.instances import validate_chain

    other, z, rows = 1 - mover, result.base_z, result.waypoint_of
    laid = visit_steps(result.timeline, 2)[0][mover, k]
    assert room is not None
    kr, chain, start, poses, now = room
    before = any(rows[t][mover] is not None for t in range(laid[0]))
    assert kr == k and start == (laid[0] if before else 0) and poses.shape == (step - start, 10)
    assert chain.shape == (len(laid), 10) and np.array_equal(now, chain[m])
    assert np.ptp(chain[:, :3], axis=0).max() == 0.0 and not np.allclose(chain[0, :2], result.bases[laid[0], mover, :2])
    assert least_gap(planner, now, z[mover], blocker, z[other]) >= CLEARANCE_MARGIN - 1e-6
    for t, xm in zip(range(start, step), poses):
        assert least_gap(planner, xm, z[mover], plan_pose(result, t, other), z[other]) >= CLEARANCE_MARGIN - 1e-6, t
    report = validate_chain(part, planner, chain[0, :3], chain[:, 3:9], k)
    assert report.feasible, report.violations[:3]
    return poses


@pytest.mark.parametrize("laying", [False, True], ids=["holding its last pose", "between two waypoints"])
def test_an_air_in_the_way_lays_its_tool_path_again_clear_of_it(planned, laying):
    # In the patch plan, a step where AIR 0 lays and AIR 1 does not: it holds the last pose of a tool-path it
    # has laid, or (laying) the pose of a waypoint of one it is laying, two or more in and before its
    # last. AIR 0 asks for the spheres of AIR 1's pose at that tool-path's first waypoint (that pose taken
    # as AIR 0's): AIR 1's pose, on the same base, is in their way. Its tool-path is laid again, every
    # waypoint of it, from another base (`check_relaid`), and its pose held just before the step is the
    # chain's pose there.
    part, planner, _, result = planned
    z, rows = result.base_z, result.waypoint_of
    steps_of, latest = visit_steps(result.timeline, 2)

    def size(k):
        return len(planner.path_arrays(k)[0])

    def wanted(t):  # AIR 0 lays at t, AIR 1 holds a pose that suits the case
        k, m = latest[1][t - 1]
        if rows[t][0] is None or rows[t][1] is not None or k < 0:
            return False
        return 2 <= m < size(k) - 1 if laying else m == size(k) - 1

    step = next(t for t in range(1, len(rows)) if wanted(t))
    k, m1 = latest[1][step - 1]
    laid = steps_of[1, k]
    asked = plan_pose(result, laid[0], 1)
    assert least_gap(planner, plan_pose(result, step - 1, 1), z[1], asked, z[0]) < 0.0  # AIR 1's held pose
    x = np.stack([plan_pose(result, step - 1, a) for a in (0, 1)])
    k0, m0 = rows[step][0]  # AIR 0's waypoint at the step; the plans of both tool-paths, as they were laid
    plans = {
        0: (k0, np.stack([plan_pose(result, t, 0) for t in steps_of[0, k0]])),
        1: (k, np.stack([plan_pose(result, t, 1) for t in laid])),
    }
    sf = SoFar(step, x, result.bases, result.joints, {0}, set(), plans, steps_of, latest,
               result.timeline.sequences, z, (True, True))  # fmt: skip
    room = planner._make_room(1, 0, asked, None, k0, m0, sf)
    poses = check_relaid(part, planner, result, room, 1, k, step, m1, asked)
    assert np.array_equal(poses[-1], room[1][m1])


def test_an_air_that_cannot_be_passed_has_its_own_tool_path_laid_again(planned):
    # The other way round, as the plan does when the AIR in the way cannot step out of it: in the patch
    # plan, a step where AIR 0 lays a waypoint two or more into a tool-path and AIR 1 holds a pose. AIR 1
    # is put at AIR 0's pose at that tool-path's first waypoint (the same base: in the way of AIR 0's
    # pose at the step). AIR 0, not yet moved at the step, has its tool-path laid again from another base,
    # clear of AIR 1 (`check_relaid`).
    part, planner, _, result = planned
    z, rows = result.base_z, result.waypoint_of
    steps_of, latest = visit_steps(result.timeline, 2)
    step = next(
        t
        for t in range(1, len(rows))
        if rows[t][0] is not None and rows[t][0][1] >= 2 and rows[t][1] is None and latest[1][t][0] >= 0
    )
    k0, m0 = rows[step][0]
    laid = steps_of[0, k0]
    k1, m1 = latest[1][step]
    blocker = plan_pose(result, laid[0], 0)
    assert least_gap(planner, plan_pose(result, step, 0), z[0], blocker, z[1]) < 0.0  # AIR 0's pose is blocked
    x = np.stack([plan_pose(result, step - 1, a) for a in (0, 1)])
    plans = {0: (k0, np.stack([plan_pose(result, t, 0) for t in laid]))}
    sf = SoFar(step, x, result.bases, result.joints, {0}, set(), plans, steps_of, latest,
               result.timeline.sequences, z, (True, True))  # fmt: skip
    room = planner._make_room(0, 1, blocker, None, k1, m1, sf)
    check_relaid(part, planner, result, room, 0, k0, step, m0, blocker)


def test_plan_command_refuses_bad_input_with_one_line(dome_part, tmp_path, capsys):
    inst = patch_instance(dome_part)
    save_instance(inst, tmp_path / "patch.json")
    alloc = write_patch_allocation(tmp_path, [{"base": {"mobile": True}}, {"base": {"mobile": True}}])
    assert main(["plan", alloc, "--solution", "3", "-o", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == f"fpjax: {tmp_path / 'a.json'}: solutions: --solution 3: the front has 1"
    assert main(["plan", str(tmp_path / "missing.json"), "-o", str(tmp_path / "p.json")]) == 2
    assert "missing.json" in capsys.readouterr().err
    limits = tmp_path / "limits.yml"
    for text, message in [
        ("joint_acceleration: [3, 3, 4]\n", "joint_acceleration: expected 6 finite numbers"),
        ("joint_accel: 3\n", "joint_accel: unknown key"),
        ("base_speed: -1\n", "base_speed: must be a positive number: -1"),
        ("joint_jerk: [20, 20, 20, 20, 20, 0]\n", "joint_jerk: must be positive numbers"),
        ("[1, 2\n", "invalid YAML"),
    ]:
        limits.write_text(text)
        assert main(["plan", alloc, "--motion-limits", str(limits), "-o", str(tmp_path / "p.json")]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith(f"fpjax: {limits}: ") and message in err and "\n" not in err
    assert not (tmp_path / "p.json").exists()
