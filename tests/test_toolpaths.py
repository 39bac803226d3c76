"""Tool-paths from meshes with known answers: a flat plate (exact) and a cylinder patch (within 1 %)."""

import numpy as np
import pytest
import trimesh

from fpjax.errors import InputError
from fpjax.toolpaths import toolpaths_from_mesh

B = 0.0762


def chord_in_rectangle(offset, angle_deg, half_x, half_y):
    """Length of the line {p . n = offset} (n = (-sin a, cos a)) inside |x| <= half_x, |y| <= half_y."""
    a = np.radians(angle_deg)
    d, n = np.array([np.cos(a), np.sin(a)]), np.array([-np.sin(a), np.cos(a)])
    lo, hi = -np.inf, np.inf
    for axis, half in ((0, half_x), (1, half_y)):
        if abs(d[axis]) < 1e-12:
            continue
        ends = sorted(((-half - offset * n[axis]) / d[axis], (half - offset * n[axis]) / d[axis]))
        lo, hi = max(lo, ends[0]), min(hi, ends[1])
    return hi - lo


@pytest.fixture(scope="module")
def plate():
    return trimesh.creation.box(extents=(0.6, 1.0, 0.1))  # a closed solid: only its top is laid


@pytest.mark.parametrize("angle", [0.0, 90.0, 45.0, -45.0])
def test_flat_plate_exact(plate, angle):
    inst = toolpaths_from_mesh(plate, [angle], tow_width=B, spacing=0.08)
    a = np.radians(angle)
    n = np.array([-np.sin(a), np.cos(a), 0.0])
    extent = 0.6 * abs(np.sin(a)) + 1.0 * abs(np.cos(a))
    count = int(np.ceil(extent / B))
    assert inst.layer_sizes == (count,)
    offsets = (np.arange(count) - (count - 1) / 2) * B
    for k in range(count):
        wp = inst.toolpath(k).waypoints
        assert wp[:, 2].tolist() == [0.05] * len(wp)  # on the top face, never the bottom
        np.testing.assert_allclose(wp @ n, offsets[k], atol=1e-12)  # on its plane, planes in order
        length = chord_in_rectangle(offsets[k], angle, 0.3, 0.5)
        assert inst.lengths[k] == pytest.approx(length, abs=1e-12)
        assert len(wp) == int(np.ceil(length / 0.08 - 1e-6)) + 1
        assert (wp[-1] - wp[0]) @ np.array([np.cos(a), np.sin(a), 0.0]) > 0  # laid along +d
    np.testing.assert_allclose(inst.normals[inst.waypoint_mask], [[0.0, 0.0, 1.0]] * int(inst.waypoint_mask.sum()))


def test_flat_plate_counts_by_hand(plate):
    inst = toolpaths_from_mesh(plate, [0, 90, 45, -45], tow_width=B, spacing=0.08)
    # 0 deg: ceil(1.0 / 0.0762) = 14 paths of 0.6 m (9 waypoints); 90 deg: ceil(0.6 / 0.0762) = 8 of
    # 1.0 m (14 waypoints); +-45 deg: ceil(1.6 / sqrt(2) / 0.0762) = 15 each.
    assert inst.layer_sizes == (14, 8, 15, 15)
    assert inst.lengths[:14].tolist() == pytest.approx([0.6] * 14, abs=1e-12)
    assert inst.n_waypoints[:14].tolist() == [9] * 14
    assert inst.lengths[14:22].tolist() == pytest.approx([1.0] * 8, abs=1e-12)
    assert inst.n_waypoints[14:22].tolist() == [14] * 8
    assert inst.ids[0] == "L1-P01" and inst.ids[-1] == "L4-P15"
    # The 90 deg layer crosses the 0 deg one everywhere: every tool-path of layer 2 rests on all 14.
    assert inst.prerequisites[14:22, :14].all()


def cylinder_patch(radius=1.0, half_angle_deg=30.0, length=0.8, n_arc=60, n_len=20):
    """Axis along y, the patch around +z, outward normals; built here, independently of fpjax."""
    theta = np.radians(np.linspace(-half_angle_deg, half_angle_deg, n_arc + 1))
    y = np.linspace(-length / 2, length / 2, n_len + 1)
    t, yy = np.meshgrid(theta, y, indexing="ij")
    v = np.column_stack([radius * np.sin(t).ravel(), yy.ravel(), radius * np.cos(t).ravel()])
    faces = []
    for i in range(n_arc):
        for j in range(n_len):
            a = i * (n_len + 1) + j
            faces += [[a, a + n_len + 1, a + n_len + 2], [a, a + n_len + 2, a + 1]]
    return trimesh.Trimesh(v, np.array(faces), process=False)


def test_cylinder_patch_lengths_within_one_percent():
    mesh = cylinder_patch()
    assert mesh.face_normals[:, 2].min() > 0  # outward (up), as the slicer expects
    inst = toolpaths_from_mesh(mesh, [0, 90], tow_width=B, spacing=0.08)
    # 0 deg: arcs across the curve, R * 60 deg = 1.0472 m, ceil(0.8 / 0.0762) = 11 of them.
    # 90 deg: straight lines along the axis, 0.8 m, ceil(2 sin 30 deg / 0.0762) = 14 of them.
    assert inst.layer_sizes == (11, 14)
    assert np.abs(inst.lengths[:11] / (np.pi / 3) - 1).max() < 0.01
    assert np.abs(inst.lengths[11:] / 0.8 - 1).max() < 0.01
    wp = inst.waypoints[inst.waypoint_mask]
    radial = wp * [1, 0, 1] / np.linalg.norm(wp * [1, 0, 1], axis=1, keepdims=True)
    cos = np.sum(inst.normals[inst.waypoint_mask] * radial, axis=1)
    assert cos.min() > np.cos(np.radians(1.0))  # normals within a degree of the true ones


def test_mesh_that_faces_down_is_refused():
    mesh = cylinder_patch()
    mesh.invert()
    with pytest.raises(InputError, match=r"part\.stl: no face faces up"):
        toolpaths_from_mesh(mesh, [0], source="part.stl")


def test_bad_arguments_name_the_option():
    with pytest.raises(InputError, match=r"part\.stl: --spacing: must be a positive number: -0.1"):
        toolpaths_from_mesh(cylinder_patch(), [0], spacing=-0.1, source="part.stl")
