"""Forward kinematics against an independent numpy DH product, finite differences, and known poses."""

import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.errors import InputError
from fpjax.kinematics.chain import DHRow, freeze, from_dh, with_mobile_base
from fpjax.kinematics.fk import frames, link_transforms, position_jacobian, roller_frame
from fpjax.kinematics.robots import load_robot
from fpjax.kinematics.transforms import matrix_rpy, planar_pose, rpy_matrix
from fpjax.kinematics.urdf import parse_urdf

# The fpjax-6dof arm as a standard DH table, worked out by hand from its URDF (docs/robot.md):
# (a, alpha, d, theta offset); the roller is 0.24 m beyond the flange along its z.
DH = [
    (0.0, -np.pi / 2, 0.10, 0.0),
    (0.70, 0.0, 0.0, -np.pi / 2),
    (0.0, np.pi / 2, 0.0, np.pi / 2),
    (0.0, -np.pi / 2, 0.60, 0.0),
    (0.0, np.pi / 2, 0.0, 0.0),
    (0.0, 0.0, 0.10, 0.0),
]
TOOL_Z = 0.24
LIMITS_DEG = [180, 110, 105, 175, 102, 175]


def dh_matrix(a, alpha, d, theta):
    ct, st, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1]])


def numpy_roller(q):
    t = np.eye(4)
    for (a, alpha, d, offset), qi in zip(DH, q):
        t = t @ dh_matrix(a, alpha, d, qi + offset)
    tool = np.eye(4)
    tool[2, 3] = TOOL_Z
    return t @ tool


@pytest.fixture(scope="module")
def robot():
    return load_robot("fpjax-6dof")


def random_q(robot, count, seed=0):
    return np.random.default_rng(seed).uniform(robot.lower, robot.upper, size=(count, 6))


def test_urdf_chain_matches_numpy_dh_product(robot):
    q = random_q(robot, 200)
    ours = np.asarray(roller_frame(robot.chain, q))
    ref = np.stack([numpy_roller(qi) for qi in q])
    assert ours.shape == (200, 4, 4)
    assert np.abs(ours - ref).max() < 1e-12


def test_dh_builder_agrees_with_urdf(robot):
    rows = [DHRow(a, alpha, d, off) for a, alpha, d, off in DH]
    tool = np.eye(4)
    tool[2, 3] = TOOL_Z
    dh_chain = from_dh(rows, tool=tool)
    q = random_q(robot, 50, seed=1)
    assert dh_chain.dof == 6
    assert np.abs(np.asarray(roller_frame(dh_chain, q)) - np.asarray(roller_frame(robot.chain, q))).max() < 1e-12


def test_prismatic_dh_row():
    chain = from_dh([DHRow(0.1, 0.0, 0.2, 0.0, joint_type="prismatic", lower=0.0, upper=1.0)])
    t = np.asarray(roller_frame(chain, np.array([0.3])))
    assert np.allclose(t[:3, 3], [0.1, 0.0, 0.5])


def test_upright_rest_pose(robot):
    f = frames(robot.chain, np.zeros(6))
    assert np.allclose(f["p_world_roller"], [0.0, 0.0, 1.74], atol=1e-12)
    assert np.allclose(f["approach"], [0.0, 0.0, 1.0])
    assert np.allclose(f["roller_axis"], [0.0, 1.0, 0.0])
    assert np.allclose(np.asarray(f["T_world_flange"])[:3, 3], [0.0, 0.0, 1.50])
    assert robot.chain.link_names[robot.chain.flange] == "link_6"


def test_built_in_robot_sizes_and_limits(robot):
    assert robot.joint_names == tuple(f"joint_{i}" for i in range(1, 7))
    assert np.allclose(np.degrees(robot.upper), LIMITS_DEG)
    assert np.allclose(np.degrees(robot.lower), [-d for d in LIMITS_DEG])
    assert (robot.roller_radius, robot.roller_length) == (0.05, 0.1)
    assert robot.base_size == (0.4, 0.4, 0.3)


def test_batch_axes(robot):
    q = random_q(robot, 10).reshape(2, 5, 6)
    t = link_transforms(robot.chain, q)
    assert t.shape == (2, 5, 9, 4, 4)
    assert np.allclose(np.asarray(t[1, 3, -1]), numpy_roller(q[1, 3]))


