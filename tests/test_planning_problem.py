"""The per-step problem (problem.py) against independent references: the validator's numpy roller
geometry, a hand-worked roller pose, numpy sphere distances, and the timeline's arithmetic."""

import jax
import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.config import AIRSpec
from fpjax.instance import ToolPath, build_instance
from fpjax.kinematics.environment import DistanceField
from fpjax.kinematics.robots import load_robot
from fpjax.planning.problem import ANGLE_MARGIN, CLEARANCE_MARGIN, N_BASE, StepParams, StepProblem
from fpjax.planning.scene import Scene, footprint_halfplanes
from fpjax.planning.timeline import build_timeline
from fpjax.planning.validate import roller_values


@pytest.fixture(scope="module")
def problem():
    robot = load_robot()
    # A flat square of points 2 m away: far from every pose below, with a footprint to keep out of.
    pts = np.array([[x, y, 0.5] for x in np.linspace(2.0, 2.4, 5) for y in np.linspace(-0.2, 0.2, 5)])
    scene = Scene(
        pts,
        np.zeros((0, 3)),
        DistanceField.build(pts, spacing=0.05),
        None,
        footprint_halfplanes(pts),
        np.array([[-3, 3], [-3, 3]]),
    )
    return StepProblem(robot, scene)


def _params(problem, o, n, d, q_prev, base_prev, others=None):
    S = len(problem.robot.spheres.radii)
    others = np.full((S, 3), 1e3) if others is None else others
    return StepParams(
        np.asarray(o, float),
        np.asarray(n, float),
        np.asarray(d, float),
        np.asarray(q_prev, float),
        np.asarray(base_prev, float),
        np.asarray(0.3),
        np.asarray(others, float),
        np.tile(problem.robot.spheres.radii, len(others) // S),
        np.asarray(1.0),
        np.asarray(0.0),
        np.tile(np.array([[0.0, 0, 0], [0, 0, 1], [1, 0, 0]]), (4, 1, 1)),  # reach rows off (w_reach 0)
        np.asarray(0.0),
    )


@pytest.fixture(scope="module")
def rows(problem):
    """The problem's (equality, inequality) rows of x [10] at StepParams, jitted: one program for every
    pose of the tests below, instead of each operation dispatched on its own."""
    return jax.jit(lambda x, p: (problem.equality(x, p), problem.inequality(x, p)))


def test_equality_rows_match_the_validators_numpy_roller_geometry(problem, rows):
    rng = np.random.default_rng(0)
    robot = problem.robot
    roller = jax.jit(lambda x: problem.transforms(x, 0.3)[-1])
    for _ in range(20):
        x = np.concatenate([rng.uniform(-1, 1, 2), rng.uniform(-3, 3, 1), rng.uniform(robot.lower, robot.upper), [0.1]])
        T = np.asarray(roller(x))
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = np.cross(n, rng.normal(size=3))
        d /= np.linalg.norm(d)
        o = T[:3, 3] + rng.normal(scale=0.05, size=3)
        h, g = (np.asarray(a) for a in rows(x, _params(problem, o, n, d, x[3:9], x[:3])))
        ref = roller_values(T, o, n, d, robot.roller_radius)
        assert np.linalg.norm(h[:3]) == pytest.approx(ref["position_error"], abs=1e-12)
        assert np.arcsin(h[3]) == pytest.approx(ref["yaw_error"], abs=1e-12)
        assert np.arcsin(h[4]) == pytest.approx(ref["roll_error"], abs=1e-12)
        assert -g[14] == pytest.approx(ref["deformation"] - 1e-5, abs=1e-12)  # D_min + margin - D
        cos_bound = np.cos(np.radians(45) - ANGLE_MARGIN)
        assert g[16] == pytest.approx(cos_bound - np.cos(np.radians(ref["approach_deg"])), abs=1e-9)


def test_hand_worked_roller_pose_pitched_30_degrees():
    """Roller axis y, approach z_R tilted 30 deg from z_S = -n about y; centre placed so D = 5 mm."""
    r, D = 0.05, 0.005
    n = np.array([0.0, 0.0, 1.0])
    phi = np.radians(30)
    z_r = np.array([np.sin(phi), 0.0, -np.cos(phi)])  # -z turned about y by -30 deg: pitch +30 deg
    y_r = np.array([0.0, 1.0, 0.0])
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2] = np.cross(y_r, z_r), y_r, z_r
    o = np.zeros(3)
    T[:3, 3] = o + (r - D) * n
    v = roller_values(T, o, n, np.array([1.0, 0.0, 0.0]), r)
    assert v["deformation"] == pytest.approx(D, abs=1e-15)
    assert v["approach_deg"] == pytest.approx(30.0, abs=1e-12)
    assert v["yaw_error"] == pytest.approx(0.0, abs=1e-15) and v["roll_error"] == pytest.approx(0.0, abs=1e-15)
    # P^c = P^COM + r (sin phi x_R + cos phi z_R) is straight below the centre, at z = (r - D) - r:
    # moved D back towards the centre, P^ee is exactly o.
    assert v["position_error"] == pytest.approx(0.0, abs=1e-15)


