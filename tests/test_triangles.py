"""Exact geometry of the validator: distances to triangles (against a reference written another way and
against trimesh), a surface's clearances (exact where they matter, bounds elsewhere, solids signed), the
tow bands as triangles, and the fixture's box-to-footprint distance (hand-worked cases)."""

import numpy as np
import pytest
import trimesh
from hypothesis import example, given, settings
from hypothesis import strategies as st

from fpjax.planning.scene import band_triangles, sample_bands
from fpjax.planning.validate import polygon_clearances
from fpjax.triangles import Surface, closest_points
from tests.plan_edits import mesh_distance, point_triangle_distance

coordinate = st.floats(-2.0, 2.0, allow_nan=False, width=64)
point = st.tuples(coordinate, coordinate, coordinate).map(np.array)


@settings(max_examples=300, deadline=None)
@given(point, point, point, point)
@example(np.array([0.0, 0, 1e-8]), np.array([1.75, 1, 1]), np.zeros(3), np.array([0.0, 0, 1e-8]))  # a sliver's corner
def test_closest_point_is_the_reference_distance_away(p, a, b, c):
    q = closest_points(p, a, b, c)
    assert np.linalg.norm(q - p) == pytest.approx(point_triangle_distance(p, np.stack([a, b, c])), abs=1e-9)
    # ... and lies in the triangle: its barycentric coordinates are in [0, 1] (up to rounding).
    m = np.stack([b - a, c - a], axis=1)
    if np.linalg.matrix_rank(m, tol=1e-9) == 2:
        uv, *_ = np.linalg.lstsq(m, q - a, rcond=None)
        assert uv.min() > -1e-6 and uv.sum() < 1 + 1e-6


def test_degenerate_triangles_are_their_segment_or_point():
    a, b = np.array([0.0, 0, 0]), np.array([1.0, 0, 0])
    p = np.array([0.5, 2.0, 0.0])
    np.testing.assert_allclose(closest_points(p, a, b, b), [0.5, 0, 0])
    np.testing.assert_allclose(closest_points(p, a, a, a), a)


def test_surface_distances_equal_trimesh_on_the_dome(dome_part):
    _, mesh = dome_part
    rng = np.random.default_rng(0)
    points = rng.uniform([-0.8, -0.8, 0.5], [0.8, 0.8, 1.4], (400, 3))
    surface = Surface.from_mesh(mesh)
    assert not surface.solid and surface.longest_edge <= 0.05
    _, expected, _ = trimesh.proximity.closest_point(mesh, points)
    np.testing.assert_allclose(surface.distances(points), expected, atol=1e-12)


def spheres_about(mesh, seed: int):
    """600 random spheres (centres [600, 3], radii [600]) about the dome, the exact clearances of their surface."""
    rng = np.random.default_rng(seed)
    points = rng.uniform([-1.0, -1.0, 0.3], [1.0, 1.0, 1.6], (600, 3))
    radii = rng.uniform(0.02, 0.15, 600)
    surface = Surface.from_mesh(mesh)
    return surface, points, radii, surface.distances(points) - radii


def test_clearances_are_exact_where_they_matter_and_bounds_elsewhere(dome_part):
    surface, points, radii, exact = spheres_about(dome_part[1], 1)
    got = surface.clearances(points, radii)
    touching = exact < 0
    assert touching.any() and (~touching).any()
    np.testing.assert_allclose(got[touching], exact[touching], atol=1e-12)  # every negative one exact
    assert got.min() == pytest.approx(exact.min(), abs=1e-12)  # and the closest of all
    assert np.all(got <= exact + 1e-12) and np.all(got[~touching] > 0)  # elsewhere a lower bound, still clear


@pytest.mark.parametrize("below", [0.0, 0.01, 0.1])
def test_clearances_below_a_bound_are_exact_up_to_it(dome_part, below):
    # What a transition's way off needs (is it CLEARANCE clear, and if not how close): min(clearance,
    # below), exact, with only the points near the surface measured.
    surface, points, radii, exact = spheres_about(dome_part[1], 2)
    got = surface.clearances(points, radii, below=below)
    assert (exact < below).any() and (exact > below).any()
    np.testing.assert_array_equal(got, np.minimum(exact, below))


