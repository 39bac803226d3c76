"""Arms other than fpjax-6dof (tests/robots/): a KUKA-like arm (fpjax-6dof with joint 2 0.15 m off joint
1's axis) and a UR-like arm (an offset wrist). Their inverse kinematics (kinematics/ik.py: numerical, as
the closed form does not fit them) against forward kinematics, their reach bounds against poses forward
kinematics reaches, and the dome patch planned with each, validated independently."""

from pathlib import Path

import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.cli import main
from fpjax.errors import InputError
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.ik import closed_form_fits, roller_solutions
from fpjax.kinematics.reach import NUMERICAL_PITCHES, ArmReach, beyond_every_base, joint_reach, within_reach
from fpjax.kinematics.robots import load_robot

ROBOTS = Path(__file__).parent / "robots"
ARMS = ["kuka-like", "ur-like"]


@pytest.fixture(scope="module", params=ARMS)
def arm(request):
    robot = load_robot(str(ROBOTS / f"{request.param}.urdf"))
    return request.param, robot, ArmReach.of(robot)


def fk_frames(chain, q):
    """(roller frames [B, 4, 4], arc frames [B, 3, 3] at pitch 0: centre, n = -z_R, e = y_R x n)."""
    roller = np.asarray(link_transforms(chain, q))[..., -1, :, :]
    centre, y, n = roller[..., :3, 3], roller[..., :3, 1], -roller[..., :3, 2]
    return roller, np.stack([centre, n, np.cross(y, n)], axis=-2)


def random_joints(chain, count, seed):
    rng = np.random.default_rng(seed)
    return rng.uniform(np.maximum(chain.dof_lower, -np.pi), np.minimum(chain.dof_upper, np.pi), (count, chain.dof))


def test_the_closed_form_fits_the_built_in_arm_only(arm):
    assert closed_form_fits(ArmReach.of(load_robot()))
    name, _, reach = arm
    assert not reach.closed_form and not closed_form_fits(reach), name


def test_arm_geometry_from_the_urdf(arm):
    name, _, reach = arm
    if name == "kuka-like":  # fpjax-6dof's links, the shoulder 0.15 m out along x: a spherical wrist
        np.testing.assert_allclose(reach.shoulder, [0.15, 0.0, 0.1], atol=1e-12)
        np.testing.assert_allclose([reach.offset, reach.tool, reach.farthest], [0.15, 0.34, 1.3], atol=1e-12)
        np.testing.assert_allclose(reach.axis_point, [0.0, 0.0, 0.1], atol=1e-12)
        assert reach.wrist_link == 5
    else:  # no spherical wrist: the wrist is the roller's centre; its links end to end bound the stretch
        np.testing.assert_allclose(reach.shoulder, [0.0, 0.13, 0.1], atol=1e-12)
        assert reach.tool == 0.0 and reach.nearest == 0.0 and reach.wrist_link == 8
        # 0.7 and 0.6 m (with 0.1 m sideways), 0.1 + 0.1 m across the wrist, 0.05 + 0.22 m to the roller.
        expected = np.hypot(0.7, 0.1) + 0.6 + 0.1 + 0.1 + 0.27
        assert reach.farthest == pytest.approx(expected, abs=1e-12)


def test_the_solvers_jacobian_matches_finite_differences(arm):
    from fpjax.kinematics.ik import _residual_and_jacobian

    name, robot, _ = arm
    rng = np.random.default_rng(6)
    for q in random_joints(robot.chain, 5, seed=6):
        target = tuple(rng.normal(size=3) for _ in range(3))
        _, jac = _residual_and_jacobian(robot.chain, q, target)
        h, fd = 1e-6, np.zeros((7, 6))
        for j in range(6):
            dq = np.eye(6)[j] * h
            plus = np.asarray(_residual_and_jacobian(robot.chain, q + dq, target)[0])
            minus = np.asarray(_residual_and_jacobian(robot.chain, q - dq, target)[0])
            fd[:, j] = (plus - minus) / (2 * h)
        np.testing.assert_allclose(np.asarray(jac), fd, atol=1e-8, err_msg=name)


