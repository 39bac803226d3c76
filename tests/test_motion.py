"""The executable motion (planning/motion.py), the transitions between tool-paths (planning/transitions.py)
and the motion check (planning/motion_check.py), each against an independent reference: finite
differences, hand-worked geometry, brute-force distances to every triangle, forward kinematics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.robots import load_robot
from fpjax.planning import motion_check
from fpjax.planning.motion import DEFAULT_MOTION, AirMotion, Laying, Move, MoveData, assemble
from fpjax.planning.motion_check import _anchored, check_motion, plan_motions, samples, transition_times, validate_all
from fpjax.planning.transitions import (
    Offsetter,
    TransitionPlanner,
    carry_pose,
    crossings,
    grown_hull,
    plan_motion,
    route,
)
from fpjax.planning.validate import PartModel, resolve
from tests.plan_edits import mesh_distance, search_joints, solve_frame, sphere_centers, transforms

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan

VELOCITY = np.ones(6)  # rad/s: the built-in arm's URDF


def finite_differences(move, t, h=1e-5):
    """(c', c'') at times t by central differences of `move.evaluate`'s positions."""
    up, mid, down = move.evaluate(t + h)[0], move.evaluate(t)[0], move.evaluate(t - h)[0]
    return (up - down) / (2 * h), (up - 2 * mid + down) / (h * h)


def test_a_move_is_a_straight_rest_to_rest_line_at_its_limits():
    a = np.array([0.2, -0.1, 0.3, 0.1, -0.2, 0.4, 0.0, 0.5, -0.3])
    b = a + np.array([0.3, 0.4, -0.2, 0.6, 0.1, -0.9, 0.2, 0.0, 0.3])
    move = Move("drive", 1.0, 1.0, a, b, DEFAULT_MOTION, VELOCITY)  # no time given: it takes what it needs
    move = Move("drive", 1.0, 1.0 + move.needed, a, b, DEFAULT_MOTION, VELOCITY)
    assert move.speedup == 1.0
    t = np.linspace(move.t0, move.t1, 401)
    c, v, acc = move.evaluate(t)
    np.testing.assert_allclose(c[0], a, atol=1e-12)
    np.testing.assert_allclose(c[-1], b, atol=1e-9)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-9)
    # On the line from a to b: every sample is a + s (b - a), s rising from 0 to 1.
    s = (c - a) @ (b - a) / ((b - a) @ (b - a))
    np.testing.assert_allclose(c, a + s[:, None] * (b - a), atol=1e-12)
    assert np.all(np.diff(s) >= -1e-12)
    inner = t[2:-2]
    fd_v, fd_a = finite_differences(move, inner)
    _, v_in, a_in = move.evaluate(inner)
    np.testing.assert_allclose(v_in, fd_v, atol=1e-6)
    np.testing.assert_allclose(a_in, fd_a, atol=2e-3)
    # Every coordinate within its limit, the tightest one at it (time-optimal): here the yaw's
    # acceleration or the base's speed; joint velocity 1 rad/s is far off.
    lim = DEFAULT_MOTION
    speed = np.max(np.hypot(v[:, 0], v[:, 1])) / lim.base_speed
    ratios = {
        "base_speed": speed,
        "yaw_rate": np.max(np.abs(v[:, 2])) / lim.yaw_rate,
        "joint_velocity": np.max(np.abs(v[:, 3:]) / VELOCITY),
        "base_acceleration": np.max(np.hypot(acc[:, 0], acc[:, 1])) / lim.base_acceleration,
        "yaw_acceleration": np.max(np.abs(acc[:, 2])) / lim.yaw_acceleration,
        "joint_acceleration": np.max(np.abs(acc[:, 3:])) / lim.joint_acceleration,
    }
    assert max(ratios.values()) <= 1 + 1e-9
    assert max(ratios.values()) >= 0.99


def test_a_move_given_more_time_is_stretched_and_one_given_less_is_played_faster():
    a, b = np.zeros(9), np.concatenate([np.zeros(3), [0.8, 0, 0, 0, 0, 0]])
    natural = Move("lift", 0.0, 0.0, a, b, DEFAULT_MOTION, VELOCITY)
    slow = Move("lift", 0.0, 2 * natural.needed, a, b, DEFAULT_MOTION, VELOCITY)
    c, v, _ = slow.evaluate(np.array([slow.t1]))
    np.testing.assert_allclose(c[0], b, atol=1e-9)
    peak = np.max(np.abs(slow.evaluate(np.linspace(0, slow.t1, 500))[1][:, 3]))
    assert peak < 0.75  # the natural law reaches the joint's 1 rad/s (0.8 rad: no cruise, it peaks below)
    quick = Move("lift", 0.0, natural.needed / 2, a, b, DEFAULT_MOTION, VELOCITY)
    assert quick.speedup == pytest.approx(2.0)
    tau = np.linspace(0, natural.needed, 50)
    full = Move("lift", 0.0, natural.needed, a, b, DEFAULT_MOTION, VELOCITY)
    _, v_full, a_full = full.evaluate(tau)
    c_q, v_q, a_q = quick.evaluate(tau / 2)
    np.testing.assert_allclose(c_q, full.evaluate(tau)[0], atol=1e-12)
    np.testing.assert_allclose(v_q, 2 * v_full, atol=1e-12)
    np.testing.assert_allclose(a_q, 4 * a_full, atol=1e-9)


def test_laying_passes_its_knots_at_their_times_c2_and_at_rest_at_the_ends():
    rng = np.random.default_rng(3)
    times = np.cumsum(rng.uniform(0.05, 0.1, 12)) + 10.0
    poses = np.zeros((12, 9))
    poses[:, :3] = [0.5, -1.0, 0.2]
    poses[:, 3:] = np.cumsum(rng.normal(0, 0.02, (12, 6)), axis=0)
    lay = Laying(4, times, poses)
    c, v, _ = lay.evaluate(times)
    np.testing.assert_allclose(c, poses, atol=1e-12)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=1e-12)
    t = np.linspace(times[0], times[-1], 2001)
    np.testing.assert_array_equal(lay.evaluate(t)[0][:, :3], np.broadcast_to(poses[0, :3], (2001, 3)))  # base still
    inner = np.linspace(times[0] + 0.01, times[-1] - 0.01, 97)
    fd_v, fd_a = finite_differences(lay, inner, 1e-6)
    np.testing.assert_allclose(lay.evaluate(inner)[1], fd_v, atol=1e-6)
    # C2: the acceleration just before and just after each inner knot agree (the spline's, no jump).
    eps = 1e-7
    before, after = lay.evaluate(times[1:-1] - eps)[2], lay.evaluate(times[1:-1] + eps)[2]
    np.testing.assert_allclose(before, after, atol=1e-4)


def test_a_joint_whose_spline_would_leave_its_limits_stays_within_them():
    # Joint 1 peaks at its upper limit at the middle knot: the C2 spline overshoots it, PCHIP's cubic
    # stays between each pair of knots. Joint 2 is far from its limits: it keeps the spline.
    times = np.arange(7) * 0.1
    poses = np.zeros((7, 9))
    poses[:, 3] = [0.0, 0.5, 0.9, 1.0, 0.6, 0.2, 0.0]
    poses[:, 4] = [0.0, 0.1, 0.3, 0.2, 0.0, -0.1, 0.0]
    lower, upper = np.full(6, -1.0), np.full(6, 1.0)
    free, held = Laying(0, times, poses), Laying(0, times, poses, lower, upper)
    t = np.linspace(0, 0.6, 6001)
    assert free.evaluate(t)[0][:, 3].max() > 1.0 + 1e-3  # the spline alone would pass the limit
    got = held.evaluate(t)[0]
    assert got[:, 3].max() <= 1.0 + 1e-12
    np.testing.assert_array_equal(got[:, 4], free.evaluate(t)[0][:, 4])


@pytest.mark.parametrize("switch", [0.2, 1 / np.sqrt(2), 0.9])
def test_a_tool_path_starts_from_rest_and_reaches_the_laying_speed_on_time(switch):
    # Hand-worked: from rest, covering one segment (u 0 -> 1) in h and arriving at 1 / h, the speed rising
    # linearly to (1 + switch) / h at switch h and falling linearly after; at switch = 1 / sqrt 2 the least
    # peak of u'', (1 + sqrt 2) / h^2, where a cubic from rest needs 4 / h^2. Checked against finite
    # differences of u.
    from fpjax.planning.laying import rest_to_rest, start_law

    h = 0.8
    law = start_law(switch, h)
    s = np.linspace(0, h, 80001)
    u, du, ddu = law(s)
    assert u[0] == 0 and u[-1] == pytest.approx(1.0, abs=1e-12) and np.all(np.diff(u) > 0)
    assert du[0] == 0 and du[-1] == pytest.approx(1 / h, rel=1e-12)
    np.testing.assert_allclose(law(np.array([switch * h]))[1], (1 + switch) / h, rtol=1e-12)  # the peak
    assert du.max() <= (1 + switch) / h + 1e-12
    ds = s[1] - s[0]
    np.testing.assert_allclose(np.gradient(u, ds)[1:-1], du[1:-1], atol=2e-4)  # a kink at the peak: u'' ds
    if switch == 1 / np.sqrt(2):
        assert np.abs(ddu).max() == pytest.approx((1 + np.sqrt(2)) / h**2, rel=1e-9)
        assert np.abs(ddu).min() == pytest.approx((1 + np.sqrt(2)) / h**2, rel=1e-9)  # bang-bang
    law = rest_to_rest(h)
    u, du, ddu = law(s)
    assert u[-1] == pytest.approx(1.0) and du[0] == 0 and du[-1] == pytest.approx(0, abs=1e-12)
    assert np.abs(ddu).max() == pytest.approx(4 / h**2) and du.max() == pytest.approx(2 / h)


def timed_turning(waypoints: int, joint: int, through: float):
    """A joint path over `waypoints` waypoints 0.8 s apart, 10 knots a segment, joint `joint` at
    (0.6 / through) w^2 up to w = through and straight on after, and LayingPlanner._timed of it, which
    must keep the waypoints exactly. Returns (planner, times, where, q, knot times, knot joints)."""
    from fpjax.planning.laying import LayingPlanner

    planner = LayingPlanner(load_robot())
    times = np.arange(waypoints) * 0.8
    where = np.linspace(0, waypoints - 1, 10 * (waypoints - 1) + 1)
    q = np.zeros((len(where), 6))
    a = 0.6 / through
    q[:, joint] = np.where(where < through, a * where**2, a * through**2 + 2 * a * through * (where - through))
    t, got = planner._timed(times, where, q)
    np.testing.assert_allclose(t[::10], times, atol=1e-12)
    np.testing.assert_allclose(got[::10], q[::10], atol=1e-12)
    return planner, times, where, q, t, got


def test_of_the_starts_tried_the_one_whose_laying_needs_least_is_kept():
    # A joint path that turns all through its first two segments (q = 0.3 w^2 for w < 2, then straight),
    # 6 waypoints: the start within the first segment (the best switch by the law's own peak) and the start
    # over two segments are laid through their knots; both need more than the limit here (the path runs
    # past joint 3's limit, where the laying holds it), so the laws fitted to the path are laid too; the
    # knots kept are those of the one whose Laying needs least acceleration over the start, sampled finely
    # here, and pass every waypoint on time.
    planner, times, where, q, t, got = timed_turning(6, 2, 2.0)

    def peak(t, joints, until):
        lay = Laying(0, t, np.concatenate([np.zeros((len(t), 3)), joints], 1))
        return np.abs(lay.evaluate(np.linspace(0, until, 8001))[2][:, 5]).max()

    from scipy.interpolate import CubicSpline

    geometry = CubicSpline(where, q)
    linear = times[np.minimum(where.astype(int), 4)] + (where - np.minimum(where.astype(int), 4)) * 0.8
    starts, fitted = planner._starts(geometry, times, 1.0), planner._fitted(geometry, times, 1.0)
    assert len(starts) == 2 and len(fitted) >= 1  # within the first segment, and over two
    tried, ratios = [], []
    for spans, law in starts + fitted:
        tt, qq, ratio = planner._laid(linear, q.copy(), where, times, geometry, spans, law, 1.0, 6)
        tried.append((peak(tt, qq, 0.8 * (spans[-1] + 1)), peak(tt, qq, 1.6)))
        ratios.append(ratio)
    assert min(ratios[:2]) > 1.0  # the start laws need more than the limit
    kept = min(tried)  # the one whose laying needs least over its own segments
    assert peak(t, got, 1.6) == pytest.approx(kept[1], rel=1e-9)


def test_a_start_over_two_segments_passes_its_waypoints_on_time():
    # Hand-worked: from rest, w reaches 1 (the second waypoint) at h0 with speed c / h0 segments per s
    # (c laying speeds), and 2 at h0 + h1 with 1 / h1 (the laying speed); between, the speed is piecewise
    # linear through the turns, its acceleration piecewise constant; w' against finite differences of w.
    from fpjax.planning.laying import two_segment_laws

    h0, h1 = 0.8, 0.9
    s = np.linspace(0, h0 + h1, 170001)
    w, dw, ddw, valid = two_segment_laws([0.3, 0.85], [1.4, 1.65], [0.5, 0.8], h0, h1, s)
    assert valid.all() and w.shape == (2, 170001)
    at = np.searchsorted(s, [h0])[0]
    for row, c in zip(range(2), (1.4, 1.65)):
        assert w[row, 0] == 0 and dw[row, 0] == 0
        assert w[row, at] == pytest.approx(1.0, abs=1e-12) and w[row, -1] == pytest.approx(2.0, abs=1e-12)
        assert dw[row, at - 1] == pytest.approx(c / h0, rel=1e-4) and dw[row, at + 1] == pytest.approx(c / h1, rel=1e-4)
        assert dw[row, -1] == pytest.approx(1 / h1, rel=1e-12)
        ds = s[1] - s[0]
        keep = np.ones(len(s), bool)
        keep[[0, at - 1, at, at + 1, -1]] = False  # the ends, and the jump in w' units at the second waypoint
        np.testing.assert_allclose(np.gradient(w[row], ds)[keep], dw[row, keep], atol=2e-3)  # kinks at turns
        assert len(np.unique(np.round(ddw[row], 9))) == 4  # four pieces of constant acceleration
    assert not two_segment_laws([0.5], [3.0], [0.5], h0, h1, s[:3])[3][0]  # too fast to pass: no law


def test_the_start_law_is_chosen_for_the_least_joint_acceleration():
    # A joint path that turns hard near the first waypoint (q = 0.6 u^2 over the first segment, u^2 term
    # dominant) is best started with the speed peak early (little overshoot past the laying speed); the
    # knots' times follow the law chosen, and the spline through them reaches each knot at its time.
    from fpjax.planning.laying import SWITCHES, start_law

    _, times, where, q, got_t, got_q = timed_turning(4, 0, 1.0)
    peaks = []
    for switch in SWITCHES:
        law = start_law(switch, 0.8)
        s = np.linspace(0, 0.8, 201)
        u, du, ddu = law(s)
        peaks.append(np.max(np.abs(1.2 * u * ddu + 1.2 * du * du)))
    best = SWITCHES[int(np.argmin(peaks))]
    even = np.linspace(0, 0.8, 11)[1:-1]  # the first segment's knots at even times, on the path by the law
    np.testing.assert_allclose(got_t[1:10], even, atol=1e-12)
    np.testing.assert_allclose(got_q[1:10, 0], 0.6 * start_law(best, 0.8)(even)[0] ** 2, atol=1e-3)
    np.testing.assert_allclose(got_t[11:20], 0.8 + np.linspace(0, 0.8, 11)[1:-1], atol=1e-12)  # constant speed
    assert best < 1 / np.sqrt(2)


def fd_law(law, h, n=40001):
    """(s [n], u, u', u'') of a law over [0, h], and u' by central differences of u."""
    s = np.linspace(0.0, h, n)
    u, du, ddu = law(s)
    return s, u, du, ddu, np.gradient(u, s)


def test_a_fitted_start_on_a_straight_joint_path_is_the_least_peak_law():
    # Hand-worked: along q = 0.6 u (d2 = 0) the joint's acceleration is 0.6 u'', and the least peak |u''| of
    # a law from rest that covers the segment in h and leaves it at 1 / h is (1 + sqrt 2) / h^2 (start_law
    # at switch 1 / sqrt 2), so the least scale of 2 rad/s^2 is 0.6 (1 + sqrt 2) / (2 h^2). With the
    # velocity limit below that law's peak speed the law must cruise at it, and needs more (hand-worked too).
    from fpjax.planning.laying import FITTED_GRID, fitted_law

    h, k, limit = 0.8, 0.6, np.full(6, 2.0)
    d1, d2 = np.zeros((FITTED_GRID, 6)), np.zeros((FITTED_GRID, 6))
    d1[:, 1] = k
    law, scale = fitted_law(d1, d2, h, limit, np.full(6, 10.0))
    assert scale == pytest.approx(k * (1 + np.sqrt(2)) / (2 * h * h), rel=3e-3)
    s, u, du, ddu, fd1 = fd_law(law, h)
    assert u[0] == 0 and du[0] == 0 and u[-1] == pytest.approx(1.0, abs=1e-12) and du[-1] == pytest.approx(1 / h)
    np.testing.assert_allclose(fd1[1:-1], du[1:-1], atol=1e-4)
    assert np.abs(k * ddu).max() <= scale * 2.0 * (1 + 1e-9)
    slow = 1.5 / h  # u' of the cruise: below start_law's peak (1 + 1 / sqrt 2) / h
    law, capped = fitted_law(d1, d2, h, limit, np.full(6, k * slow))
    s, u, du, ddu, fd1 = fd_law(law, h)
    assert k * du.max() <= k * slow * (1 + 1e-9) and u[-1] == pytest.approx(1.0, abs=1e-12)
    # Hand-worked: up to the cruise at a, along it, down to 1 / h at a, covering the segment in h.
    a = (slow**2 - slow / h + 1 / (2 * h * h)) / (slow * h - 1)
    assert capped == pytest.approx(k * a / 2.0, rel=3e-3) and capped > scale * 1.03
    assert np.abs(k * ddu).max() <= capped * 2.0 * (1 + 1e-9)


def test_a_fitted_law_between_two_speeds_on_a_straight_path_accelerates_evenly():
    # Hand-worked: from 0.5 / h to 1.5 / h over the segment in h, u = 0.5 t / h + t^2 / (2 h^2) covers it
    # exactly at the constant u'' = 1 / h^2, the least peak there is; the scale is 0.6 / (2 h^2).
    from fpjax.planning.laying import FITTED_GRID, fitted_law

    h = 0.8
    d1, d2 = np.zeros((FITTED_GRID, 6)), np.zeros((FITTED_GRID, 6))
    d1[:, 0] = 0.6
    law, scale = fitted_law(d1, d2, h, np.full(6, 2.0), np.full(6, 10.0), 0.5 / h, 1.5 / h)
    assert scale == pytest.approx(0.6 / (2 * h * h), rel=3e-3)
    s, u, du, ddu, fd1 = fd_law(law, h)
    np.testing.assert_allclose(u, 0.5 * s / h + s * s / (2 * h * h), atol=2e-3)
    assert du[0] == pytest.approx(0.5 / h) and du[-1] == pytest.approx(1.5 / h) and u[-1] == pytest.approx(1.0)


def elbow_path(c: float):
    """A joint path over 6 waypoints 0.88 s apart, 10 knots a segment, like an elbow that starts almost
    straight: q3 = sqrt(0.04^2 + c w), q2 = -q3 / 2 (dq3/dw is 12.5 c at the start, 4 times less by w = 0.15 /
    c). Returns (times, where, q)."""
    times = np.arange(6) * 0.88
    where = np.linspace(0, 5, 51)
    q = np.zeros((51, 6))
    q[:, 2] = np.sqrt(0.04**2 + c * where)
    q[:, 1] = -0.5 * q[:, 2]
    return times, where, q


def test_a_start_that_the_laws_cannot_fit_within_the_limits_gets_a_law_fitted_to_its_path():
    # Along an elbow that starts almost straight, the start laws (their switches and turns fixed in time)
    # accelerate hardest where the elbow turns fastest per metre: laid through their knots they need 1.6 to
    # 1.7 times the limit. The laws fitted to the path (fitted_law, within one segment and over two) need
    # less, and the knots `_timed` keeps, laid as the plan lays them, hold the limit, sampled finely here
    # (the fitted laws are tried only where the others break it: on a gentler elbow the knots stay those of
    # the best start law).
    from scipy.interpolate import CubicSpline

    from fpjax.planning.laying import LayingPlanner

    planner = LayingPlanner(load_robot())

    def laid_peak(t, q):
        lay = Laying(0, t, np.concatenate([np.zeros((len(t), 3)), q], 1), planner.robot.lower, planner.robot.upper)
        return (np.abs(lay.evaluate(np.linspace(t[0], t[-1], 40001))[2][:, 3:]) / 2.0).max()

    for c, fitted in ((0.15, True), (0.05, False)):
        times, where, q = elbow_path(c)
        geometry = CubicSpline(where, q)
        linear = np.minimum(where.astype(int), 4) * 0.88 + (where - np.minimum(where.astype(int), 4)) * 0.88
        starts = [
            planner._laid(linear, q.copy(), where, times, geometry, spans, law, 1.0, 6)[2]
            for spans, law in planner._starts(geometry, times, 1.0)
        ]
        t, got = planner._timed(times, where, q)
        np.testing.assert_allclose(t[::10], times, atol=1e-12)
        np.testing.assert_allclose(got[::10], q[::10], atol=1e-12)
        if fitted:
            assert min(starts) > 1.5
            assert laid_peak(t, got) <= 1.0
        else:
            assert max(starts) < 1.0
            assert laid_peak(t, got) == pytest.approx(min(starts), rel=0.02)


def test_the_reference_follows_an_arc_on_its_plane_with_the_surface_frame():
    # Waypoints 80 mm apart on a circle of radius 1 m in the plane z = 0, normals +z: the reference
    # stays within 1e-5 m of the circle between them, its normal +z and its direction the circle's tangent.
    from fpjax.planning.laying import Reference

    R, step = 1.0, 0.08
    angle = np.arange(8) * step / R
    w = np.stack([R * np.cos(angle), R * np.sin(angle), np.zeros(8)], -1)
    n = np.tile([0.0, 0.0, 1.0], (8, 1))
    times = np.arange(8) * step / 0.1
    reference = Reference(times, w, n)
    tau = np.linspace(times[0], times[-1], 701)
    o, frame = reference.frame(tau)
    assert np.max(np.abs(np.hypot(o[:, 0], o[:, 1]) - R)) < 1e-5
    np.testing.assert_allclose(o[:, 2], 0.0, atol=1e-15)
    np.testing.assert_allclose(frame[:, :, 2], np.tile([0.0, 0.0, -1.0], (701, 1)), atol=1e-12)  # z_S = -n
    phi = np.arctan2(o[:, 1], o[:, 0])
    tangent = np.stack([-np.sin(phi), np.cos(phi), np.zeros(701)], -1)
    assert np.max(np.linalg.norm(frame[:, :, 0] - tangent, axis=-1)) < 1e-3
    np.testing.assert_allclose(
        np.einsum("kji,kjl->kil", frame, frame), np.broadcast_to(np.eye(3), (701, 3, 3)), atol=1e-12
    )
    np.testing.assert_allclose(reference.frame(times)[0], w, atol=1e-15)  # through the waypoints


def test_an_air_holds_its_pose_outside_its_pieces():
    a, b, c = np.zeros(9), np.full(9, 0.1), np.full(9, 0.3)
    first = Move("lower", 2.0, 4.0, a, b, DEFAULT_MOTION, VELOCITY)
    second = Move("lift", 6.0, 9.0, b, c, DEFAULT_MOTION, VELOCITY)
    pose, v, _, kind, index = AirMotion([first, second]).evaluate(np.array([0.0, 3.0, 5.0, 10.0]))
    np.testing.assert_allclose(pose[[0, 2, 3]], [a, b, c], atol=1e-12)
    np.testing.assert_allclose(v[[0, 2, 3]], 0.0)
    assert list(kind) == [0, 5, 0, 0] and list(index) == [-1, 0, -1, -1]
    parked = np.array([3.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0])  # an AIR with nothing to lay stays where the plan has it
    np.testing.assert_array_equal(AirMotion([], parked).evaluate(np.array([0.0, 50.0]))[0], [parked, parked])


SQUARE = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])  # counter-clockwise


def test_a_base_drives_round_the_footprint_the_shortest_way():
    path = np.array(route(np.array([-2.0, 0.0]), np.array([2.0, 0.0]), SQUARE))
    assert len(path) == 4  # round two corners
    assert np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)) == pytest.approx(2 + 2 * np.sqrt(2), abs=1e-5)
    assert not crossings(path[:-1], path[1:], SQUARE).any()
    assert len(route(np.array([-2.0, 2.0]), np.array([2.0, 1.5]), SQUARE)) == 2  # in sight: straight


def test_crossings_against_points_along_the_segments():
    rng = np.random.default_rng(0)
    p, q = rng.uniform(-2.5, 2.5, (400, 2)), rng.uniform(-2.5, 2.5, (400, 2))
    s = np.linspace(0, 1, 20001)[1:-1]
    along = p[:, None] + s[None, :, None] * (q - p)[:, None]  # [400, S, 2]
    inside = np.all(np.abs(along) < 1 - 1e-9, axis=-1).any(axis=1)
    np.testing.assert_array_equal(crossings(p, q, SQUARE), inside)


def test_the_grown_hull_holds_every_point_near_the_footprint():
    circle = np.stack(
        [np.cos(np.linspace(0, 2 * np.pi, 90, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 90, endpoint=False))],
        -1,
    )
    for hull in (SQUARE, circle):
        grown = grown_hull(hull, 0.3)
        assert len(grown) == 8
        angles = np.linspace(0, 2 * np.pi, 721)
        near = (hull[:, None] + 0.3 * np.stack([np.cos(angles), np.sin(angles)], -1)).reshape(-1, 2)
        edges = np.roll(grown, -1, axis=0) - grown
        normals = np.stack([edges[:, 1], -edges[:, 0]], -1) / np.linalg.norm(edges, axis=1)[:, None]
        outside = np.einsum("pc,ec->pe", near, normals) - np.einsum("ec,ec->e", grown, normals)
        assert np.all(outside <= 1e-9)  # inside every edge
        assert np.all(np.max(outside, axis=0) >= -1e-3)  # and every edge touches the grown footprint
    # The unit circle grown by 0.3: the circumscribed regular octagon, its corners 1.3 / cos(22.5 deg) out.
    np.testing.assert_allclose(np.linalg.norm(grown_hull(circle, 0.3), axis=1), 1.3 / np.cos(np.pi / 8), rtol=1e-3)


@pytest.fixture(scope="module")
def robot():
    import fpjax.kinematics  # noqa: F401  (float64)

    return load_robot()


def test_the_offset_pose_moves_the_roller_by_the_shift_and_keeps_its_orientation(robot):
    base, base_z, q = np.array([0.4, -0.2, 0.7]), 0.3, np.array([0.2, 0.3, 1.2, 0.1, 0.6, -0.4])
    shift = np.array([0.03, -0.02, 0.04])
    got = Offsetter(robot)(q, base[2], shift)
    before, after = transforms(robot, base, base_z, q)[-1], transforms(robot, base, base_z, got)[-1]
    np.testing.assert_allclose(after[:3, 3] - before[:3, 3], shift, atol=1e-9)
    np.testing.assert_allclose(after[:3, :3], before[:3, :3], atol=1e-7)
    assert Offsetter(robot)(q, base[2], np.array([0.0, 0.0, 5.0])) is None  # beyond reach: none


@pytest.mark.parametrize("arm", ["fpjax-6dof", "kuka-like"])
def test_the_carry_pose_reaches_least_far_from_the_base(robot, arm):
    from pathlib import Path

    if arm != "fpjax-6dof":
        robot = load_robot(str(Path(__file__).parent / "robots" / f"{arm}.urdf"))
    carry = carry_pose(robot)
    # A reference: random poses of joints 2 and 3 that keep every sphere as high as the upright arm's
    # lowest (link 1's, 6 cm below the base's top: joints 2 and 3 do not move it) reach farther.
    rng = np.random.default_rng(1)
    arm_spheres = np.array(robot.spheres.link_names) != "base_top"
    radii = robot.spheres.radii[arm_spheres]
    q = np.zeros((202, 6))
    q[2:, 1:3] = rng.uniform(robot.lower[1:3], robot.upper[1:3], size=(200, 2))
    q[0] = carry  # q[1] upright
    t = np.asarray(link_transforms(robot.chain, q))[:, robot.spheres.link]  # [202, S, 4, 4], the base at 0
    c = (np.einsum("psij,sj->psi", t[..., :3, :3], robot.spheres.centers) + t[..., :3, 3])[:, arm_spheres]
    np.testing.assert_allclose(c[0], sphere_centers(robot, np.zeros(3), 0.0, carry)[arm_spheres], atol=1e-12)
    reach, low = np.max(np.hypot(c[..., 0], c[..., 1]) + radii, axis=1), np.min(c[..., 2] - radii, axis=1)
    assert low[1] == pytest.approx(-0.06) and low[0] >= low[1] - 1e-9
    above = low[2:] >= low[1] - 1e-9
    assert above.sum() >= 20 and np.all(reach[2:][above] >= reach[0] - 1e-9)
    if arm == "fpjax-6dof":
        assert np.all(carry == 0.0)  # it stands upright
    else:  # its shoulder 0.15 m off joint 1's axis: leaning back over the axis reaches less than upright
        np.testing.assert_allclose(np.degrees(carry), [0, -20, 20, 0, 0, 0], atol=1e-9)
        assert reach[0] < reach[1] - 0.03


def test_the_patch_plan_moves_safely_and_on_time(patch_motion):
    part, model, plan, motions = patch_motion
    report = validate_all(plan, part, "patch", model)
    assert report["motion"]["violations"] == [] and report["feasible"]
    assert report["motion"]["worst"]["part_clearance"] > 0 and report["motion"]["worst"]["air_clearance"] > 0
    assert report["motion"]["worst"]["roller_lateral"] < 2e-5
    for motion in motions:
        kinds = [p.kind for p in motion.pieces]
        assert kinds[:3] == ["lower", "lower", "approach"] and kinds[-3:] == ["retract", "lift", "lift"]
        for j, piece in enumerate(motion.pieces[:-1]):
            following = motion.pieces[j + 1]
            assert following.t0 >= piece.t1 - 1e-9  # in time order, none overlapping
            if following.kind == "laying":  # each transition arrives exactly at the waypoint on time
                assert piece.kind == "approach" and piece.t1 == pytest.approx(following.t0, abs=1e-9)
                np.testing.assert_allclose(piece.b, following.a, atol=1e-12)
            if piece.kind == "laying":
                assert following.kind == "retract" and following.t0 == pytest.approx(piece.t1, abs=1e-9)
        assert transition_times(motion) == []


def test_the_samples_are_dense(patch_motion, robot):
    _, _, plan, motions = patch_motion
    previous, count = None, 0
    for t, got in samples(motions, DEFAULT_MOTION, robot, plan.base_z):
        centers = got[0] if previous is None else np.concatenate([previous[None], got[0]])
        assert np.linalg.norm(np.diff(centers, axis=0), axis=-1).max() <= DEFAULT_MOTION.sample_travel + 1e-12
        assert np.diff(t).max() <= DEFAULT_MOTION.sample_time + 1e-12
        previous, count = got[0][-1], count + len(t)
    assert count >= motions[0].pieces[-1].t1 / DEFAULT_MOTION.sample_time


def test_anchored_clearances_are_lower_bounds_exact_where_they_matter():
    # Points wander (a random walk) near a fixed cloud; the clearance is the distance to the cloud less a
    # radius, brute force at every sample being the reference.
    rng = np.random.default_rng(3)
    cloud = rng.uniform(-1, 1, (200, 3))
    points = 0.3 * rng.normal(size=(1, 4, 3)) + np.cumsum(0.01 * rng.normal(size=(95, 4, 3)), axis=0)
    exact = np.linalg.norm(points[..., None, :] - cloud, axis=-1).min(-1) - 0.15  # [K, 4]
    held = rng.uniform(size=exact.shape) < 0.9
    calls = []

    def measure(where):
        calls.append(len(where[0]))
        return exact[where]

    got = _anchored(measure, lambda anchor: np.linalg.norm(points - points[anchor], axis=-1), held, 0.2)
    want = np.where(held, exact, np.inf)
    assert np.all(got <= want + 1e-12)  # a lower bound everywhere
    low = want < 0
    np.testing.assert_array_equal(got[low], want[low])  # every negative value exact
    assert np.any(want < 0) and got.min() == want.min()
    assert sum(calls) < held.sum()  # and not every sample measured


def test_the_anchored_motion_check_finds_the_brute_force_least_clearances(patch_motion, robot, monkeypatch):
    _, model, plan, motions = patch_motion
    names = ("air_clearance", "fixture_clearance", "part_clearance")
    got = check_motion(robot, plan.base_z, motions, model, plan.motion.limits)["worst"]
    monkeypatch.setattr(motion_check, "ANCHOR", 1)  # every sample measured exactly
    want = check_motion(robot, plan.base_z, motions, model, plan.motion.limits)["worst"]
    assert [got[k] for k in names] == [want[k] for k in names]


def with_move(motions, air, index, move):
    """The motions with AIR `air`'s piece `index` replaced by `move`."""
    out = list(motions)
    pieces = list(out[air].pieces)
    pieces[index] = move
    out[air] = AirMotion(pieces)
    return out


def test_a_transition_through_the_part_is_caught(patch_motion, robot):
    part, model, plan, motions = patch_motion
    j = next(j for j, p in enumerate(motions[0].pieces) if p.kind == "lift")
    lift, laid = motions[0].pieces[j], motions[0].pieces[j - 2]
    assert laid.kind == "laying" and motions[0].pieces[j - 1].kind == "retract"
    # The arm dives back into the dome: the move ends with the roller 7 cm inside the part, below its last
    # waypoint along the normal (the reference's inverse kinematics).
    start = lift.a
    inst = part.instance
    normal = inst.normals[laid.path, inst.n_waypoints[laid.path] - 1]
    target = transforms(robot, start[:3], plan.base_z[0], start[3:])[-1].copy()
    target[:3, 3] -= 0.12 * normal
    deep = solve_frame(robot, start[:3], plan.base_z[0], start[3:], target)
    dive = np.concatenate([start[:3], deep])
    centers = sphere_centers(robot, dive[:3], plan.base_z[0], dive[3:])
    names = np.array(robot.spheres.link_names)
    depth = min(
        mesh_distance(c, model.surface.triangles) - r
        for c, r, n in zip(centers, robot.spheres.radii, names)
        if n != "base_top"
    )
    assert depth < -0.01  # the reference says the dive pose is inside the part
    broken = with_move(motions, 0, j, Move("lift", lift.t0, lift.t1, start, dive, plan.motion.limits, VELOCITY))
    report = check_motion(robot, plan.base_z, broken, model, plan.motion.limits)
    rows = [r for r in report["violations"] if r["constraint"] == "part_clearance"]
    assert rows and all(r["air"] == 0 and r["doing"] == "lift" for r in rows)
    assert all(lift.t0 <= r["time"] <= lift.t1 for r in rows)
    # At least as deep as the end pose, within what a sphere travels between two samples.
    assert min(r["value"] for r in rows) <= depth + plan.motion.limits.sample_travel


def test_a_transition_through_the_other_air_is_caught(patch_motion, robot):
    _, model, plan, motions = patch_motion
    # AIR 1 drives, during one of AIR 0's layings, to stand 0.3 m beside AIR 0's base.
    lay = next(p for p in motions[0].pieces if p.kind == "laying")
    here = motions[1].evaluate(np.array([lay.t0]))[0][0]
    there = here.copy()
    there[:2] = lay.a[:2] + [0.0, 0.3]
    pieces = [p for p in motions[1].pieces if p.t1 <= lay.t0 or p.t0 >= lay.t1]
    pieces.append(Move("drive", lay.t0, lay.t1, here, there, plan.motion.limits, VELOCITY))
    broken = [motions[0], AirMotion(sorted(pieces, key=lambda p: p.t0))]
    report = check_motion(robot, plan.base_z, broken, model, plan.motion.limits)
    rows = [r for r in report["violations"] if r["constraint"] == "air_clearance"]
    assert all(r["air"] == 0 and r["other_air"] == 1 for r in rows)
    during = [r for r in rows if lay.t0 <= r["time"] <= lay.t1]
    assert during
    # The reference: at the worst time, both AIRs' spheres from forward kinematics overlap as reported.
    worst = min(during, key=lambda r: r["value"])
    poses = [m.evaluate(np.array([worst["time"]]))[0][0] for m in broken]
    c0, c1 = (sphere_centers(robot, p[:3], z, p[3:]) for p, z in zip(poses, plan.base_z))
    r = robot.spheres.radii
    gap = np.min(np.linalg.norm(c0[:, None] - c1[None], axis=-1) - r[:, None] - r[None])
    assert gap < 0 and worst["value"] == pytest.approx(gap, abs=1e-9)


def test_a_squeezed_transition_breaks_its_limits_and_says_how_long_it_needs(patch_motion, robot):
    _, model, plan, motions = patch_motion
    pieces = motions[0].pieces
    j = next(j for j, p in enumerate(pieces) if p.kind == "lift" and p.t1 - p.t0 > 1.0)
    lift = pieces[j]
    quick = Move("lift", lift.t0, lift.t0 + lift.needed / 1.5, lift.a, lift.b, plan.motion.limits, VELOCITY)
    assert quick.speedup == pytest.approx(1.5)
    broken = with_move(motions, 0, j, quick)
    report = check_motion(robot, plan.base_z, broken, model, plan.motion.limits)
    rows = {r["constraint"]: r for r in report["violations"] if r["air"] == 0}
    # The transition: every move between the laying before it and the one after.
    before = max(k for k in range(j) if pieces[k].kind == "laying")
    after = min(k for k in range(j, len(pieces)) if pieces[k].kind == "laying")
    moves = broken[0].pieces[before + 1 : after]
    assert rows["transition_time"]["value"] == pytest.approx(sum(m.needed for m in moves), abs=1e-9)
    assert rows["transition_time"]["bound"] == pytest.approx(sum(m.t1 - m.t0 for m in moves), abs=1e-9)
    # Played 1.5 times as fast: velocities 1.5 times, accelerations 2.25 times the natural law's peaks.
    _, v, a = lift.evaluate(np.linspace(lift.t0, lift.t1, 20001))
    natural_v, natural_a = np.max(np.abs(v[:, 3:])), np.max(np.abs(a[:, 3:]))
    assert report["worst"]["joint_velocity"] == pytest.approx(1.5 * natural_v, rel=1e-3)
    assert report["worst"]["joint_acceleration"] == pytest.approx(
        2.25 * natural_a / plan.motion.limits.joint_acceleration, rel=1e-3
    )


def test_the_motion_round_trips_through_the_plan_file(patch_motion, tmp_path):
    from fpjax.plan_file import load_plan, save_plan

    part, model, plan, motions = patch_motion
    save_plan(plan, tmp_path / "p.json")
    back = load_plan(tmp_path / "p.json")
    assert back.motion == plan.motion
    t = np.linspace(0, motions[0].pieces[-1].t1, 3001)
    again = plan_motions(back, resolve(back, part)[0])
    for a, b in zip(motions, again):
        np.testing.assert_array_equal(a.evaluate(t)[0], b.evaluate(t)[0])


def test_a_bad_move_in_the_file_names_its_key(patch_motion, tmp_path):
    import json

    from fpjax.errors import InputError
    from fpjax.plan_file import load_plan, save_plan

    _, _, plan, _ = patch_motion
    save_plan(plan, tmp_path / "p.json")
    data = json.loads((tmp_path / "p.json").read_text())
    data["motion"]["moves"][1][2]["kind"] = "jump"
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"motion\.moves\[1\]\[2\]\.kind.*unknown"):
        load_plan(tmp_path / "bad.json")
    data["motion"]["moves"][1][2]["kind"] = "lift"
    data["motion"]["limits"]["base_speed"] = -1
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"motion\.limits\.base_speed"):
        load_plan(tmp_path / "bad.json")


