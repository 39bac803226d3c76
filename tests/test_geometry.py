import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fpjax.geometry import polyline_length, resample_polyline, segment_distance, segments_for_spacing
from tests import reference

coord = st.floats(-2.0, 2.0, allow_nan=False)
point = st.tuples(coord, coord, coord).map(np.array)


@settings(max_examples=300, deadline=None)
@given(point, point, point, point)
def test_segment_distance_matches_reference(p0, p1, q0, q1):
    got = segment_distance(p0, p1, q0, q1)
    assert abs(got - reference.segment_distance(p0, p1, q0, q1)) < 1e-9


@settings(max_examples=100, deadline=None)
@given(point, point, point, st.floats(0.0, 1.0))
def test_segment_distance_degenerate_and_parallel(p0, p1, shift, scale):
    # A point against a segment, and a segment against a parallel copy of itself.
    assert abs(segment_distance(p0, p0, p1, shift) - reference.point_segment_distance(p0, p1, shift)) < 1e-9
    q0, q1 = p0 + shift, p0 + shift + scale * (p1 - p0)
    assert abs(segment_distance(p0, p1, q0, q1) - reference.segment_distance(p0, p1, q0, q1)) < 1e-9


def test_segment_distance_hand_worked():
    # Two skew lines one unit apart (x axis at z=0, y axis at z=1), crossing inside both segments.
    d = segment_distance(np.array([-1.0, 0, 0]), np.array([1.0, 0, 0]), np.array([0, -1.0, 1]), np.array([0, 1.0, 1]))
    assert d == 1.0
    # The same with the second segment moved past the first's end: closest points are end to end.
    d = segment_distance(np.array([0.0, 0, 0]), np.array([1.0, 0, 0]), np.array([4.0, -1, 0]), np.array([4.0, 1, 0]))
    assert d == 3.0


def test_segment_distance_broadcasts():
    rng = np.random.default_rng(0)
    p0, p1 = rng.normal(size=(2, 5, 1, 3))
    q0, q1 = rng.normal(size=(2, 1, 4, 3))
    got = segment_distance(p0, p1, q0, q1)
    assert got.shape == (5, 4)
    want = [[reference.segment_distance(p0[i, 0], p1[i, 0], q0[0, j], q1[0, j]) for j in range(4)] for i in range(5)]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_resample_keeps_ends_and_spacing():
    line = np.array([[0.0, 0, 0], [0.25, 0, 0], [1.0, 0, 0]])
    pts = resample_polyline(line, 0.3)
    assert len(pts) == 5  # 1.0 m at most 0.3 m apart: 4 segments of 0.25 m
    np.testing.assert_allclose(np.diff(pts[:, 0]), 0.25)
    np.testing.assert_array_equal(pts[[0, -1]], line[[0, -1]])
    # An exact multiple does not gain a segment through rounding.
    assert segments_for_spacing(0.32, 0.08) == 4
    assert segments_for_spacing(0.3201, 0.08) == 5
    assert polyline_length(line) == 1.0