def test_epigraph_rows_are_the_normalised_joint_changes(problem, rows):
    robot = problem.robot
    q_prev = np.zeros(6)
    q = np.array([0.1, -0.3, 0.2, 0.0, 0.05, -0.01])
    t = 0.25
    x = np.concatenate([[0.0, 0.0, 0.0], q, [t]])
    g = np.asarray(rows(x, _params(problem, [0, 0, 1], [0, 0, 1], [1, 0, 0], q_prev, [0, 0, 0]))[1])
    np.testing.assert_allclose(g[:6], q - t, atol=1e-15)  # theta_cap = 1
    np.testing.assert_allclose(g[6:12], -q - t, atol=1e-15)
    assert max(g[:12]) == pytest.approx(0.3 - t)  # Eq. 13: the largest change, 0.3 rad
    assert robot.chain.dof == 6


def test_clearance_rows_against_another_air_match_numpy(problem, rows):
    robot = problem.robot
    rng = np.random.default_rng(1)
    x = np.concatenate([[0.0, 0.0, 0.0], rng.uniform(robot.lower, robot.upper) * 0.5, [0.0]])
    other = np.concatenate([[0.45, 0.1, 2.0], rng.uniform(robot.lower, robot.upper) * 0.5, [0.0]])
    c_self, c_other = np.asarray(problem.centers(x, 0.3)), np.asarray(problem.centers(other, 0.3))
    g = np.asarray(rows(x, _params(problem, [0, 0, 1], [0, 0, 1], [1, 0, 0], x[3:9], x[:3], c_other))[1])
    names = problem.inequality_names(len(c_other), 4)
    rows = g[[i for i, nm in enumerate(names) if nm == "air_clearance"]]
    r = robot.spheres.radii
    ref = np.linalg.norm(c_self[:, None] - c_other[None], axis=2) - r[:, None] - r[None, :]
    np.testing.assert_allclose(rows, CLEARANCE_MARGIN - ref.ravel(), atol=1e-12)
    assert len(names) == len(g)


def test_base_bounds_pin_or_free_the_base(problem):
    lo, hi = problem.bounds([0.5, -0.5, 1.0], base_free=False)
    np.testing.assert_array_equal(lo[:N_BASE], hi[:N_BASE])
    lo, hi = problem.bounds([0.5, -0.5, 1.0], base_free=True)
    assert lo[0] == -3 and hi[1] == 3
    np.testing.assert_allclose(hi[N_BASE : N_BASE + 6], problem.robot.upper - 0.25)