def test_a_bad_laying_in_the_file_names_its_key_and_an_old_motion_is_refused(patch_motion, tmp_path):
    import json

    from fpjax.errors import InputError
    from fpjax.plan_file import load_plan, save_plan

    part, _, plan, _ = patch_motion
    save_plan(plan, tmp_path / "p.json")
    good = json.loads((tmp_path / "p.json").read_text())
    for edit, pattern in [
        (lambda d: d["motion"]["layings"][0][1]["times"].reverse(), r"motion\.layings\[0\]\[1\]\.times.*increasing"),
        (
            lambda d: d["motion"]["layings"][1][0]["joints"].pop(),
            r"motion\.layings\[1\]\[0\]\.joints.*one joint vector",
        ),
        (lambda d: d["motion"]["layings"].pop(), r"motion\.layings.*one list of layings per AIR"),
        (lambda d: d.update(format="fpjax-plan/3"), r"format.*fpjax-plan/3.*no longer read.*plan it again"),
    ]:
        data = json.loads(json.dumps(good))
        edit(data)
        (tmp_path / "bad.json").write_text(json.dumps(data))
        with pytest.raises(InputError, match=pattern):
            load_plan(tmp_path / "bad.json")
    # A laying on the wrong tool-path, or one whose knots miss a waypoint's step time, is named by the
    # validator (which has the part); one whose joints differ from the steps' at a step is a jump.
    data = json.loads(json.dumps(good))
    data["motion"]["layings"][0][0]["path"] = data["motion"]["layings"][0][1]["path"]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"motion\.layings\[0\]\[0\]\.path.*next tool-path"):
        validate_all(load_plan(tmp_path / "bad.json"), part, "bad.json")
    data = json.loads(json.dumps(good))
    del data["motion"]["layings"][0][0]["times"][0], data["motion"]["layings"][0][0]["joints"][0]
    (tmp_path / "bad.json").write_text(json.dumps(data))
    with pytest.raises(InputError, match=r"motion\.layings\[0\]\[0\]\.times.*every step time"):
        validate_all(load_plan(tmp_path / "bad.json"), part, "bad.json")
    data = json.loads(json.dumps(good))
    lay = data["motion"]["layings"][1][0]
    second = next(st["time"] for st in data["steps"] if st["poses"][1]["waypoint"] == lay["path"] + "/1")
    knot = lay["times"].index(second)  # the knot at the tool-path's second waypoint
    lay["joints"][knot][4] += 0.01
    (tmp_path / "bad.json").write_text(json.dumps(data))
    report = validate_all(load_plan(tmp_path / "bad.json"), part, "bad.json")
    rows = [
        r for r in report["motion"]["violations"] if r["constraint"] == "continuity" and "off its pose" in r["doing"]
    ]
    assert len(rows) == 1 and rows[0]["air"] == 1 and rows[0]["value"] == pytest.approx(0.01, rel=1e-6)
    assert rows[0]["time"] == pytest.approx(second, abs=1e-9) and not report["feasible"]


