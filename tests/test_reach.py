"""The arm's reach (fpjax/kinematics/reach.py) against brute-force sampling and a hand-worked case, and
Stage 1's fixed-base constraint built from it."""

import dataclasses

import jax
import numpy as np
import pytest

from fpjax.instance import ToolPath, build_instance
from fpjax.kinematics.arm_ik import closed_form_solutions
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.reach import (
    REACH_FRACTION,
    ArmReach,
    arc_frames,
    beyond_every_base,
    fixed_base_reach,
    joint_reach,
    reachable_toolpaths,
    within_reach,
    wrist_range,
)
from fpjax.kinematics.robots import load_robot


def roller_frames(chain, q):
    """[..., 4, 4] the roller's frame for joints q [..., 6]: the package's forward kinematics, jitted (one
    program for all, instead of dispatching every operation of every pose)."""
    return np.asarray(_fk(chain, np.asarray(q, np.float64)))[..., -1, :, :]


_fk = jax.jit(link_transforms)


@pytest.fixture(scope="module")
def robot():
    return load_robot("fpjax-6dof", None)


def test_arm_lengths_from_the_urdf(robot):
    arm = ArmReach.of(robot)
    # docs/robot.md: shoulder 0.1 m above base_top, 0.7 m upper arm, 0.6 m forearm, 0.34 m wrist to roller;
    # the elbow's +-105 deg limit folds it to sqrt(0.7^2 + 0.6^2 - 2 0.7 0.6 cos 75 deg).
    np.testing.assert_allclose(arm.shoulder, [0, 0, 0.1], atol=1e-12)
    np.testing.assert_allclose([arm.upper, arm.forearm, arm.tool, arm.farthest], [0.7, 0.6, 0.34, 1.3], atol=1e-12)
    assert arm.nearest == pytest.approx(
        np.sqrt(0.85 - 0.84 * np.cos(np.radians(75))), abs=1e-9
    )  # the URDF's limit is 105 deg to 10 digits
    np.testing.assert_allclose(np.degrees(arm.joint_upper), [180, 110, 105, 175, 102, 175], atol=1e-8)
    np.testing.assert_allclose(arm.joint_lower, -arm.joint_upper)


def test_wrist_range_equals_brute_force_over_the_arc():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(50, 3))
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d = rng.normal(size=(50, 3))
    d -= np.sum(d * n, axis=1, keepdims=True) * n
    w = rng.uniform(-1, 1, size=(50, 3))
    shoulder = rng.uniform(-1, 1, size=(50, 3))
    frames = arc_frames(w, n, d, 0.05)
    near, far = wrist_range(shoulder, frames, 0.34, np.radians(45))
    # Brute force: rotate -n about y_R = n x d by every pitch, the wrist 0.34 m back along z_R.
    y = np.cross(n, d)
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    dist = []
    for phi in np.radians(np.linspace(-45, 45, 20001)):
        z = -n * np.cos(phi) + np.cross(y, -n) * np.sin(phi)
        dist.append(np.linalg.norm(w + 0.05 * n - 0.34 * z - shoulder, axis=1))
    dist = np.array(dist)
    np.testing.assert_allclose(near, dist.min(axis=0), atol=1e-8)
    np.testing.assert_allclose(far, dist.max(axis=0), atol=1e-8)


def _line(x):
    """One tool-path on the floor at distance x from the origin, laid along +y, normal up."""
    w = np.array([[x, -0.05, 0.0], [x, 0.0, 0.0], [x, 0.05, 0.0]])
    return ToolPath(f"x{x}", w, np.tile([0.0, 0.0, 1.0], (3, 1)), prerequisites=())


def test_reach_of_a_line_on_the_floor_hand_worked(robot):
    # Base top at the origin, shoulder at z = 0.1. The roller's centre is 0.05 m above the line; pitching
    # about the roller's axis (x) swings the wrist, 0.34 m from it, in the y-z plane. The nearest point of
    # that arc to the shoulder is the upright wrist at (x, 0, 0.39) at the middle waypoint: reachable while
    # sqrt(x^2 + 0.29^2) <= 0.97 * 1.3 m.
    far_limit = np.sqrt((REACH_FRACTION * 1.3) ** 2 - 0.29**2)
    inst = build_instance("lines", [[_line(far_limit - 0.01), _line(far_limit + 0.01)]])
    got = reachable_toolpaths(inst, robot, [(0.0, 0.0, 0.0)])
    assert got.tolist() == [[True, False]]


def test_fixed_base_mask_leaves_tool_paths_nobody_reaches_open(robot):
    inst = build_instance("lines", [[_line(1.0), _line(-1.0), _line(5.0)]])
    mask, nobody = fixed_base_reach(inst, robot, [(0.0, 0.0, 0.0), (-0.2, 0.0, 0.0)])
    assert nobody == ["x5.0"]
    # Base 1 reaches both lines (1.04 m to the upright wrist), base 2 too (1.23 m and 0.85 m: between
    # 0.795 / 0.97 and 0.97 x 1.3). Moved to x = -0.4, base 2 is 1.43 m from one line (too far) and
    # 0.6 m from the other: the wrist arc comes no farther than 0.67 m from its shoulder (too near).
    assert mask.tolist() == [[True, True, True], [True, True, True]]
    mask, _ = fixed_base_reach(inst, robot, [(0.0, 0.0, 0.0), (-0.4, 0.0, 0.0)])
    assert mask.tolist() == [[True, True, True], [False, False, True]]


