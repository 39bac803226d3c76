"""Each of the validator's pose checks proven: a feasible plan of the dome patch is broken in exactly one
constraint (the change designed from geometry, and measured here by an independent reference), and the
validator names that constraint, the step and the AIR, with that value, and nothing else.

The plan (tests/conftest.py `patch_plan`): AIR 0 starts at 19.72 s, AIR 1 at 20.12 s, so AIR 1 holds a
start pose at step 0 alone (its first waypoint is step 1) and the AIRs' steps alternate. Poses a robot
takes at a step are held at the following steps where it executes nothing (plan_edits.set_pose)."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from fpjax.instance import build_instance
from fpjax.parts import Part
from fpjax.planning.scene import sample_mesh
from fpjax.planning.validate import laying_direction, validate_plan
from tests.plan_edits import (
    edited,
    mesh_distance,
    rotation_about,
    search_joints,
    set_pose,
    solve_frame,
    sphere_centers,
    transforms,
)

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan

START = 0  # AIR 1 holds its start pose here


@pytest.fixture(scope="module")
def feasible(patch_plan):
    part, _, _, _, plan = patch_plan
    assert plan.waypoints[START][1] is None and plan.waypoints[START + 1][1].endswith("/0")
    report = validate_plan(plan, part)
    assert report["feasible"] and report["checked"]["complete"], report["violations"][:3]
    return part, plan, np.asarray(part.mesh.triangles)


def named(plan, part):
    """The validator's violations as (constraint, step, AIR) and their values."""
    rows = validate_plan(plan, part)["violations"]
    return [(r["constraint"], r["step"], r["air"]) for r in rows], [r["value"] for r in rows], rows


def clearance(plan, t, i, triangles, spheres=None):
    """The reference part clearance of AIR i at step t: every sphere but the roller's and the base's
    against every triangle (or of the spheres `spheres` only)."""
    robot = plan.robot
    names = np.array(robot.spheres.link_names)
    keep = (names != "roller") & (names != "base_top") if spheres is None else spheres
    c = sphere_centers(robot, plan.bases[t, i], plan.base_z[i], plan.joints[t, i])
    return min(mesh_distance(p, triangles) - r for p, r in zip(c[keep], robot.spheres.radii[keep]))


def roomy_step(plan, triangles, room: float) -> int:
    """The first step where AIR 0 executes a waypoint past its tool-path's first with every sphere at
    least `room` from the part (a pose change of a few centimetres then touches nothing)."""
    for t, row in enumerate(plan.waypoints):
        if row[0] is not None and not row[0].endswith("/0") and clearance(plan, t, 0, triangles) > room:
            return t
    raise AssertionError(f"no step of AIR 0 has {room} m of room")


def waypoint_frame(part, label):
    """(o, n, x_S) of a waypoint "ID/m"."""
    inst = part.instance
    pid, _, m = label.rpartition("/")
    k, m = inst.index[pid], int(m)
    w, n = inst.toolpath(k).waypoints, inst.toolpath(k).normals
    return w[m], n[m], laying_direction(w, n, m)


def moved_roller(plan, part, t, i, shift=None, turn=None):
    """Joints of AIR i at step t whose roller frame is the planned one translated by `shift` [3] and
    turned by `turn` (axis [3], angle, point [3]): the turn about an axis through a point."""
    robot = plan.robot
    base, z, q = plan.bases[t, i], plan.base_z[i], plan.joints[t, i]
    target = transforms(robot, base, z, q)[-1].copy()
    if turn is not None:
        axis, angle, point = turn
        r = rotation_about(axis, angle)
        target[:3, :3] = r @ target[:3, :3]
        target[:3, 3] = point + r @ (target[:3, 3] - point)
    if shift is not None:
        target[:3, 3] += shift
    return solve_frame(robot, base, z, q, target)


def test_another_airs_base_on_air_0_is_an_air_clearance(feasible):
    part, plan, _ = feasible
    broken = edited(plan)
    base = plan.bases[START, 0] + np.array([0.25, 0.0, 0.0])  # boxes 0.4 m wide, 0.25 m apart
    set_pose(broken, START, 1, base=base, joints=np.zeros(6))  # the arm upright
    rows, values, raw = named(broken, part)
    robot = plan.robot
    a = sphere_centers(robot, broken.bases[START, 0], plan.base_z[0], broken.joints[START, 0])
    b = sphere_centers(robot, base, plan.base_z[1], np.zeros(6))
    r = robot.spheres.radii
    reference = np.min(np.linalg.norm(a[:, None] - b[None], axis=-1) - r[:, None] - r[None])
    assert rows == [("air_clearance", START, 0)] and raw[0]["other_air"] == 1
    assert reference < -0.1 and values[0] == pytest.approx(reference, abs=1e-9)