def test_position_jacobian_matches_finite_differences(robot):
    q = random_q(robot, 4, seed=2)
    jac = np.asarray(position_jacobian(robot.chain, q))
    assert jac.shape == (4, 3, 6)
    h = 1e-6
    for b in range(4):
        for k in range(6):
            dq = np.zeros(6)
            dq[k] = h
            fd = (numpy_roller(q[b] + dq)[:3, 3] - numpy_roller(q[b] - dq)[:3, 3]) / (2 * h)
            assert np.abs(jac[b, :, k] - fd).max() < 1e-8


def test_mobile_base_is_a_planar_pose_times_the_arm(robot):
    mobile = with_mobile_base(robot.chain, base_z=0.3)
    assert mobile.dof_names[:3] == ("base_x", "base_y", "base_yaw")
    assert mobile.link_names[3] == "base_top"
    q = random_q(robot, 20, seed=3)
    base = np.random.default_rng(4).uniform([-2, -2, -np.pi], [2, 2, np.pi], size=(20, 3))
    ours = np.asarray(roller_frame(mobile, np.concatenate([base, q], axis=1)))
    root = np.asarray(planar_pose(base[:, 0], base[:, 1], base[:, 2], 0.3))
    assert np.abs(ours - root @ np.stack([numpy_roller(qi) for qi in q])).max() < 1e-12
    # A fixed base: the same chain with the base joints frozen.
    fixed = freeze(mobile, {"base_x": base[0, 0], "base_y": base[0, 1], "base_yaw": base[0, 2]})
    assert fixed.dof == 6
    assert np.abs(np.asarray(roller_frame(fixed, q[0])) - ours[0]).max() < 1e-12


def test_rpy_round_trip():
    for rpy in [(0.1, -0.4, 2.0), (-2.5, 1.2, -0.3)]:
        assert np.allclose(matrix_rpy(rpy_matrix(*rpy)), rpy)


TWO_LINK = """<robot name="slider">
  <link name="base_top"/><link name="carriage"/><link name="roller">
    <collision><origin rpy="1.5707963268 0 0"/><geometry><cylinder radius="0.04" length="0.08"/></geometry></collision>
  </link>
  <joint name="slide" type="prismatic"><parent link="base_top"/><child link="carriage"/>
    <origin xyz="0 0 0.5" rpy="0 0 1.5707963268"/><axis xyz="1 0 0"/><limit lower="0" upper="0.4"/></joint>
  <joint name="tool" type="fixed"><parent link="carriage"/><child link="roller"/><origin xyz="0 0 0.1"/></joint>
</robot>"""


def test_urdf_prismatic_and_fixed_joints():
    model = parse_urdf(TWO_LINK, "slider.urdf")
    assert model.chain.joint_types == ("prismatic", "fixed")
    t = np.asarray(roller_frame(model.chain, np.array([0.3])))
    # The slide's x axis is turned 90 deg about z: it moves along world y.
    assert np.allclose(t[:3, 3], [0.0, 0.3, 0.6])


@pytest.mark.parametrize(
    "edit, message",
    [
        (
            ('<link name="roller">', '<link name="rollr">'),
            "slider.urdf: link 'roller': not found (links: base_top, carriage, rollr)",
        ),
        (
            ('type="prismatic"', 'type="planar"'),
            "slider.urdf: joint 'slide'.type: unsupported (known: revolute, continuous, prismatic, fixed): \"planar\"",
        ),
        (
            ('lower="0" upper="0.4"', 'lower="0.5" upper="0.4"'),
            "slider.urdf: joint 'slide'.limit: lower above upper: [0.5, 0.4]",
        ),
        (
            ('<limit lower="0" upper="0.4"/>', ""),
            "slider.urdf: joint 'slide': a prismatic joint needs <limit lower=... upper=...>",
        ),
        (('xyz="0 0 0.5"', 'xyz="0 0 x"'), "slider.urdf: joint 'slide'.origin.xyz: expected numbers: \"0 0 x\""),
        (
            ('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>'),
            "slider.urdf: joint 'slide'.axis.xyz: zero axis: [0.0, 0.0, 0.0]",
        ),
        (("<robot", "<robo"), "slider.urdf: invalid XML"),
    ],
)
def test_urdf_errors_name_file_and_element(edit, message):
    with pytest.raises(InputError) as err:
        parse_urdf(TWO_LINK.replace(*edit), "slider.urdf")
    assert str(err.value).startswith(message)