def test_assemble_orders_the_pieces(robot):
    visits = [(3, np.array([5.0, 6.0]), np.zeros((2, 9)))]
    moves = [
        MoveData("retract", 6.0, 7.0, tuple(np.zeros(9)), tuple(np.full(9, 0.01))),
        MoveData("approach", 4.0, 5.0, tuple(np.zeros(9)), tuple(np.zeros(9))),
    ]
    motion = assemble(visits, moves, DEFAULT_MOTION, VELOCITY)
    assert [p.kind for p in motion.pieces] == ["approach", "laying", "retract"]


def test_joint_velocity_limits_come_from_the_urdf(robot):
    from fpjax.kinematics.robots import robot_from_urdf

    urdf = robot.urdf.replace('velocity="1.0"', 'velocity="0.5"', 1)
    second = urdf.index('velocity="1.0"')
    urdf = urdf[:second] + urdf[second + len('velocity="1.0"') :]
    other = robot_from_urdf(urdf, robot.sphere_model)
    np.testing.assert_allclose(other.joint_velocity(0.8), [0.5, 0.8, 1.0, 1.0, 1.0, 1.0])


def test_transitions_too_slow_for_their_windows_report_the_waits_and_the_shifted_makespan(patch_motion):
    part, model, plan, _ = patch_motion
    slow = dataclasses.replace(plan.motion.limits, joint_acceleration=0.1, base_speed=0.05)
    short = dataclasses.replace(plan)
    short.motion = plan_motion(short, part, slow, model)
    report = validate_all(short, part, "patch", model)
    motion = report["motion"]
    rows = [r for r in motion["violations"] if r["constraint"] == "transition_time"]
    assert rows and not report["feasible"]
    assert all(r["value"] > r["bound"] and r["wait"] == pytest.approx(r["value"] - r["bound"]) for r in rows)
    assert motion["makespan"] == pytest.approx(plan.times[-1], abs=1e-6)  # the schedule's, unshifted
    waits = sum(r["wait"] for r in rows if r["before"] is not None)
    assert motion["makespan"] < motion["shifted_makespan"] <= motion["makespan"] + waits + 1e-9