def test_a_joint_past_its_limit(feasible):
    part, plan, _ = feasible
    broken = edited(plan)
    q = np.zeros(6)
    q[0] = plan.robot.upper[0] + 0.02  # joint 1's limit is +-180 deg; upright, the arm turns in place
    set_pose(broken, START, 1, joints=q)
    rows, values, _ = named(broken, part)
    assert rows == [("joint_limit_margin", START, 1)]
    assert values[0] == pytest.approx(-0.02, abs=1e-12)


def _search_pose(plan, triangles, seed, want):
    """Joints within the limits for AIR 1's start base where `want(self, floor)` holds for the pose's
    smallest self clearance and floor clearance, and every other clearance keeps 5 cm (reference)."""
    robot = plan.robot
    other = sphere_centers(robot, plan.bases[START, 0], plan.base_z[0], plan.joints[START, 0])
    return search_joints(robot, plan.bases[START, 1], plan.base_z[1], triangles, want, seed, other)


def test_a_folded_arm_is_a_self_collision(feasible):
    part, plan, triangles = feasible
    q, self_gap, _ = _search_pose(plan, triangles, 0, lambda s, f: s < -0.01 and f > 0.05)
    broken = edited(plan)
    set_pose(broken, START, 1, joints=q)
    rows, values, _ = named(broken, part)
    assert rows == [("self_clearance", START, 1)]
    assert values[0] == pytest.approx(self_gap, abs=1e-9)


def test_an_arm_through_the_floor(feasible):
    part, plan, triangles = feasible
    q, _, floor = _search_pose(plan, triangles, 1, lambda s, f: f < -0.01 and s > 0.05)
    broken = edited(plan)
    set_pose(broken, START, 1, joints=q)
    rows, values, _ = named(broken, part)
    assert rows == [("floor_clearance", START, 1)]
    assert values[0] == pytest.approx(floor, abs=1e-9)


def test_a_base_in_the_fixture(feasible):
    # The dome's footprint is the 96-gon of its rim. AIR 1's box, turned to face an edge's midpoint, is
    # put 3 cm over that edge: the penetration is 3 cm (hand-worked: the edge's normal separates least).
    part, plan, _ = feasible
    rim = np.max(np.linalg.norm(part.mesh.vertices[:, :2], axis=1))
    apothem = rim * np.cos(np.pi / 96)
    azimuth = np.pi + 2 * np.pi * 0.5 / 96  # an edge's midpoint on AIR 1's side (-x)
    centre = (apothem + 0.2 - 0.03) * np.array([np.cos(azimuth), np.sin(azimuth)])
    broken = edited(plan)
    set_pose(broken, START, 1, base=[*centre, azimuth], joints=np.zeros(6))
    rows, values, _ = named(broken, part)
    assert rows == [("fixture_clearance", START, 1)]
    assert values[0] == pytest.approx(-0.03, abs=1e-9)


