"""The batched whole-tool-path check of candidate bases (planning/candidates.py) against independent
references: the validator (numpy forward kinematics, the part's triangles) for every chain it calls
complete, a brute-force enumeration of chains for its dynamic programme, and cases that break one thing:
another AIR standing on a waypoint, a base out of reach, a base on the fixture."""

import itertools

import jax.numpy as jnp
import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.planning.base import base_guess, complete_chains, ring_guesses
from fpjax.planning.candidates import best_chain
from fpjax.planning.steps import FAR
from tests.instances import validate_chain

pytestmark = pytest.mark.xdist_group("patch_plan")  # the patch's planner is built on that worker

TOOLPATH = 2  # of the patch: L1-P08, five waypoints on the dome's side


# The checks run with the shapes the patch's plan (two AIRs) compiled, so that they read its kernels:
# the other AIR's spheres parked FAR off, as the planner parks an absent AIR, and at least 8 candidates.
def others_far(planner) -> np.ndarray:
    """[S, 3]: one other AIR's sphere centres, FAR away."""
    return np.full((len(planner.robot.spheres.radii), 3), FAR)


def check(planner, bases, params):
    """The checker's result for `bases` [C, 3] (C >= 1), called with at least 8 rows (copies of the
    first added, their rows dropped)."""
    bases = np.asarray(bases, np.float64).reshape(-1, 3)
    c = len(bases)
    w, nm, d = planner.path_arrays(TOOLPATH)
    got = planner.checker(
        np.concatenate([bases, np.repeat(bases[:1], max(0, 8 - c), axis=0)]), np.zeros(6), w, nm, d, params
    )
    return type(got)(*(a[:c] for a in got))


@pytest.fixture(scope="module")
def ring(patch_plan):
    """The ring of bases around the tool-path checked in one call: (part, planner, bases, params, check)."""
    part, planner, _, _, _ = patch_plan
    w, nm, d = planner.path_arrays(TOOLPATH)
    placer_center = planner.problem.scene.part_points[:, :2].mean(axis=0)
    bases = np.array([base_guess(placer_center, w.mean(axis=0)), *ring_guesses(placer_center, w.mean(axis=0))])
    base_z = float(planner.robot.base_size[2])
    params = planner.solver.params(w[0], nm[0], d[0], np.zeros(6), bases[0], base_z, others_far(planner))
    return part, planner, bases, params, check(planner, bases, params)


def test_every_chain_called_complete_validates_and_costs_its_largest_step(ring):
    part, planner, bases, _, got = ring
    m = len(planner.path_arrays(TOOLPATH)[0])
    assert got.x.shape == (len(bases), m, 10) and got.violation.shape == (len(bases), m)
    done = complete_chains(got)
    assert done.sum() >= 8  # from most of the ring the arm lays the whole tool-path
    for i in np.flatnonzero(done):
        joints = got.x[i, :, 3:9]
        report = validate_chain(part, planner, bases[i], joints, TOOLPATH)
        assert report.feasible, report.violations[:3]
        assert report.worst["position_error"] <= 1e-9
        largest = np.max(np.abs(np.diff(joints, axis=0))) / planner.problem.limits.joint_cap
        assert got.cost[i] == pytest.approx(largest, abs=1e-12)
        np.testing.assert_allclose(got.x[i, 1:, -1], np.max(np.abs(np.diff(joints, axis=0)), axis=1), atol=1e-12)
        assert got.transition[i] == pytest.approx(np.max(np.abs(joints[0])), abs=1e-12)  # from q_prev = 0