def held_at_start(motions, air):
    """AIR `air`'s pose while it waits folded at its first base, and when its first move starts (s)."""
    first = motions[air].pieces[0]
    assert first.t0 > 6.0  # the test moves below fit before it
    return first.a, first.t0


def with_moves(motions, air, moves):
    out = list(motions)
    out[air] = AirMotion(sorted(list(out[air].pieces) + moves, key=lambda p: p.t0))
    return out


def there_and_back(pose, target, limits, t0=1.0, t1=3.0, t2=5.0, kind="lift"):
    return [Move(kind, t0, t1, pose, target, limits, VELOCITY), Move(kind, t1, t2, target, pose, limits, VELOCITY)]


def rows_of(report, name, air):
    return [r for r in report["violations"] if r["constraint"] == name and r["air"] == air]


def caught(patch_motion, robot, moves, name, window):
    """The `name` rows of AIR 1 once `moves` are added to its motion; there are some, all within `window`."""
    _, model, plan, motions = patch_motion
    report = check_motion(robot, plan.base_z, with_moves(motions, 1, moves), model, plan.motion.limits)
    rows = rows_of(report, name, 1)
    assert rows and all(window[0] <= r["time"] <= window[1] for r in rows)
    return rows


@pytest.mark.parametrize("name", ["self_clearance", "floor_clearance"])
def test_an_arm_folded_into_itself_or_the_floor_on_its_way(patch_motion, robot, name):
    _, model, plan, motions = patch_motion
    pose, _ = held_at_start(motions, 1)
    want = (lambda s, f: s < -0.01 and f > 0.05) if name == "self_clearance" else (lambda s, f: f < -0.01 and s > 0.05)
    q, self_gap, floor = search_joints(robot, pose[:3], plan.base_z[1], model.surface.triangles, want, 3)
    moves = there_and_back(pose, np.concatenate([pose[:3], q]), plan.motion.limits)
    rows = caught(patch_motion, robot, moves, name, (1.0, 5.0))
    expected = self_gap if name == "self_clearance" else floor
    assert min(r["value"] for r in rows) == pytest.approx(expected, abs=1e-3)  # at the target, within a sample