def test_joint_reach_accepts_every_pose_forward_kinematics_reaches(robot):
    # Random joints within their limits; the roller's frame from FK; a waypoint whose normal is -z_R turned
    # back about y_R by one of the sampled pitches. Those joints lay it, so the test must say reachable.
    chain, arm = robot.chain, ArmReach.of(robot)
    rng = np.random.default_rng(1)
    q = rng.uniform(np.array(chain.dof_lower), np.array(chain.dof_upper), size=(200, chain.dof))
    roller = roller_frames(chain, q)
    pitches = np.linspace(-np.radians(45), np.radians(45), 91)
    phi = pitches[rng.integers(0, len(pitches), len(q))][:, None]
    y, minus_z, centre = roller[:, :3, 1], -roller[:, :3, 2], roller[:, :3, 3]
    n = np.cos(phi) * minus_z - np.sin(phi) * np.cross(y, minus_z)
    frames = np.stack([centre, n, np.cross(y, n)], axis=1)  # -z_R = cos(phi) n + sin(phi) e
    got = [joint_reach(arm, arm.shoulder, frames[i : i + 1], np.radians(45))[0, 0] for i in range(len(q))]
    assert all(got)


def test_joint_reach_rejects_pressing_down_on_a_table_above_the_head_hand_worked(robot):
    # The roller's centre 1.0 m straight above the shoulder on a face pointing up: the wrist is at least
    # 1.24 m above the shoulder (within the 1.3 m stretch: the annulus test passes), the elbow at most
    # 0.7 m, so the forearm points up (f_z >= 0.54 / 0.6 = 0.9) while the tool points down within 45 deg:
    # f . t <= -0.9 cos 45 + sqrt(1 - 0.81) sin 45 = -0.33 < cos 102 deg. Joint 5 cannot bend that far.
    arm = ArmReach.of(robot)
    frames = arc_frames([[0.0, 0.0, 1.1 - 0.05]], [[0.0, 0.0, 1.0]], [[0.0, 1.0, 0.0]], 0.05)
    assert within_reach(arm, (0.0, 0.0, 0.0), 0.0, frames, np.radians(45))
    assert not joint_reach(arm, arm.shoulder, frames, np.radians(45))[0, 0]
    # A wrist that bends all the way round would reach it: the wrist's limit is what rules it out.
    loose = dataclasses.replace(arm, joint_lower=arm.joint_lower.copy(), joint_upper=arm.joint_upper.copy())
    loose.joint_lower[4], loose.joint_upper[4] = -np.pi, np.pi
    assert joint_reach(loose, arm.shoulder, frames, np.radians(45))[0, 0]


def test_closed_form_ik_recovers_the_joints_and_its_solutions_lay_the_roller(robot):
    # Frames from FK of random joints (as above). Among the 16 solutions is the configuration that made
    # the frame, and every solution puts the roller's centre and approach where the frame says.
    chain, arm = robot.chain, ArmReach.of(robot)
    rng = np.random.default_rng(2)
    q = rng.uniform(np.array(chain.dof_lower), np.array(chain.dof_upper), size=(40, chain.dof))
    roller = roller_frames(chain, q)
    phi = rng.uniform(-np.radians(45), np.radians(45), size=(len(q), 1))
    y, minus_z, centre = roller[:, :3, 1], -roller[:, :3, 2], roller[:, :3, 3]
    n = np.cos(phi) * minus_z - np.sin(phi) * np.cross(y, minus_z)
    frames = np.stack([centre, n, np.cross(y, n)], axis=1)
    for i in range(len(q)):
        sols, _ = closed_form_solutions(arm, frames[i], phi[i])
        sols = sols.reshape(-1, chain.dof)
        gap = np.abs(np.angle(np.exp(1j * (sols - q[i])))).max(axis=1)
        assert gap.min() < 1e-6
        for t in roller_frames(chain, sols):
            np.testing.assert_allclose(t[:3, 3], centre[i], atol=1e-9)
            np.testing.assert_allclose(t[:3, 2], -minus_z[i], atol=1e-9)
            assert abs(t[:3, 1] @ y[i]) == pytest.approx(1.0, abs=1e-9)


def test_beyond_every_base_matches_the_sampled_arcs_heights(robot):
    # Reference: the arc's height sampled finely in phi; a tool-path is beyond every base exactly when
    # some arc's nearest height to the shoulder exceeds the stretch (sampling can only overestimate it).
    arm = ArmReach.of(robot)
    rng = np.random.default_rng(5)
    pitch = np.radians(45)
    phis = np.linspace(-pitch, pitch, 20001)
    shoulder_z = 0.3 + arm.shoulder[2]
    for _ in range(200):
        n = rng.normal(size=3)
        n /= np.linalg.norm(n)
        d = np.cross(n, rng.normal(size=3))
        centre = [0.0, 0.0, shoulder_z + rng.uniform(-2.2, 2.2)]
        frames = arc_frames([centre], [n], [d / np.linalg.norm(d)], 0.0)
        heights = frames[0, 0, 2] + arm.tool * (np.cos(phis) * frames[0, 1, 2] + np.sin(phis) * frames[0, 2, 2])
        gap = np.maximum(np.maximum(heights.min() - shoulder_z, shoulder_z - heights.max()), 0.0)
        if abs(gap - arm.farthest) > 1e-6:  # away from the boundary, where sampling decides
            assert beyond_every_base(arm, 0.3, frames, pitch) == (gap > arm.farthest)
    # Hand-worked: a waypoint 3 m above the shoulder on an upward face: the wrist is 3 + 0.34 cos(phi) m up.
    frames = arc_frames([[5.0, 1.0, shoulder_z + 3.0]], [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]], 0.0)
    assert beyond_every_base(arm, 0.3, frames, pitch)
    frames = arc_frames([[5.0, 1.0, shoulder_z + 1.0]], [[0.0, 0.0, 1.0]], [[1.0, 0.0, 0.0]], 0.0)
    assert not beyond_every_base(arm, 0.3, frames, pitch)