def test_a_batch_gives_what_each_candidate_gives_alone(ring):
    _, planner, bases, params, got = ring
    for i in (0, 5, 11):
        alone = check(planner, bases[i], params)  # beside copies of itself only
        assert alone.lead[0] == got.lead[i]
        np.testing.assert_allclose(alone.x[0], got.x[i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(alone.violation[0], got.violation[i], rtol=0, atol=1e-12)


def test_a_large_batch_is_checked_in_calls_of_a_chunk_each(ring):
    # On a CPU at most 8 candidates a call (a call of 64 cost 12 of 8): a checker of chunks of 4 checks
    # the ring's 16 in four calls, each padded to the bucket of 8, and gives what the default's two give.
    import copy

    from fpjax.planning.candidates import CPU_CHUNK

    _, planner, bases, params, got = ring
    assert planner.checker.chunk == CPU_CHUNK == 8 and len(bases) == 16
    checker, calls = copy.copy(planner.checker), []
    kernel = checker._kernel
    checker._kernel = lambda b, *args: calls.append(len(b)) or kernel(b, *args)
    checker.chunk = 4
    w, nm, d = planner.path_arrays(TOOLPATH)
    split = checker(bases, np.zeros(6), w, nm, d, params)
    assert calls == [8, 8, 8, 8]
    for a, b in zip(split, got):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)


def test_an_air_standing_on_a_waypoint_stops_every_chain_there(ring):
    _, planner, bases, params, got = ring
    w, nm, d = planner.path_arrays(TOOLPATH)
    done = np.flatnonzero(complete_chains(got))
    # A 1 cm sphere of another AIR where the roller's centre must be on waypoint 3 (4 cm above it along n);
    # waypoint 2 is 8 cm away, farther than the roller's 5 cm spheres, the sphere and the margin. The
    # other AIR's other spheres stay FAR off.
    lift = planner.problem.roller_lift
    centres, radii = others_far(planner), np.asarray(params.others_radii).copy()
    centres[0], radii[0] = w[3] + lift * nm[3], 0.01
    blocked = params._replace(others=jnp.asarray(centres), others_radii=jnp.asarray(radii))
    stopped = check(planner, bases[done], blocked)
    np.testing.assert_array_equal(stopped.lead, np.full(len(done), 3))
    assert np.all(np.isinf(stopped.cost)) and not complete_chains(stopped).any()


def test_bases_out_of_reach_or_on_the_fixture_lay_nothing(ring):
    _, planner, bases, params, _ = ring
    w, nm, d = planner.path_arrays(TOOLPATH)
    out = np.asarray(w[0][:2]) / np.linalg.norm(w[0][:2])
    far = np.array([*(w[0][:2] + 3.0 * out), np.arctan2(-out[1], -out[0])])  # 3 m beyond the first waypoint
    centre = np.array([0.0, 0.0, 0.0])  # under the dome: the base box inside the part's footprint
    got = check(planner, np.array([far, centre]), params)
    np.testing.assert_array_equal(got.lead, [0, 0])
    assert np.all(np.isinf(got.cost))


def brute_force(qs, valid, real, q_prev, cap, max_step):
    """(lead, best cost + 1e-3 transition) over every chain, by enumeration."""
    M, N = valid.shape
    count = int(real.sum())
    lead, best = 0, np.inf
    for chain in itertools.product(range(N), repeat=M):
        steps = [np.max(np.abs(qs[m + 1, chain[m + 1]] - qs[m, chain[m]])) / cap for m in range(count - 1)]
        laid = 0
        for m in range(count):
            if not valid[m, chain[m]] or (m > 0 and steps[m - 1] > max_step):
                break
            laid = m + 1
        lead = max(lead, laid)
        if laid == count:
            cost = max(steps, default=0.0)
            best = min(best, cost + 1e-3 * np.max(np.abs(qs[0, chain[0]] - q_prev)) / cap)
    return lead, best


def test_the_dynamic_programme_finds_the_chains_enumeration_finds():
    rng = np.random.default_rng(0)
    for case in range(40):
        M, N = 4, 3
        count = 4 if case % 2 else 3  # every other case pads its last waypoint
        qs = rng.uniform(-1.0, 1.0, (M, N, 6))
        valid = rng.uniform(size=(M, N)) < 0.7
        real = np.arange(M) < count
        valid |= ~real[:, None]
        q_prev = rng.uniform(-1.0, 1.0, 6)
        lead, cost, transition, chain = (np.asarray(a) for a in best_chain(qs, valid, real, q_prev, 1.0, 1.2))
        want_lead, want_best = brute_force(qs, valid, real, q_prev, 1.0, 1.2)
        assert int(lead) == want_lead, case
        if np.isinf(want_best):
            assert np.isinf(cost), case
            continue
        assert float(cost) + 1e-3 * float(transition) == pytest.approx(want_best, abs=1e-12), case
        chosen = [np.max(np.abs(qs[m + 1, chain[m + 1]] - qs[m, chain[m]])) for m in range(count - 1)]
        assert max(chosen) == pytest.approx(float(cost), abs=1e-12) and all(valid[m, chain[m]] for m in range(M))


def test_the_base_search_scored_by_the_batched_check_finds_a_base_that_lays_the_tool_path(ring):
    import jax

    from fpjax.planning.base import BasePlacer

    _, planner, _, params, _ = ring
    w, nm, d = planner.path_arrays(TOOLPATH)
    placer = BasePlacer(planner.solver, 0, planner.checker)
    out = np.asarray(w[0][:2]) / np.linalg.norm(w[0][:2])
    start = np.array([*(w[0][:2] + 2.5 * out), np.arctan2(-out[1], -out[0])])  # 2.5 m out: lays nothing
    ws = planner.scene.workspace
    lower, upper = jnp.asarray([ws[0, 0], ws[1, 0], -np.pi]), jnp.asarray([ws[0, 1], ws[1, 1], np.pi])
    args = planner.checker.arguments(np.zeros(6), w, nm, d, params)
    before = check(planner, start, params)
    assert before.lead[0] == 0
    population = np.asarray(
        placer.search_bases(jax.random.key(0), jnp.asarray(start), jnp.asarray(start), lower, upper, args)
    )
    assert population.shape == (64, 3)
    assert np.all((population >= np.asarray(lower)) & (population <= np.asarray(upper)))
    got = check(planner, population, params)
    assert complete_chains(got)[0]  # the search's best lays the whole tool-path


def test_the_far_ring_stands_farther_out_and_faces_the_tool_path():
    # The ring tried when the near candidates lay nothing (base.py's b): straight out from the part's
    # centre through the point and 30 deg either side, at 1.3 and 1.5 times the 0.9 m stand-off, each
    # base facing the point (hand-worked: the point at (0, 0.5), the centre at the origin).
    from fpjax.planning.config import PlacementConfig

    config = PlacementConfig()
    point = np.array([0.0, 0.5, 0.1])
    far = np.array(ring_guesses(np.zeros(2), point, config, config.far_scales, config.far_bearings_deg))
    assert far.shape == (6, 3)
    np.testing.assert_allclose(far[0], [0.0, 0.5 + 1.3 * 0.9, np.pi / 2 + np.pi], atol=1e-12)
    np.testing.assert_allclose(far[1], [0.0, 0.5 + 1.5 * 0.9, np.pi / 2 + np.pi], atol=1e-12)
    a = np.radians(120.0)  # 30 deg to the left of straight out (+y)
    np.testing.assert_allclose(far[2, :2], [1.3 * 0.9 * np.cos(a), 0.5 + 1.3 * 0.9 * np.sin(a)], atol=1e-12)
    distance = np.linalg.norm(far[:, :2] - point[:2], axis=1)
    np.testing.assert_allclose(distance, 0.9 * np.array([1.3, 1.5] * 3), atol=1e-12)
    facing = np.stack([np.cos(far[:, 2]), np.sin(far[:, 2])], axis=1)
    np.testing.assert_allclose(np.sum(facing * (point[:2] - far[:, :2]), axis=1), distance, atol=1e-12)


def test_nearest_bases_are_checked_first_and_the_rest_only_when_none_lays_the_tool_path():
    # A stand-in for the batched check: a base lays the tool-path (3 waypoints) when it is listed in
    # `complete`, with that joint change as its cost. Bases 0.1 m away in six directions (motion 0.1),
    # the same turned 0.3 rad (motion 0.3), and four 0.5 m away (motion 0.5).
    from fpjax.planning.base import _least_motion, _nearest_first
    from fpjax.planning.candidates import PathCheck

    angles = np.radians(np.arange(0, 360, 60))
    ring = [np.array([0.1 * np.cos(a), 0.1 * np.sin(a), y]) for y in (0.0, 0.3) for a in angles]
    bases = np.array(ring + [[0.5 * np.cos(a), 0.5 * np.sin(a), 0.0] for a in angles[:4]])
    calls = []

    def fake_check(complete):
        def check(rows):
            calls.append(len(rows))
            done = np.array([complete.get(i, np.inf) for i in map(index_of, rows)])
            x = np.zeros((len(rows), 3, 10))
            x[:, :, :3] = rows[:, None]
            lead = np.where(np.isfinite(done), 3, 1)
            return PathCheck(lead, done, np.zeros(len(rows)), x, np.zeros((len(rows), 3)))

        return check

    def index_of(row):
        return int(np.flatnonzero(np.all(bases == row, axis=1))[0])

    def picked(got):
        i = _least_motion(got, np.zeros(3))
        return None if i is None else index_of(got.x[i, 0, :3])

    # One of the six nearest lays it (and a farther one at a smaller joint change): one call of six.
    complete = {4: 0.3, 13: 0.1}
    got, n = _nearest_first(fake_check(complete), bases, np.zeros(3), first=8)
    assert calls == [6] and n == 6 and picked(got) == 4
    assert picked(fake_check(complete)(bases)) == 4  # what checking all 16 at once picks
    # None of the six does: the six turned ones next (the four farther do not fit beside them in eight),
    # merged in the bases' order; the four farthest are not checked.
    calls.clear()
    complete = {7: 0.2, 14: 0.1}
    got, n = _nearest_first(fake_check(complete), bases, np.zeros(3), first=8)
    assert calls == [6, 6] and n == 12 and picked(got) == 7
    np.testing.assert_array_equal(got.x[:, 0, :3], bases[:12])
    # None lays it: every one checked, merged in the bases' order, as checking all 16 at once gives them.
    calls.clear()
    got, n = _nearest_first(fake_check({15: 0.4}), bases, np.zeros(3), first=8)
    assert calls == [6, 6, 4] and n == 16 and picked(got) == 15
    np.testing.assert_array_equal(got.x[:, 0, :3], bases)
    np.testing.assert_array_equal(got.cost, fake_check({15: 0.4})(bases).cost)
    # A tie is never split: room for four takes the six of least motion; room for all of them, one call.
    calls.clear()
    _nearest_first(fake_check({}), bases, np.zeros(3), first=4)
    _nearest_first(fake_check({}), bases, np.zeros(3), first=16)
    assert calls == [6, 6, 4, 16]


def test_a_plan_that_fails_the_accept_test_gives_way_to_one_that_passes(ring):
    # BasePlacer.place with an accept test (the planner's: joints that can lay it, a clear way onto and off
    # it): the plan it would take fails it, so another base is taken, one that passes; when none passes, the
    # first plan found is taken as without the test, marked "unaccepted".
    from fpjax.planning.base import BasePlacer

    _, planner, bases, _, _ = ring
    w, nm, d = planner.path_arrays(TOOLPATH)
    base_z, others = float(planner.robot.base_size[2]), others_far(planner)
    placer = BasePlacer(planner.solver, 0, planner.checker)
    start, q = bases[0], np.zeros(6)
    first = placer.place(start, q, base_z, True, others, w, nm, d)
    assert first.found and first.how != "unaccepted"
    tested = []

    def elsewhere(xs):
        tested.append(xs[0, :3].copy())
        return float(np.linalg.norm(xs[0, :2] - first.x[:2])) > 0.05

    other = placer.place(start, q, base_z, True, others, w, nm, d, elsewhere)
    assert other.found and other.how not in ("unaccepted", None)
    assert np.linalg.norm(other.x[:2] - first.x[:2]) > 0.05 and elsewhere(np.asarray(other.path.x))
    np.testing.assert_allclose(tested[0], first.x[:3], atol=1e-12)  # the plan taken without the test, tried first
    # A fixed base where the first plan stands (its only candidate: that base, then the serial search there).
    fixed = placer.place(first.x[:3], q, base_z, False, others, w, nm, d)
    none = placer.place(first.x[:3], q, base_z, False, others, w, nm, d, lambda xs: False)
    assert fixed.how == "previous" and none.how == "unaccepted" and none.found
    np.testing.assert_array_equal(none.x, fixed.x)
    np.testing.assert_array_equal(np.asarray(none.path.x), np.asarray(fixed.path.x))


def test_a_tool_paths_plan_is_layable_only_in_small_steps_on_one_side_of_the_wrist():
    # planner.layable, the accept test's own part: hand-made chains of the built-in arm (wrist side sin q5).
    from fpjax.kinematics.robots import load_robot
    from fpjax.planning.planner import layable

    chain = load_robot("fpjax-6dof").chain
    xs = np.zeros((3, 10))
    xs[:, 0] = 1.0
    xs[:, 3:9] = [0.1, -0.5, 1.0, 0.2, 0.3, 0.0]
    assert layable(xs, chain, 0.3, 0.6)
    bent = xs.copy()
    bent[:, 7] = [0.3, 0.1, 0.05]  # q5 nearer the singularity, not through it
    assert layable(bent, chain, 0.3, 0.6)
    bent[2, 7] = -0.05  # through it
    assert not layable(bent, chain, 0.3, 0.6)
    bent[:, 7] = 0.0  # on it
    assert not layable(bent, chain, 0.3, 0.6)
    jump = xs.copy()
    jump[2, 3] += 0.61  # joint 1 turns more than the cap between two waypoints
    assert not layable(jump, chain, 0.3, 0.6) and layable(jump, chain, 0.3, 0.62)


def test_the_pose_violation_is_the_largest_row_the_other_airs_by_their_least_clearance(ring):
    # The batched check takes the other AIRs' rows by their least clearance, one sphere at a time; the
    # reference: violation_of every row of the step problem, concatenated. The poses: the ring's chains on
    # the tool-path's first waypoint (feasible alone), the other AIR's spheres these poses' own shifted by
    # 0.05 to 0.3 m (into the arm: its rows the largest) or by 2 m (clear of it).
    import jax

    from fpjax.kinematics.spheres import world_centers
    from fpjax.planning.candidates import pose_violation
    from fpjax.planning.solver import violation_of

    _, planner, _, params, got = ring
    problem = planner.problem
    x = np.asarray(got.x[complete_chains(got), 0])  # [C, 10]
    rng = np.random.default_rng(5)
    direction = rng.normal(size=(len(x), 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    shift = np.where(np.arange(len(x)) % 2 == 0, rng.uniform(0.05, 0.3, len(x)), 2.0)[:, None] * direction

    def both(xi, si):
        T = problem.transforms(xi, params.base_z)
        p = params._replace(others=world_centers(planner.robot.spheres, T) + si)
        rows = problem.pose_rows(T, p)
        reference = violation_of(jnp.concatenate([r for r in rows if r is not None]), problem.equality_at(T, p))
        return pose_violation(problem, T, p), reference, jnp.max(rows[2])

    got_v, want, air = (np.asarray(a) for a in jax.jit(jax.vmap(both))(jnp.asarray(x), jnp.asarray(shift)))
    # Equal but for the last bit: XLA may fuse the sums of squares differently in the two programs.
    np.testing.assert_allclose(got_v, want, rtol=1e-14, atol=1e-15)
    into = np.arange(len(x)) % 2 == 0
    assert np.all(air[into] == want[into]) and np.all(want[into] > 0.01)  # the other AIR's rows decide
    assert np.all(want[~into] <= 1e-6)  # clear of it, feasible as the chain is