def test_a_joint_past_its_limit_on_its_way(patch_motion, robot):
    _, _, plan, motions = patch_motion
    pose, _ = held_at_start(motions, 1)
    target = pose.copy()
    target[3 + 1] = robot.upper[1] + 0.05  # joint 2, 0.05 rad past its limit
    rows = caught(
        patch_motion, robot, there_and_back(pose, target, plan.motion.limits), "joint_limit_margin", (1.0, 5.0)
    )
    assert min(r["value"] for r in rows) == pytest.approx(-0.05, abs=1e-4)


def test_a_base_driven_into_the_fixture(patch_motion, robot):
    # AIR 1 turns to face the midpoint of one of the dome rim's 96 edges and drives its box 3 cm over it
    # (hand-worked: the edge's normal separates least, so the overlap is 3 cm), the arm folded.
    part, _, plan, motions = patch_motion
    pose, _ = held_at_start(motions, 1)
    rim = np.max(np.linalg.norm(part.mesh.vertices[:, :2], axis=1))
    azimuth = np.arctan2(pose[1], pose[0])
    azimuth = (np.floor(azimuth / (2 * np.pi / 96)) + 0.5) * 2 * np.pi / 96  # the nearest edge's midpoint
    target = pose.copy()
    target[:2] = (rim * np.cos(np.pi / 96) + 0.2 - 0.03) * np.array([np.cos(azimuth), np.sin(azimuth)])
    target[2] = azimuth + np.round((pose[2] - azimuth) / (2 * np.pi)) * 2 * np.pi
    moves = there_and_back(pose, target, plan.motion.limits, 1.0, 3.5, 6.0, kind="drive")
    rows = caught(patch_motion, robot, moves, "fixture_clearance", (1.0, 6.0))
    assert min(r["value"] for r in rows) == pytest.approx(-0.03, abs=1e-4)