def test_timeline_times_are_start_plus_arc_over_speed():
    a = ToolPath("A", np.array([[0.0, 0, 0], [0.3, 0, 0], [0.5, 0, 0]]), np.tile([0, 0, 1.0], (3, 1)), prerequisites=())
    b = ToolPath("B", np.array([[2.0, 0, 0], [2.0, 0.2, 0]]), np.tile([0, 0, 1.0], (2, 1)), prerequisites=())
    c = ToolPath("C", np.array([[0.0, 1, 0], [0.1, 1, 0]]), np.tile([0, 0, 1.0], (2, 1)), prerequisites=("A",))
    inst = build_instance("t", [[a, b], [c]])
    airs = (AIRSpec("a", speed=0.1, transition_time=2.0), AIRSpec("b", speed=0.1, transition_time=2.0))
    tl = build_timeline(inst, airs, [["A"], ["B", "C"]])
    # A at 2, 5, 7 (0.3 m then 0.2 m at 0.1 m/s); B at 2, 4; C waits for A (finish 7 > 4 + 2): 7, 8.
    np.testing.assert_allclose(tl.times, [2.0, 4.0, 5.0, 7.0, 8.0], atol=1e-9)
    assert [[(v.air, v.waypoint) for v in vs] for vs in tl.visits] == [
        [(0, 0), (1, 0)],
        [(1, 1)],
        [(0, 1)],
        [(0, 2), (1, 0)],
        [(1, 1)],
    ]
    assert [(v.first, v.last) for v in tl.visits[3]] == [(False, True), (True, False)]
    # A wait of 1.5 s before A: A at 3.5, 6.5, 8.5; C waits for it (finish 8.5): 8.5, 9.5; B stays.
    waited = build_timeline(inst, airs, [["A"], ["B", "C"]], {0: 1.5})
    np.testing.assert_allclose(waited.times, [2.0, 3.5, 4.0, 6.5, 8.5, 9.5], atol=1e-9)
    # 3 s before C, whose start was its release (7): 10, 11; a wait before B shifts B and so C's ready time
    # (B ends at 4 + 4 = 8, C ready at 10 > A's 7).
    np.testing.assert_allclose(build_timeline(inst, airs, [["A"], ["B", "C"]], {2: 3.0}).times[-2:], [10.0, 11.0])
    np.testing.assert_allclose(build_timeline(inst, airs, [["A"], ["B", "C"]], {1: 4.0}).times, [2, 5, 6, 7, 8, 10, 11])


def test_the_shifted_schedule_without_waits_is_stage_1s_bit_for_bit(dome_part):
    """timeline.shifted (numpy, with waits) against fpjax.allocation.schedule (jax) on random sequences of the
    dome with three AIRs: with no waits, the same start and finish times to the last bit."""
    import jax.numpy as jnp

    from fpjax.allocation.problem import build_problem
    from fpjax.allocation.sequences import chromosome_of
    from fpjax.config import identical_airs
    from fpjax.planning.timeline import shifted

    inst = dome_part[0]
    airs = identical_airs(3, transition_time=19.72)
    rng = np.random.default_rng(4)
    sequences = [[], [], []]
    for z in range(inst.n_layers):
        for k in rng.permutation(np.flatnonzero(inst.layer == z)):
            sequences[rng.integers(3)].append(inst.ids[k])
    tl = build_timeline(inst, airs, sequences)
    perm = np.asarray(chromosome_of(inst, sequences).perm)
    start, finish = shifted(build_problem(inst, airs, dtype=jnp.float64), perm, tl.air_of, {})
    assert np.array_equal(start, tl.start) and np.array_equal(finish, tl.finish)


def test_reaching_guess_puts_the_roller_on_the_waypoint_when_the_normal_is_in_the_arm_plane(problem):
    """The planar inverse kinematics of base.arm_guesses is exact for a normal in the arm's vertical plane."""
    from fpjax.planning.base import arm_guesses

    for base, o, n in [
        ([0.2, -0.1, 0.4], [1.0, 0.3, 0.5], [0.0, 0.0, 1.0]),
        ([0.0, 0.0, 0.4], [0.7, 0.7, 0.6], [-0.6 / np.sqrt(2), -0.6 / np.sqrt(2), 0.8]),  # tilted to the base
    ]:
        base = np.array(base)
        o, n = np.array(o), np.array(n)
        guesses = arm_guesses(problem, base, 0.3, o, n, np.zeros(6))
        # previous, 8 straight along -n, 8 leant (none for a vertical normal), the fixed reaching pose
        assert len(guesses) == (10 if n[2] == 1.0 else 18)
        robot = problem.robot
        inside = [q for q in guesses[1:9] if np.all((q > robot.lower) & (q < robot.upper))]
        assert len(inside) >= 3  # elbow forward and back, four roller-axis turns each; some clipped to limits
        for q in inside:
            T = np.asarray(problem.transforms(np.concatenate([base, q, [0.0]]), 0.3))[-1]
            np.testing.assert_allclose(T[:3, 3], o + (0.05 - 0.01) * n, atol=1e-9)
            np.testing.assert_allclose(T[:3, 2], -n, atol=1e-9)  # approaching along -n


