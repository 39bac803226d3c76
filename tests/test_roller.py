"""The roller geometry of MODEL.md (Eq. 18-21) on hand-worked poses."""

import numpy as np
import pytest

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.kinematics.roller import laying_directions, roller_contact
from fpjax.kinematics.transforms import rpy_matrix, transform

R = 0.05


def down_frame(p_com, pitch=0.0, yaw=0.0, roll=0.0):
    """A roller over the floor z = 0 laying along +x: approach -z, axis +y, then turned by pitch about
    the roller's axis, yaw about the normal and roll about the laying direction (world axes)."""
    base = np.column_stack([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]])  # right-handed: x_R = y_R x z_R
    turn = rpy_matrix(roll, 0.0, 0.0) @ rpy_matrix(0.0, 0.0, yaw) @ rpy_matrix(0.0, pitch, 0.0)
    return transform(turn @ base, p_com)


ORIGIN = np.zeros(3)
N = np.array([0.0, 0.0, 1.0])
X_S = np.array([1.0, 0.0, 0.0])


def test_straight_down_with_deformation():
    d = 0.01
    c = roller_contact(down_frame([0.0, 0.0, R - d]), ORIGIN, N, X_S, R)
    assert float(c.pitch) == pytest.approx(0.0, abs=1e-12)
    assert float(c.deformation) == pytest.approx(d)
    assert np.allclose(c.p_contact, [0.0, 0.0, -d])  # the undeformed roller dips d below the surface
    assert np.allclose(c.p_end_effector, ORIGIN, atol=1e-15)
    assert float(c.position_error) < 1e-12
    assert float(c.yaw_error) == pytest.approx(0.0, abs=1e-12)
    assert float(c.roll_error) == pytest.approx(0.0, abs=1e-12)


def test_pitched_roller_on_its_contact_line():
    """Pitch 30 deg about the roller's axis, centre at o + (r - D) n: still exact contact (the roller
    is round), and the pitch, the approach angle and the contact point are as drawn in Fig. 5."""
    pitch, d = np.radians(30.0), 0.005
    frame = down_frame([0.0, 0.0, R - d], pitch=pitch)
    c = roller_contact(frame, ORIGIN, N, X_S, R)
    assert abs(float(c.pitch)) == pytest.approx(pitch)
    assert float(c.approach_angle) == pytest.approx(pitch)
    assert float(c.deformation) == pytest.approx(d)
    assert np.allclose(c.p_contact, [0.0, 0.0, -d], atol=1e-15)
    assert float(c.position_error) < 1e-12


def test_offset_centre_gives_the_position_error():
    """Centre 3 mm off along x: D is unchanged (it is measured along the normal), P^ee is 3 mm off."""
    c = roller_contact(down_frame([0.003, 0.0, R - 0.01]), ORIGIN, N, X_S, R)
    assert float(c.deformation) == pytest.approx(0.01)
    assert float(c.position_error) == pytest.approx(0.003)


def test_yaw_and_roll_errors():
    """Axis turned by 10 deg about the normal: yaw error 10 deg (sign: axis towards x_S); axis tilted
    by 7 deg about the laying direction: roll error 7 deg."""
    c = roller_contact(down_frame([0.0, 0.0, R], yaw=np.radians(-10.0)), ORIGIN, N, X_S, R)
    assert abs(np.degrees(float(c.yaw_error))) == pytest.approx(10.0)
    assert np.degrees(float(c.yaw_error)) == pytest.approx(np.degrees(np.arcsin(c_axis_dot(-10.0))))
    c = roller_contact(down_frame([0.0, 0.0, R], roll=np.radians(7.0)), ORIGIN, N, X_S, R)
    assert abs(np.degrees(float(c.roll_error))) == pytest.approx(7.0)
    assert float(c.yaw_error) == pytest.approx(0.0, abs=1e-12)


def c_axis_dot(yaw_deg):
    """y_R . x_S for the axis (0, 1, 0) turned by yaw about z: -sin(yaw)."""
    return -np.sin(np.radians(yaw_deg))


def test_laying_directions_are_central_differences_orthogonal_to_the_normal():
    w = np.array([[0.0, 0, 0], [1.0, 0, 0.1], [2.0, 0.2, 0.0], [3.0, 0.2, 0.3]])
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    d = laying_directions(w, n)
    expected = np.array([[1.0, 0, 0], [2.0, 0.2, 0], [2.0, 0.2, 0], [1.0, 0, 0]])
    expected /= np.linalg.norm(expected, axis=1, keepdims=True)
    assert np.allclose(d, expected)