def test_an_obstacle_where_a_waiting_arm_stands(patch_motion, robot):
    _, model, plan, motions = patch_motion
    pose, start = held_at_start(motions, 1)
    head = list(robot.spheres.link_names).index("head")
    point = sphere_centers(robot, pose[:3], plan.base_z[1], pose[3:])[head]
    cluttered = dataclasses.replace(model, obstacles=point[None])
    report = check_motion(robot, plan.base_z, motions, cluttered, plan.motion.limits)
    rows = rows_of(report, "obstacle_clearance", 1)
    assert rows and rows[0]["from"] == 0.0 and rows[0]["to"] >= start - 0.02
    assert rows[0]["value"] == pytest.approx(-robot.spheres.radii[head], abs=1e-9)  # the point at its centre
    assert all(r["air"] == 1 for r in report["violations"] if r["constraint"] == "obstacle_clearance")


@pytest.mark.parametrize("coordinate, name", [(0, "base"), (2, "yaw")])
def test_a_base_driven_or_turned_too_fast(patch_motion, robot, coordinate, name):
    _, model, plan, motions = patch_motion
    pose, _ = held_at_start(motions, 1)
    target = pose.copy()
    target[coordinate] += 0.3  # 0.3 m out along x, or a 0.3 rad turn, played 1.5 times as fast as it may
    natural = Move("drive", 0.0, 0.0, pose, target, plan.motion.limits, VELOCITY)
    quick = natural.needed / 1.5
    moves = [Move("drive", 1.0, 1.0 + quick, pose, target, plan.motion.limits, VELOCITY)]
    moves.append(Move("drive", 1.0 + quick, 1.0 + quick + natural.needed, target, pose, plan.motion.limits, VELOCITY))
    report = check_motion(robot, plan.base_z, with_moves(motions, 1, moves), model, plan.motion.limits)
    lim = plan.motion.limits
    _, v, a = Move("drive", 0.0, natural.needed, pose, target, lim, VELOCITY).evaluate(
        np.linspace(0, natural.needed, 20001)
    )
    if name == "base":
        speed, acceleration = "base_speed", "base_acceleration"
        peak_v, peak_a = (
            np.max(np.hypot(v[:, 0], v[:, 1])) / lim.base_speed,
            np.max(np.hypot(a[:, 0], a[:, 1])) / lim.base_acceleration,
        )
    else:
        speed, acceleration = "yaw_rate", "yaw_acceleration"
        peak_v, peak_a = np.max(np.abs(v[:, 2])) / lim.yaw_rate, np.max(np.abs(a[:, 2])) / lim.yaw_acceleration
    assert max(peak_v, peak_a) == pytest.approx(1.0, abs=1e-6)  # the natural law at the limit it is bound by
    worst = {r["constraint"]: r["value"] for r in rows_of(report, acceleration, 1) + rows_of(report, speed, 1)}
    assert worst.get(acceleration, 0) == pytest.approx(2.25 * peak_a, rel=1e-3) or worst.get(speed, 0) == pytest.approx(
        1.5 * peak_v, rel=1e-3
    )
    assert max(worst.values()) > 1.0


def test_a_move_that_starts_away_from_where_the_last_one_ended_is_a_jump(patch_motion, robot):
    _, model, plan, motions = patch_motion
    j = next(j for j, p in enumerate(motions[0].pieces) if p.kind == "lift")
    lift = motions[0].pieces[j]
    shifted = np.asarray(lift.a).copy()
    shifted[3] += 0.01
    jumpy = with_move(motions, 0, j, Move("lift", lift.t0, lift.t1, shifted, lift.b, plan.motion.limits, VELOCITY))
    rows = rows_of(check_motion(robot, plan.base_z, jumpy, model, plan.motion.limits), "continuity", 0)
    assert len(rows) == 1 and rows[0]["time"] == lift.t0 and rows[0]["value"] == pytest.approx(0.01, abs=1e-12)


def test_the_exported_trajectories_hold_the_plan_at_its_waypoints(patch_motion, tmp_path, capsys):
    import yaml

    from fpjax.cli import main
    from fpjax.plan_file import save_plan
    from tests.instances import save_patch

    part, _, plan, _ = patch_motion
    save_plan(plan, tmp_path / "plan.json")
    save_patch(tmp_path, part.instance, part.mesh)
    assert (
        main(
            [
                "trajectory",
                str(tmp_path / "plan.json"),
                "--instance",
                str(tmp_path / "patch.json"),
                "--rate",
                "20",
                "-o",
                str(tmp_path / "out"),
            ]
        )
        == 0
    )
    waypoint_of, _ = resolve(plan, part)
    for i in range(len(plan.airs)):
        table = np.genfromtxt(tmp_path / "out" / f"air{i}.csv", delimiter=",", names=True, dtype=None, encoding=None)
        times = table["time"]
        assert np.all(np.diff(times) > 1e-6) and np.max(np.diff(times)) <= 0.05 + 1e-12
        names = [f"joint_{j}" for j in range(1, 7)]
        message = yaml.safe_load((tmp_path / "out" / f"air{i}.joint_trajectory.yaml").read_text())
        assert message["joint_names"] == ["base_x", "base_y", "base_yaw", *plan.robot.joint_names]
        stamps = np.array(
            [p["time_from_start"]["sec"] + 1e-9 * p["time_from_start"]["nanosec"] for p in message["points"]]
        )
        np.testing.assert_allclose(stamps, times, atol=1e-9)
        assert set(message["points"][0]) == {"positions", "velocities", "accelerations", "effort", "time_from_start"}
        positions = np.array([p["positions"] for p in message["points"]])
        for t, row in enumerate(waypoint_of):
            if row[i] is None:
                continue
            r = int(np.argmin(np.abs(times - plan.times[t])))
            assert abs(times[r] - plan.times[t]) < 1e-9
            csv_joints = np.array([table[n][r] for n in names])
            np.testing.assert_allclose(csv_joints, plan.joints[t, i], atol=1e-9)
            np.testing.assert_allclose(positions[r, 3:], plan.joints[t, i], atol=1e-9)
            np.testing.assert_allclose([table["base_x"][r], table["base_y"][r]], plan.bases[t, i, :2], atol=1e-9)
            turn = table["base_yaw"][r] - plan.bases[t, i, 2]
            assert abs(np.arctan2(np.sin(turn), np.cos(turn))) < 1e-9  # the yaw unwrapped, the same angle
            assert table["doing"][r] == part.instance.ids[row[i][0]]
    assert "wrote" in capsys.readouterr().out
    # The rosbag2, read back with rosbags: one JointState topic per AIR, stamped at the samples' times.
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    with Reader(tmp_path / "out" / "rosbag") as reader:
        topics = sorted(c.topic for c in reader.connections)
        assert topics == [f"/air{i}/joint_states" for i in range(len(plan.airs))]
        got = {topic: [] for topic in topics}
        for connection, stamp, raw in reader.messages():
            message = store.deserialize_cdr(raw, connection.msgtype)
            got[connection.topic].append((stamp, message))
    for i in range(len(plan.airs)):
        stamps = np.array([s for s, _ in got[f"/air{i}/joint_states"]]) * 1e-9
        np.testing.assert_allclose(stamps, times, atol=1e-9)
        first = got[f"/air{i}/joint_states"][0][1]
        assert list(first.name) == ["base_x", "base_y", "base_yaw", *plan.robot.joint_names]
        for t, row in enumerate(waypoint_of):
            if row[i] is not None:
                r = int(np.argmin(np.abs(times - plan.times[t])))
                np.testing.assert_allclose(
                    got[f"/air{i}/joint_states"][r][1].position[3:], plan.joints[t, i], atol=1e-9
                )