def test_closed_form_guesses_lay_every_waypoint_on_their_branch_within_the_limits(problem):
    """base.ik_guesses: joints that put the roller on the first waypoint exactly (pitched within the
    approach limit, its axis across the laying direction) within the joint limits; the first is the one
    nearest the previous joints."""
    from fpjax.kinematics.roller import laying_directions
    from fpjax.planning.base import ik_guesses

    base = np.array([0.9, -0.2, 2.5])
    w = np.array([[0.0, 0.0, 0.9], [0.1, 0.05, 0.92], [0.2, 0.1, 0.93]])
    n = np.tile([0.3, 0.0, 0.95] / np.linalg.norm([0.3, 0.0, 0.95]), (3, 1))
    d = laying_directions(w, n)
    q_prev = np.array([0.3, 0.4, 1.0, 0.0, 0.8, 0.0])
    guesses = ik_guesses(problem, base, 0.3, problem.reach_targets(w, n, d), q_prev)
    assert len(guesses) == 3
    robot = problem.robot
    for q in guesses:
        assert np.all((q >= robot.lower) & (q <= robot.upper))
        T = np.asarray(problem.transforms(np.concatenate([base, q, [0.0]]), 0.3))[-1]
        np.testing.assert_allclose(T[:3, 3], w[0] + problem.roller_lift * n[0], atol=1e-9)
        assert np.degrees(np.arccos(T[:3, 2] @ -n[0])) <= 45.0
        assert abs(T[:3, 1] @ d[0]) < 1e-9
    gaps = [np.max(np.abs(q - q_prev)) for q in guesses]
    assert gaps[0] == min(gaps)


def test_kernels_read_the_footprint_padded_to_a_bucket_with_the_same_values(problem):
    # The footprint is a kernel argument padded with copies of its first half-plane to a multiple of
    # FOOTPRINT_ROWS rows: hulls of 4 and of 200 edges give one shape, and the fixture row is the
    # unpadded one, computed here in numpy (the box's corners past each edge, CLEARANCE_MARGIN).
    import dataclasses

    from fpjax.planning.problem import FOOTPRINT_ROWS, scene_arguments
    from fpjax.planning.scene import base_corners

    h = np.asarray(problem.scene.footprint)
    assert len(h) == 4
    fields = scene_arguments(problem.scene)
    assert fields[2].shape == (FOOTPRINT_ROWS, 3)
    assert np.array_equal(np.asarray(fields[2])[len(h) :], np.tile(h[0], (FOOTPRINT_ROWS - len(h), 1)))
    angles = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    disc = np.column_stack([np.cos(angles), np.sin(angles), np.zeros(200)])
    round_scene = dataclasses.replace(problem.scene, footprint=footprint_halfplanes(disc))
    assert scene_arguments(round_scene)[2].shape == (FOOTPRINT_ROWS, 3)
    padded = problem.with_fields(fields)
    corners = base_corners(problem.robot.base_size)
    for x in ([1.2, 0.0, 0.3], [1.9, 0.1, 1.0], [3.0, 0.5, -2.0]):
        c, s = np.cos(x[2]), np.sin(x[2])
        past = (np.asarray(x[:2]) + corners @ np.array([[c, s], [-s, c]])) @ h[:, :2].T - h[:, 2]
        want = CLEARANCE_MARGIN - past.min(axis=0).max()
        assert float(padded.fixture_row(np.asarray(x))[0]) == pytest.approx(want, abs=1e-12)
        assert float(problem.fixture_row(np.asarray(x))[0]) == pytest.approx(want, abs=1e-12)