def test_numerical_ik_lays_the_roller_exactly_on_every_reachable_frame(arm):
    # Frames from forward kinematics of random joints: each has a solution, so some lane must converge,
    # and every converged lane must lay the roller there (centre, approach, the roller's axis either way).
    name, robot, reach = arm
    q = random_joints(robot.chain, 40, seed=3)
    roller, frames = fk_frames(robot.chain, q)
    pitches = np.radians(np.linspace(-45.0, 45.0, NUMERICAL_PITCHES))  # joint_reach's: one compiled solver
    sols, distance = roller_solutions(reach, frames[:, None], pitches)  # [40, 1, P, S, 6]
    sols, distance = sols[:, :, [NUMERICAL_PITCHES // 2]], distance[:, :, [NUMERICAL_PITCHES // 2]]  # pitch 0
    solved = ~np.isnan(sols[..., 0])
    assert sols.shape[-2] == 32 and solved.reshape(40, -1).any(axis=1).all(), name
    got = np.asarray(link_transforms(robot.chain, np.where(solved[..., None], sols, 0.0)))[..., -1, :, :]
    got, want = got[solved], np.broadcast_to(roller[:, None, None, None], got.shape)[solved]
    assert np.abs(got[:, :3, 3] - want[:, :3, 3]).max() < 1e-6
    assert np.abs(got[:, :3, 2] - want[:, :3, 2]).max() < 1e-6
    assert np.abs(np.abs(np.sum(got[:, :3, 1] * want[:, :3, 1], axis=-1)) - 1.0).max() < 1e-9
    # The wrist's distance from the shoulder never exceeds the links' lengths end to end.
    assert np.max(distance[solved]) <= reach.farthest + 1e-9


def test_a_lane_follows_one_branch_along_a_tool_path(arm):
    # Frames from a smooth joint path (1 degree a waypoint on every joint): the lane that starts on the
    # path's first configuration stays on it at every waypoint, never jumping to another branch.
    name, robot, reach = arm
    start = random_joints(robot.chain, 1, seed=4)[0] * 0.6
    q = start + np.radians(1.0) * np.arange(12)[:, None] * np.array([1, -1, 1, 1, -1, 1])
    _, frames = fk_frames(robot.chain, q)
    sols, _ = roller_solutions(reach, frames, np.zeros(1))  # [12, 1, S, 6]
    gap = np.abs(np.angle(np.exp(1j * (sols[:, 0] - q[:, None])))).max(axis=-1)  # [12, S], NaN unsolved
    lanes = np.flatnonzero(np.nan_to_num(gap[0], nan=1.0) < 1e-6)
    assert len(lanes) > 0, name
    assert np.nanmax(gap[:, lanes], initial=0.0) < 1e-6 and not np.isnan(gap[:, lanes]).any(), name


def test_the_reach_bounds_accept_every_pose_forward_kinematics_reaches(arm):
    # Certain bounds: a base from which forward kinematics reached the roller's pose is never called out of
    # reach, the shoulder being off joint 1's axis included; and joint_reach finds joints for it.
    name, robot, reach = arm
    q = random_joints(robot.chain, 40, seed=5)
    _, frames = fk_frames(robot.chain, q)
    pitch = np.radians(45.0)
    assert all(within_reach(reach, (0.0, 0.0, 0.0), 0.0, frames[i : i + 1], pitch) for i in range(len(q))), name
    assert not any(beyond_every_base(reach, 0.0, frames[i : i + 1], pitch) for i in range(len(q))), name
    # joint_reach is a planning margin, not a certainty: the multi-start may miss the one branch within
    # the joint limits of a pose near them. 40 one-waypoint tool-paths, pitch 0 among those sampled:
    got = joint_reach(reach, reach.shoulder, frames[:, None], pitch)
    assert got.shape == (1, 40, 1) and got.mean() >= 0.9, (name, got.mean())


def test_the_robot_command_says_how_the_arm_is_reached(arm):
    from fpjax.robot_cli import reach_line

    name, robot, _ = arm
    expected = {
        "kuka-like": "reach: a spherical wrist, the roller's centre 0.340 m beyond it; stretch 1.300 m, fold 0.795 m "
        "from the shoulder, 0.150 m off joint 1's axis; inverse kinematics: numerical (32-lane multi-start)",
        "ur-like": "reach: no spherical wrist (measured to the roller's centre); stretch 1.777 m from the shoulder, "
        "0.130 m off joint 1's axis; inverse kinematics: numerical (32-lane multi-start)",
    }
    assert reach_line(robot) == expected[name]


def test_an_arm_not_of_six_revolute_joints_is_refused_in_one_line(tmp_path, capsys):
    urdf = (ROBOTS / "kuka-like.urdf").read_text()
    five = tmp_path / "five.urdf"
    five.write_text(urdf.replace('<joint name="joint_6" type="revolute">', '<joint name="joint_6" type="fixed">'))
    (tmp_path / "five.spheres.yml").write_text((ROBOTS / "kuka-like.spheres.yml").read_text())
    with pytest.raises(InputError) as err:
        load_robot(str(five))
    assert str(err.value) == (
        f"{five}: joints from 'base_top' to 'roller': fpjax plans arms of 6 revolute joints (a serial 6R arm), "
        'got: "joint_1 (revolute), joint_2 (revolute), joint_3 (revolute), joint_4 (revolute), joint_5 (revolute)"'
    )
    assert main(["robot", str(five), "-o", str(tmp_path / "five.png")]) == 2
    assert capsys.readouterr().err == f"fpjax: {err.value}\n"


def test_pruned_branches_lay_the_roller_and_are_distinct(arm):
    # What the batched path check solves for an arm without the closed form: frames of a smooth joint path
    # (the lane test's) at three pitches, the multi-start pruned to 8 branches. Every converged lane lays
    # the roller on its frame, every waypoint has one, and no two branches are the same solution.
    import jax

    from fpjax.kinematics.ik import numerical_branches

    name, robot, reach = arm
    start = random_joints(robot.chain, 1, seed=4)[0] * 0.6
    q = start + np.radians(1.0) * np.arange(6)[:, None] * np.array([1, -1, 1, 1, -1, 1])
    roller, frames = fk_frames(robot.chain, q)
    pitches = np.radians([-20.0, 0.0, 20.0])
    sols = np.asarray(jax.jit(lambda f: numerical_branches(reach, f, pitches, 8))(frames[None]))[0]
    assert sols.shape == (6, 3, 8, 6)
    solved = ~np.isnan(sols[..., 0])  # [M, P, lanes]
    assert solved[:, 1].any(axis=-1).all(), name  # pitch 0: the path's own poses exist at every waypoint
    got = np.asarray(link_transforms(robot.chain, np.where(solved[..., None], sols, 0.0)))[..., -1, :, :]
    centre = np.broadcast_to(roller[:, None, None, :3, 3], got.shape[:-2] + (3,))
    assert np.abs(got[..., :3, 3] - centre)[solved].max() < 1e-6
    first = sols[0, 1][solved[0, 1]]  # the branches at the first waypoint's middle pitch
    gaps = np.abs(np.angle(np.exp(1j * (first[:, None] - first[None])))).max(axis=-1)
    assert len(first) >= 2 and gaps[~np.eye(len(first), dtype=bool)].min() > 1e-4, name


@pytest.mark.parametrize("name", ["fpjax-6dof", *ARMS])
def test_the_wrist_side_is_the_sine_of_joint_5(name):
    # validate.wrist_side, (a4 x a6) . a5 of the wrist joints' world axes: on these three arms (axes 4 and 6
    # parallel where q5 = 0, axis 5 across both) it is sin q5, whatever the base pose and the other joints.
    from fpjax.planning.validate import wrist_side

    robot = load_robot(name if name == "fpjax-6dof" else str(ROBOTS / f"{name}.urdf"))
    q = random_joints(robot.chain, 64, seed=5)
    bases = np.random.default_rng(6).uniform([-2.0, -2.0, -np.pi], [2.0, 2.0, np.pi], (64, 3))
    np.testing.assert_allclose(wrist_side(robot.chain, q, bases, 0.3), np.sin(q[:, 4]), atol=1e-12)


@pytest.mark.xdist_group("patch_plan")  # the UR-like patch plan (conftest.py) is shared with test_planner.py
def test_the_patch_is_planned_completely_with_an_offset_wrist(ur_patch_plan):
    # The UR-like arm, every seed and reach test numerical: the whole patch and the motion between its
    # tool-paths, every constraint holding. Each tool-path is laid on one side of the wrist's singularity
    # (a UR's wrist flips there) with a clear way onto it and off it, as the planner asks of a placement.
    from fpjax.planning.motion import DEFAULT_MOTION, air_visits
    from fpjax.planning.planner import layable
    from fpjax.planning.transitions import TransitionPlanner
    from fpjax.planning.validate import PartModel, resolve

    part, planner, _, result, plan = ur_patch_plan
    assert result.failures == []
    report = plan.report
    assert report["feasible"], report["violations"][:5]
    assert report["motion"]["feasible"] and report["worst"]["position_error"] <= 1e-4
    model = PartModel.of(part)
    ways = TransitionPlanner(plan.robot, plan.base_z, model.hull, model.surface, DEFAULT_MOTION)
    waypoint_of, _ = resolve(plan, part)
    normals, laid = part.instance.path_normals, 0
    for i, visits in enumerate(air_visits(plan.times, plan.bases, plan.joints, waypoint_of, 2)):
        for k, _, poses in visits:
            xs = np.concatenate([poses, np.zeros((len(poses), 1))], axis=1)
            cap = planner.config.check.max_step * planner.config.limits.joint_cap
            assert layable(xs, plan.robot.chain, plan.base_z[i], cap), part.instance.ids[k]
            assert ways.way_off(poses[0], normals[k][0], i)[1] and ways.way_off(poses[-1], normals[k][-1], i)[1]
            laid += 1
    assert laid == part.instance.n_paths


@pytest.mark.xdist_group("patch_plan")
def test_the_batched_check_of_an_offset_wrist_calls_only_feasible_chains_complete(dome_part):
    # PathCheckConfig.numerical: the UR-like arm's candidates checked in batch by its numerical branches.
    # Every chain called complete from a ring of bases around a tool-path of the patch is feasible by the
    # validator, and its cost is the chain's largest joint change.
    from fpjax.parts import Part
    from fpjax.planning.base import complete_chains, ring_guesses
    from fpjax.planning.candidates import PathCheckConfig
    from fpjax.planning.config import PlannerConfig
    from fpjax.planning.planner import Planner
    from tests.instances import patch_instance, validate_chain

    inst = patch_instance(dome_part)
    part = Part(inst, dome_part[1], None)
    robot = load_robot(str(ROBOTS / "ur-like.urdf"))
    config = PlannerConfig(check=PathCheckConfig(numerical=True))
    planner = Planner(inst, part.mesh, robot, config)
    assert Planner(inst, part.mesh, robot).checker is None  # by default, the serial search alone
    w, nm, d = planner.path_arrays(2)
    bases = np.array(ring_guesses(planner.problem.scene.part_points[:, :2].mean(axis=0), w.mean(axis=0))[:8])
    params = planner.solver.params(w[0], nm[0], d[0], np.zeros(6), bases[0], float(robot.base_size[2]), None)
    got = planner.checker(bases, np.zeros(6), w, nm, d, params)
    done = complete_chains(got)
    assert done.sum() >= 1
    for i in np.flatnonzero(done):
        joints = got.x[i, :, 3:9]
        chain = validate_chain(part, planner, bases[i], joints, 2)
        assert chain.feasible and chain.worst["position_error"] <= 1e-9, chain.violations[:3]
        largest = np.max(np.abs(np.diff(joints, axis=0))) / planner.problem.limits.joint_cap
        assert got.cost[i] == pytest.approx(largest, abs=1e-12)