def test_the_viewer_plays_the_motion_transitions_and_all(patch_motion):
    from fpjax.viewer.scene_data import plan_pose_at

    _, _, plan, motions = patch_motion
    lift = next(p for p in motions[0].pieces if p.kind == "lift")
    t = 0.5 * (lift.t0 + lift.t1)  # mid-transition: the step poses say the AIR stands in its last pose
    bases, joints = plan_pose_at(plan, t, motions)
    np.testing.assert_array_equal(np.concatenate([bases[0], joints[0]]), lift.evaluate(np.array([t]))[0][0])
    held_bases, held_joints = plan_pose_at(plan, t)
    assert np.max(np.abs(joints[0] - held_joints[0])) > 0.05
    step = int(np.flatnonzero(np.array([row[0] is not None for row in plan.waypoints]))[3])
    bases, joints = plan_pose_at(plan, plan.times[step], motions)  # at a waypoint: the plan's own pose
    np.testing.assert_allclose(joints[0], plan.joints[step, 0], atol=1e-9)


def tracks_of(plan, part, motions):
    """roller_tracking of the motions, with the plan's visits and the part's waypoints and normals."""
    from fpjax.planning.motion import air_visits
    from fpjax.planning.motion_check import roller_tracking

    inst = part.instance
    waypoint_of, _ = resolve(plan, part)
    visits = [[(k, t) for k, t, _ in air] for air in air_visits(plan.times, plan.bases, plan.joints, waypoint_of, 2)]
    counts = inst.n_waypoints
    waypoints = [inst.waypoints[k, : counts[k]] for k in range(inst.n_paths)]
    normals = [inst.normals[k, : counts[k]] for k in range(inst.n_paths)]
    return roller_tracking(plan.robot, plan.base_z, motions, visits, waypoints, normals, 0.01)


@pytest.mark.parametrize("short", [0.02, 0.05])
def test_a_knot_whose_joint_is_held_at_its_limit_keeps_the_roller_on_its_point(robot, short):
    # A roller frame whose solution needs joint 2 `short` rad past its (tightened) upper limit: solved with
    # the orientation at full weight the centre misses by centimetres; the laying's knots then come again
    # with the orientation as a tie-break, and the centre (forward kinematics here) is on its point.
    import types

    from fpjax.planning.laying import POSITION_TOLERANCE, LayingPlanner

    q_star = np.array([0.3, -0.4, 1.2, 0.2, 0.8, -0.3])
    frame = transforms(robot, np.zeros(3), 0.0, q_star)[-1]
    lower, upper = robot.lower.copy(), robot.upper.copy()
    upper[1] = q_star[1] - short
    q0 = q_star.copy()
    q0[1] = upper[1]
    planner = LayingPlanner(robot)
    planner.robot = types.SimpleNamespace(lower=lower, upper=upper)  # what the knots are solved within
    strict = planner._solve(q0[None], np.eye(4)[None], frame[None, :3, 3], frame[None, :3, :3], lower, upper)
    q, (position, _) = planner._continued([q0], np.array([0]), [np.eye(4)], [frame[:3, 3]], [frame[:3, :3]])
    assert float(strict[1][0]) > 0.4 * short  # 10 and 25 mm
    got = transforms(robot, np.zeros(3), 0.0, q[0])[-1]
    assert np.linalg.norm(got[:3, 3] - frame[:3, 3]) == pytest.approx(position, abs=1e-12)
    assert position <= POSITION_TOLERANCE and q[0][1] == upper[1] and np.all(q[0] >= lower)


@pytest.fixture(scope="module")
def patch_tracks(patch_motion):
    """tracks_of the patch motion (as planned): computed once for the tests that read it."""
    part, _, plan, motions = patch_motion
    return tracks_of(plan, part, motions)


def test_the_roller_follows_the_tool_path_between_waypoints(patch_motion, patch_tracks, robot):
    # Against exact geometry: D between waypoints is r less the roller centre's distance from the part's
    # triangles (brute force over every triangle), within the mesh's own distance from the waypoints
    # (0.3 mm on the dome); across the tool-path the roller stays within micrometres of it.
    part, model, plan, motions = patch_motion
    tracks = patch_tracks
    triangles = model.surface.triangles
    for i, track in enumerate(tracks):
        assert len(track["time"]) > 100
        assert track["lateral"].max() < 2e-5
        lo, hi = plan.deformation
        assert lo <= track["deformation"].min() and track["deformation"].max() <= hi
        pick = np.linspace(0, len(track["time"]) - 1, 25).astype(int)
        pose = motions[i].evaluate(track["time"][pick])[0]
        for row, p in zip(pick, pose):
            centre = transforms(robot, p[:3], plan.base_z[i], p[3:])[-1][:3, 3]
            exact = robot.roller_radius - mesh_distance(centre, triangles)
            assert abs(track["deformation"][row] - exact) < 4e-4


def shifted_laying(plan, part, motions, air, robot, shift):
    """The motions with AIR `air`'s first laying's second segment moved: every knot inside it solved again
    with the roller centre moved by shift(frame S of the tool-path there) [3] m (tests.plan_edits.solve_frame:
    its own IK), the orientation kept. Returns (motions, the tool-path's index, the segment's times)."""
    from fpjax.planning.laying import Reference

    inst = part.instance
    pieces = list(motions[air].pieces)
    j = next(n for n, p in enumerate(pieces) if p.kind == "laying")
    lay = pieces[j]
    k = lay.path
    steps = [t for t in range(len(plan.times)) if (plan.waypoints[t][air] or "").startswith(inst.ids[k] + "/")]
    times = plan.times[steps]
    reference = Reference(times, inst.waypoints[k, : len(times)], inst.normals[k, : len(times)])
    inside = (lay.times > times[1] + 1e-9) & (lay.times < times[2] - 1e-9)
    poses = lay.poses.copy()
    centres = [transforms(robot, p[:3], plan.base_z[air], p[3:])[-1][:3, 3] for p in poses[inside]]
    _, frames = reference.frame(reference.project(np.array(centres), lay.times[inside]))
    for row, frame in zip(np.flatnonzero(inside), frames):
        target = transforms(robot, poses[row, :3], plan.base_z[air], poses[row, 3:])[-1].copy()
        target[:3, 3] += shift(frame)
        poses[row, 3:] = solve_frame(robot, poses[row, :3], plan.base_z[air], poses[row, 3:], target)
    pieces[j] = Laying(k, lay.times, poses, robot.lower, robot.upper)
    out = list(motions)
    out[air] = AirMotion(pieces, motions[air].rest)
    return out, k, (times[1], times[2])


@pytest.mark.parametrize(
    "name, shift, expected",
    [
        ("roller_lateral", lambda s: 1e-3 * s[:, 1], 1e-3),  # 1 mm across the tool-path (y_S)
        ("roller_deformation_min", lambda s: -0.025 * s[:, 2], None),  # 25 mm off the part (-z_S = n)
        ("roller_deformation_max", lambda s: 0.025 * s[:, 2], None),  # 25 mm into it
    ],
)
def test_a_roller_off_its_tool_path_between_waypoints_is_caught(
    patch_motion, patch_tracks, robot, name, shift, expected
):
    from fpjax.planning.motion_check import tracking_rows

    part, _, plan, motions = patch_motion
    labels = list(part.instance.ids)
    assert tracking_rows(patch_tracks, tuple(plan.deformation), labels)[1] == []
    bent, k, (t0, t1) = shifted_laying(plan, part, motions, 1, robot, shift)
    worst, rows = tracking_rows(tracks_of(plan, part, bent), tuple(plan.deformation), labels)
    mine = [r for r in rows if r["constraint"] == name and r["doing"] == f"laying {labels[k]}/1"]
    assert len(mine) == 1 and mine[0]["air"] == 1 and t0 < mine[0]["time"] < t1
    if expected is not None:  # at least the shift; the spline through the moved knots rings a little past it
        assert expected - 1e-5 <= mine[0]["value"] <= 1.2 * expected
    else:  # D moves by the shift, from where the plan had it
        lo, hi = plan.deformation
        assert (mine[0]["value"] < lo - 0.004) if name.endswith("min") else (mine[0]["value"] > hi + 0.004)
    # Nothing else moved: every other row is the same AIR's, on that tool-path (the spline through the
    # moved knots rings into the segments beside it).
    assert all(r["air"] == 1 and r["doing"].startswith(f"laying {labels[k]}/") for r in rows)