def test_a_head_in_the_part_between_its_samples(feasible):
    # The head's first sphere (r 0.09) put 0.2 mm into the dome at the point of the surface farthest from
    # the planner's 2 cm samples near AIR 1's start, the head lying along the surface towards the apex
    # (so the roller stays clear): the samples see it clear, the triangles do not.
    part, plan, triangles = feasible
    robot = plan.robot
    samples = cKDTree(sample_mesh(part.mesh))
    base, z, q0 = plan.bases[START, 1], plan.base_z[1], plan.joints[START, 1]
    roller = transforms(robot, base, z, q0)[-1, :3, 3]
    import trimesh

    fine_v, fine_f = trimesh.remesh.subdivide_to_size(part.mesh.vertices, part.mesh.faces, max_edge=0.02)
    points = fine_v[fine_f].mean(axis=1)
    points = points[np.linalg.norm(points - roller, axis=1) < 0.2]
    gap, _ = samples.query(points)
    p = points[np.argmax(gap)]
    centre = np.array([0.0, 0.0, part.mesh.vertices[:, 2].max() - 0.5])  # the dome's sphere, radius 0.5
    n = (p - centre) / np.linalg.norm(p - centre)
    along = np.array([0.0, 0.0, 1.0]) - n[2] * n
    along /= np.linalg.norm(along)
    frame = np.eye(4)
    frame[:3, 1], frame[:3, 2] = np.cross(n, along), along
    frame[:3, 0] = np.cross(frame[:3, 1], along)
    frame[:3, 3] = p + (0.09 - 0.0002) * n - 0.06 * along  # the sphere sits 0.06 m up the head's z
    head = robot.chain.link_names.index("head")
    q = solve_frame(robot, base, z, q0, frame, link=head)
    broken = edited(plan)
    set_pose(broken, START, 1, joints=q)
    names = np.array(robot.spheres.link_names)
    sphere = np.flatnonzero(names == "head")[0]
    c = sphere_centers(robot, base, z, q)[sphere]
    exact = mesh_distance(c, triangles) - 0.09
    assert -0.0003 < exact < -0.0001
    assert samples.query(c)[0] - 0.09 > 0  # what the sampled check saw
    assert clearance(broken, START, 1, triangles, spheres=names == "roller") > 0.03  # the roller is clear
    rows, values, _ = named(broken, part)
    assert rows == [("part_clearance", START, 1)]
    assert values[0] == pytest.approx(exact, abs=1e-9)


def test_an_obstacle_inside_a_sphere(feasible):
    part, plan, _ = feasible
    broken = edited(plan)
    set_pose(broken, START, 1, joints=np.zeros(6))  # upright: the head 1.74 m over AIR 1's base top
    robot = plan.robot
    first = list(robot.spheres.link_names).index("head")  # the head's first sphere, radius 0.09
    head = sphere_centers(robot, broken.bases[START, 1], plan.base_z[1], np.zeros(6))[first]
    point = head + np.array([0.0, 0.0, 0.05])  # 5 cm above its centre: 4 cm inside (radius 0.09)
    inst = part.instance
    with_point = build_instance(
        inst.name, inst.layers(), tow_width=inst.tow_width, environment=point[None], source="test"
    )
    rows, values, _ = named(broken, Part(with_point, part.mesh, None))
    assert rows == [("obstacle_clearance", START, 1)]
    assert values[0] == pytest.approx(0.05 - 0.09, abs=1e-9)


def test_the_roller_pressed_3_cm_deep(feasible):
    part, plan, triangles = feasible
    t = roomy_step(plan, triangles, 0.035)
    o, n, _ = waypoint_frame(part, plan.waypoints[t][0])
    p_com = transforms(plan.robot, plan.bases[t, 0], plan.base_z[0], plan.joints[t, 0])[-1, :3, 3]
    now = plan.robot.roller_radius - (p_com - o) @ n  # the planned deformation
    broken = edited(plan)
    set_pose(broken, t, 0, joints=moved_roller(plan, part, t, 0, shift=(now - 0.03) * n))
    rows, values, _ = named(broken, part)
    assert rows == [("deformation_max", t, 0)]
    assert values[0] == pytest.approx(0.03, abs=1e-9)


def test_the_roller_lifted_off_the_part(feasible):
    part, plan, triangles = feasible
    t = roomy_step(plan, triangles, 0.035)
    o, n, _ = waypoint_frame(part, plan.waypoints[t][0])
    p_com = transforms(plan.robot, plan.bases[t, 0], plan.base_z[0], plan.joints[t, 0])[-1, :3, 3]
    now = plan.robot.roller_radius - (p_com - o) @ n
    broken = edited(plan)
    set_pose(broken, t, 0, joints=moved_roller(plan, part, t, 0, shift=(now + 0.001) * n))
    rows, values, _ = named(broken, part)
    assert rows == [("deformation_min", t, 0)]
    assert values[0] == pytest.approx(-0.001, abs=1e-9)


def test_the_roller_beside_its_waypoint(feasible):
    part, plan, triangles = feasible
    t = roomy_step(plan, triangles, 0.035)
    o, n, x_s = waypoint_frame(part, plan.waypoints[t][0])
    broken = edited(plan)
    set_pose(broken, t, 0, joints=moved_roller(plan, part, t, 0, shift=0.001 * np.cross(n, x_s)))
    rows, values, _ = named(broken, part)
    assert rows == [("position_error", t, 0)]
    assert values[0] == pytest.approx(0.001, abs=1e-7)  # the planned error (1e-10) adds to it


