"""The paper's parts: counts, spacing, normals, single-AIR time and Fig. 3-like prerequisites."""

import numpy as np
import pytest
import trimesh

from fpjax.surfaces import DOME_RADIUS, PANEL_RADIUS, PAPER_PARTS


def test_curved_counts_and_time(curved_part):
    inst, _ = curved_part
    assert inst.layer_sizes == (26, 27)
    # One AIR alone: the paper's 1562 s within 1 % (v = 0.1 m/s, t^t = 19.66 s).
    t = float(np.sum(inst.lengths / 0.1 + 19.66))
    assert abs(t - 1562.0) / 1562.0 < 0.01
    assert inst.single_air_time(0.1, 19.66) == pytest.approx(t)


def test_dome_counts_and_time(dome_part):
    inst, _ = dome_part
    assert inst.layer_sizes == (29, 25, 26)
    for z, n_wp in enumerate((5, 6, 6)):
        assert set(inst.n_waypoints[inst.layer == z].tolist()) == {n_wp}
    # 5 and 6 waypoints 0.08 m apart cap the paths at 0.32 and 0.40 m, so one AIR needs less than
    # the paper's 1964 s: 29 * (0.32 / 0.1 + 19.72) + 51 * (0.40 / 0.1 + 19.72) = 1874.4 s at most.
    t = inst.single_air_time(0.1, 19.72)
    assert 1870.0 < t < 1874.4 < 1964.0


@pytest.mark.parametrize("part, spacing", [("curved_part", 0.09), ("dome_part", 0.08)])
def test_spacing_tow_width_and_unit_outward_normals(part, spacing, request):
    inst, mesh = request.getfixturevalue(part)
    np.testing.assert_array_equal(inst.tow_widths, 0.0762)
    seg = np.linalg.norm(np.diff(inst.waypoints, axis=1), axis=-1)[inst.waypoint_mask[:, 1:]]
    assert seg.max() <= spacing + 1e-12
    # Equal spacing along each path (chords of equal arcs on the curved surfaces).
    for k in range(inst.n_paths):
        seg_k = np.linalg.norm(np.diff(inst.toolpath(k).waypoints, axis=0), axis=1)
        assert seg_k.max() - seg_k.min() < 1e-4
    normals = inst.normals[inst.waypoint_mask]
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)
    assert normals[:, 2].min() > 0.3  # outward is up on both parts
    # Waypoints lie on the part's mesh (within the facets' chord error) and its normals point outward too.
    _, dist, _ = trimesh.proximity.closest_point(mesh, inst.waypoints[inst.waypoint_mask])
    assert dist.max() < 2e-3
    assert mesh.face_normals[:, 2].min() > 0.0


def test_dome_normals_are_radial(dome_part):
    inst, _ = dome_part
    wp = inst.waypoints[inst.waypoint_mask]
    centre = wp - DOME_RADIUS * inst.normals[inst.waypoint_mask]
    np.testing.assert_allclose(centre - centre[0], 0.0, atol=1e-12)  # one centre for every waypoint
    assert wp[:, 2].min() == pytest.approx(0.8, abs=1e-12)  # the rim stands 0.8 m up


def test_curved_normals_point_away_from_the_axis(curved_part):
    inst, _ = curved_part
    wp = inst.waypoints[inst.waypoint_mask]
    axis_point = wp - PANEL_RADIUS * inst.normals[inst.waypoint_mask]
    np.testing.assert_allclose(axis_point[:, [0]], 0.0, atol=1e-12)  # the axis is the line x = 0, z = const
    np.testing.assert_allclose(axis_point[:, 2], axis_point[0, 2], atol=1e-12)
    assert wp[:, 2].min() == pytest.approx(0.06, abs=1e-9)  # the panel's edges stand 0.06 m up


def _band(prereq_rows, n):
    """True when the indices form one run of consecutive integers, cyclically modulo n."""
    rows = sorted(prereq_rows)
    gaps = [(b - a) % n for a, b in zip(rows, rows[1:] + rows[:1])]
    return sum(g != 1 for g in gaps) <= 1


@pytest.mark.parametrize("part", ["curved_part", "dome_part"])
def test_prerequisites_look_like_fig3(part, request):
    # Every tool-path of layer 2 rests on a band of consecutive tool-paths of layer 1 (the paper's
    # Fig. 3: P2,18 on P1,10 .. P1,23), and layer 1 has none.
    inst, _ = request.getfixturevalue(part)
    n1 = inst.layer_sizes[0]
    assert not inst.prerequisites[:n1].any()
    for k in range(n1, n1 + inst.layer_sizes[1]):
        rows = np.flatnonzero(inst.prerequisites[k, :n1]).tolist()
        assert len(rows) >= 2 and _band(rows, n1), (inst.ids[k], rows)
    # On the curved panel a diagonal tool-path in the middle spans many, as in Fig. 3.
    if inst.name == "curved":
        k = inst.index["L2-P18"]
        assert [inst.ids[j] for j in np.flatnonzero(inst.prerequisites[k])] == [f"L1-P{i}" for i in range(12, 27)]


def test_paper_registry():
    assert {k: (v.transition_time, v.paper_single_air_time) for k, v in PAPER_PARTS.items()} == {
        "curved": (19.66, 1562.0),
        "dome": (19.72, 1964.0),
    }