def test_joint_acceleration_limits_may_differ_per_joint(patch_motion, robot, tmp_path):
    # The check divides each joint's acceleration by its own limit: with joint 6 held to 0.2 rad/s^2 the
    # worst ratio is the largest of |a_j| / limit_j over the check's own samples, computed here directly.
    part, model, plan, motions = patch_motion
    limits = dataclasses.replace(plan.motion.limits, joint_acceleration=(2.0, 2.0, 2.0, 2.0, 2.0, 0.2))
    report = check_motion(robot, plan.base_z, motions, model, limits, list(part.instance.ids))
    per_joint = np.array(limits.joint_acceleration)
    ratio = max(np.max(np.abs(got[3][..., 3:]) / per_joint) for _, got in samples(motions, limits, robot, plan.base_z))
    assert report["worst"]["joint_acceleration"] == pytest.approx(ratio, rel=1e-12) and ratio > 1
    assert any(r["constraint"] == "joint_acceleration" for r in report["violations"])
    from fpjax.plan_file import load_plan, save_plan  # the plan file keeps them per joint

    save_plan(dataclasses.replace(plan, motion=dataclasses.replace(plan.motion, limits=limits)), tmp_path / "p.json")
    assert load_plan(tmp_path / "p.json").motion.limits == limits


def self_gap_along(robot, base_z, pose, knots, count=200) -> float:
    """m: the least clearance of the robot's self pairs along the straight moves through `knots` from
    `pose` [9] (one base pose), each sampled `count` times (sphere centres from forward kinematics, pair
    distances by hand)."""
    from fpjax.kinematics.transforms import planar_pose

    ends = np.array([pose] + [b for _, b in knots])
    f = np.linspace(0.0, 1.0, count)[None, :, None]
    q = (ends[:-1, None] + f * (ends[1:, None] - ends[:-1, None])).reshape(-1, 9)[:, 3:]
    root = np.array(planar_pose(pose[0], pose[1], pose[2], base_z))
    t = np.asarray(link_transforms(robot.chain, q, root))[:, robot.spheres.link]  # [K, S, 4, 4]
    centers = np.einsum("ksij,sj->ksi", t[..., :3, :3], robot.spheres.centers) + t[..., :3, 3]
    pairs, radii = robot.spheres.self_pairs, robot.spheres.radii
    gap = np.linalg.norm(centers[:, pairs[:, 0]] - centers[:, pairs[:, 1]], axis=-1) - radii[pairs].sum(axis=1)
    return float(gap.min())


# The UR-like arm on the dome patch's L1-P02 (AIR 0) as the planner once placed it, before it asked for a
# way off: its first and its last waypoint's poses [x, y, yaw, q1..q6] (base_z 0.3 m).
UR_L1_P02_FIRST = np.array([0.9833895263694562, 0.21129203705202657, 2.8839182750959402, -2.4558735090208628,
                            -1.2001980530237677, 1.458057097097534, -1.2241993158281792, 1.4494415746154679,
                            -1.3972909791567092])  # fmt: skip
UR_L1_P02_LAST = np.array([0.9833895263694562, 0.21129203705202657, 2.8839182750959402, -2.3481568925107186,
                           -1.352103246189559, 2.0699809357154226, -1.8093172457574997, 1.4195805481794133,
                           -1.2887163400905777])  # fmt: skip


def ur_patch_ways(dome_part):
    """(the patch's Part, its PartModel, a TransitionPlanner of the UR-like arm on it, the arm, L1-P02's
    index); base_z 0.3 m."""
    from pathlib import Path

    from fpjax.parts import Part
    from tests.instances import patch_instance

    part = Part(patch_instance(dome_part), dome_part[1], None)
    robot = load_robot(str(Path(__file__).parent / "robots" / "ur-like.urdf"))
    model = PartModel.of(part)
    ways = TransitionPlanner(robot, np.array([0.3, 0.3]), model.hull, model.surface)
    return part, model, ways, robot, list(part.instance.ids).index("L1-P02")


def test_a_way_off_a_tool_path_that_folds_the_arm_through_itself_is_not_taken(dome_part):
    # The UR-like arm at L1-P02's last waypoint: the first way off the tool-path (retract 5 cm and rise 25 cm
    # along the normal, then fold), clear of the part, passes the arm's spheres 4 cm into one another
    # (measured here from the spheres' centres). `leave` takes another, whose spheres keep apart.
    part, _, planner, robot, k = ur_patch_ways(dome_part)
    pose, normal = UR_L1_P02_LAST, part.instance.path_normals[k][-1]
    up = planner.offset(pose[3:], pose[2], DEFAULT_MOTION.stand_off * normal)
    high = planner.offset(up, pose[2], DEFAULT_MOTION.lift * normal)
    first = [
        (kind, np.concatenate([pose[:3], q])) for kind, q in (("retract", up), ("lift", high), ("lift", planner.carry))
    ]
    assert self_gap_along(robot, 0.3, pose, first) < -0.03
    taken, _ = planner.way_off(pose, normal, 0)
    assert self_gap_along(robot, 0.3, pose, taken) >= 0.0
    assert all(a == b and np.array_equal(p, q) for (a, p), (b, q) in zip(planner.leave(pose, normal, 0), taken))


def test_a_pose_with_no_clear_way_off_says_so(dome_part):
    # At L1-P02's first waypoint every way off (each stand-off, or the fold from where it lays) passes the
    # arm through the dome: way_off says so (the planner then places the tool-path elsewhere). The way it
    # returns, sampled: its deepest arm sphere (not the roller's, not the base's) by the surface model, then
    # measured by the exact point-to-triangle distance, more than 3 cm into the part.
    part, model, planner, robot, k = ur_patch_ways(dome_part)
    pose, normal = UR_L1_P02_FIRST, part.instance.path_normals[k][0]
    knots, clear = planner.way_off(pose, normal, 0)
    assert not clear
    ends = np.array([pose] + [b for _, b in knots])
    f = np.linspace(0.0, 1.0, 30)[None, :, None]
    poses = (ends[:-1, None] + f * (ends[1:, None] - ends[:-1, None])).reshape(-1, 9)
    names = np.array(robot.spheres.link_names)
    arm = (names != "base_top") & (names != "roller")
    centers = np.array([sphere_centers(robot, p[:3], 0.3, p[3:])[arm] for p in poses])  # [K, S', 3]
    radii = robot.spheres.radii[arm]
    deepest = np.unravel_index(
        np.argmin(model.surface.clearances(centers.reshape(-1, 3), np.tile(radii, len(poses)))), centers.shape[:2]
    )
    assert mesh_distance(centers[deepest], model.surface.triangles) - radii[deepest[1]] < -0.03


def test_a_layings_peaks_are_the_ones_the_motion_check_finds(patch_motion, robot):
    # LayingPlanner.peaks, one tool-path laid alone (what the planner asks of a placement in Exits.timed),
    # against the motion check of the whole plan: with the acceleration limit at the median of the patch's
    # layings' peaks, the check reports (stage2.fast_layings) every laying whose peak is over 1 and none of
    # the ones under it (1 % either side: the two sample differently).
    from fpjax.planning.laying import LayingPlanner
    from fpjax.planning.motion import air_visits
    from fpjax.planning.stage2 import fast_layings

    part, model, plan, _ = patch_motion
    inst = part.instance
    waypoint_of, _ = resolve(plan, part)
    visits = [
        (i, k, t, p)
        for i, v in enumerate(air_visits(plan.times, plan.bases, plan.joints, waypoint_of, 2))
        for k, t, p in v
    ]
    lay = LayingPlanner(robot, plan.motion.limits)
    base = {
        inst.ids[k]: lay.peaks(k, t, p, plan.base_z[i], inst.path_waypoints, inst.path_normals)[1]
        for i, k, t, p in visits
    }
    usual = plan.motion.limits.joint_acceleration
    assert isinstance(usual, float)  # one limit for every joint: peaks scale with it
    limits = dataclasses.replace(plan.motion.limits, joint_acceleration=float(np.median(list(base.values()))) * usual)
    tight = LayingPlanner(robot, limits)
    peaks = {
        inst.ids[k]: tight.peaks(k, t, p, plan.base_z[i], inst.path_waypoints, inst.path_normals)[1]
        for i, k, t, p in visits
    }
    slow = dataclasses.replace(plan, motion=plan_motion(plan, part, limits, model))
    found = fast_layings(validate_all(slow, part, "patch", model)["motion"]["violations"])
    over = {pid for pid, r in peaks.items() if r > 1.01}
    under = {pid for pid, r in peaks.items() if r < 0.99}
    assert over and under and over <= found and not (under & found)