def test_clearances_below_a_bound_inside_a_solid():
    # The cube's centre is 0.5 m from every face, far beyond the vertices the bounded search looks at.
    surface = Surface.from_mesh(trimesh.creation.box(extents=(1.0, 1.0, 1.0)))
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.45], [0.0, 0.0, 0.8], [0.0, 0.0, 0.52]])
    got = surface.clearances(points, [0.01, 0.02, 0.1, 0.01], below=0.01)
    np.testing.assert_allclose(got, [-0.51, -0.07, 0.01, 0.01], atol=1e-12)


def test_a_watertight_mesh_is_a_solid():
    box = trimesh.creation.box(extents=(0.6, 1.0, 0.1))
    surface = Surface.from_mesh(box)
    assert surface.solid
    points = np.array([[0.0, 0.0, 0.0], [0.1, 0.2, 0.04], [0.0, 0.0, 0.3], [0.5, 0.0, 0.0]])
    # Inside: minus the distance to the nearest face (the top and bottom are 0.05 away from the middle).
    np.testing.assert_allclose(surface.distances(points), [-0.05, -0.01, 0.25, 0.2], atol=1e-12)
    assert surface.clearances(points[:1], [0.01])[0] == pytest.approx(-0.06)  # a small sphere deep inside


def test_long_triangles_are_split_into_the_same_surface():
    big = np.array([[[0.0, 0, 0], [1.0, 0, 0], [0.0, 1.0, 0]]])
    surface = Surface(big)
    assert len(surface.triangles) > 100 and surface.longest_edge <= 0.05
    t = surface.triangles
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=-1).sum()
    assert area == pytest.approx(0.5)
    rng = np.random.default_rng(2)
    points = rng.uniform(-0.5, 1.5, (200, 3))
    expected = [point_triangle_distance(p, big[0]) for p in points]
    np.testing.assert_allclose(surface.distances(points), expected, atol=1e-12)


def test_tow_bands_hold_their_samples(dome_part):
    from tests.instances import patch_instance

    inst = patch_instance(dome_part)
    triangles = band_triangles(inst)
    assert triangles.shape == (2 * int((inst.n_waypoints - 1).sum()), 3, 3)
    samples = sample_bands(inst)
    near = Surface(triangles).distances(samples[::25])
    assert np.max(np.abs(near)) < 1e-12  # every sampled point lies on a band triangle
    # A band is one tow wide: the point a tow width and a half beside a segment's start, across it, is a
    # tow width off that segment's two triangles.
    w, n = inst.toolpath(0).waypoints, inst.toolpath(0).normals
    side = np.cross(n[1], w[2] - w[1])
    side /= np.linalg.norm(side)
    off = w[1] + 1.5 * inst.tow_width * side
    assert mesh_distance(off, triangles[2:4]) == pytest.approx(inst.tow_width, abs=1e-12)  # segment 1's


def square(centre, half, turn=0.0):
    c, s = np.cos(turn), np.sin(turn)
    corners = np.array([[half, half], [-half, half], [-half, -half], [half, -half]])
    return np.asarray(centre) + corners @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize(
    "box, expected",
    [
        (square([2.0, 0.0], 0.5), 0.5),  # faces parallel, 0.5 m apart
        (square([2.0, 2.0], 0.5), np.hypot(0.5, 0.5)),  # corner to corner
        (square([1.3, 0.0], 0.5), -0.2),  # 0.2 m over the edge
        (square([0.0, 0.0], 0.2), -1.2),  # well inside: out by the nearest edge, 1.2 m away
        (square([1.5 + 0.5 * np.sqrt(2) + 0.1, 0.0], 0.5, np.pi / 4), 0.6),  # a corner towards a face
    ],
)
def test_box_to_footprint_distances(box, expected):
    hull = square([0.0, 0.0], 1.0)  # the footprint: a 2 m square
    assert polygon_clearances(box[None], hull)[0] == pytest.approx(expected, abs=1e-12)