@pytest.mark.parametrize(
    "name, axis, degrees",
    [("yaw_error", "normal", 2.0), ("roll_error", "laying direction", np.degrees(0.0015))],
)
def test_the_roller_turned(feasible, name, axis, degrees):
    # Turned about the normal through the waypoint, the roller's axis leans towards the laying direction
    # by exactly that angle (yaw); about the laying direction through its centre, out of the surface (roll:
    # 1.5 mrad, past its 1 mrad bound; the contact point then slides along the axis by r (1.5e-3) <= 75 um,
    # inside the position bound).
    part, plan, triangles = feasible
    t = roomy_step(plan, triangles, 0.035)
    o, n, x_s = waypoint_frame(part, plan.waypoints[t][0])
    p_com = transforms(plan.robot, plan.bases[t, 0], plan.base_z[0], plan.joints[t, 0])[-1, :3, 3]
    turn = (n, np.radians(degrees), o) if axis == "normal" else (x_s, np.radians(degrees), p_com)
    broken = edited(plan)
    set_pose(broken, t, 0, joints=moved_roller(plan, part, t, 0, turn=turn))
    rows, values, _ = named(broken, part)
    assert rows == [(name, t, 0)]
    assert values[0] == pytest.approx(np.radians(degrees), abs=1e-6)


def test_the_roller_tilted_past_the_approach_limit(feasible):
    # Turned about its own axis through its centre, the roller keeps its contact; the approach angle
    # grows by the turn. The step with the steepest approach is tilted to 46 degrees.
    part, plan, triangles = feasible
    report = validate_plan(plan, part)
    assert report["worst"]["approach_deg"] < 45.0
    steep = []
    for t, row in enumerate(plan.waypoints):
        if row[0] is not None and not row[0].endswith("/0"):
            o, n, _ = waypoint_frame(part, row[0])
            frame = transforms(plan.robot, plan.bases[t, 0], plan.base_z[0], plan.joints[t, 0])[-1]
            steep.append((np.degrees(np.arccos(np.clip(frame[:3, 2] @ -n, -1.0, 1.0))), t, frame))
    steep.sort(key=lambda s: -s[0])
    angle, t, frame = next(s for s in steep if clearance(plan, s[1], 0, triangles) > 0.02)
    best = (t, angle, frame)
    t, angle, frame = best
    y_r, z_r, p_com = frame[:3, 1], frame[:3, 2], frame[:3, 3]
    o, n, _ = waypoint_frame(part, plan.waypoints[t][0])
    away = np.sign(np.cross(z_r, -n) @ y_r)  # the turn about y_R that takes z_R away from -n
    broken = edited(plan)
    turn = (y_r, -away * np.radians(46.0 - angle), p_com)
    set_pose(broken, t, 0, joints=moved_roller(plan, part, t, 0, turn=turn))
    rows, values, _ = named(broken, part)
    assert rows == [("approach_deg", t, 0)]
    assert values[0] == pytest.approx(46.0, abs=1e-6)


def test_a_base_shifted_1_mm_inside_a_tool_path(feasible):
    # The base moves 1 mm at a waypoint past the first and the arm keeps the roller exactly where it was:
    # only the base's motion inside the tool-path is wrong.
    part, plan, triangles = feasible
    t = roomy_step(plan, triangles, 0.01)
    robot = plan.robot
    base = plan.bases[t, 0] + np.array([0.001, 0.0, 0.0])
    target = transforms(robot, plan.bases[t, 0], plan.base_z[0], plan.joints[t, 0])[-1]
    q = solve_frame(robot, base, plan.base_z[0], plan.joints[t, 0], target)
    broken = edited(plan)
    set_pose(broken, t, 0, base=base, joints=q)
    rows, values, _ = named(broken, part)
    assert rows == [("base_motion_in_toolpath", t, 0)]
    assert values[0] == pytest.approx(0.001, abs=1e-12)


def test_a_fixed_base_that_moves(patch_fixed_plan):
    # Two fixed AIRs; AIR 1's start pose has its base 1 mm off its position.
    part, plan = patch_fixed_plan
    assert validate_plan(plan, part)["feasible"] and plan.waypoints[START][1] is None
    broken = edited(plan)
    set_pose(broken, START, 1, base=plan.bases[START, 1] + np.array([0.0, 0.001, 0.0]))
    rows, values, _ = named(broken, part)
    assert rows == [("fixed_base_motion", START, 1)]
    assert values[0] == pytest.approx(0.001, abs=1e-12)
