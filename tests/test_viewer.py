"""The viewer, headless: its schedule logic in numbers, and the viser scene's handles after each action
(the flange against forward kinematics computed here in plain numpy)."""

import time
import urllib.request

import numpy as np
import pytest

from fpjax.cli import main
from fpjax.config import AIRSpec
from fpjax.viewer.figures import render_gantt
from fpjax.viewer.scene_data import AIR_COLOURS, PICKED_COLOUR, PREREQUISITE_COLOUR
from fpjax.viewer.schedule_view import Task, air_state, gantt_bars, roller_position
from tests.viewer_files import PLAN_TIMES, PLANNED, write_tiny_run


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory, dome_part):
    folder = tmp_path_factory.mktemp("run")
    write_tiny_run(folder, dome_part[0])
    return folder


@pytest.fixture(scope="module")
def app(run_dir):
    from fpjax.viewer.app import ViewerApp
    from fpjax.viewer.inputs import load_inputs

    viewer = ViewerApp(load_inputs(str(run_dir / "dome.alloc.json"), str(run_dir / "dome.plan.json")), port=0)
    yield viewer
    viewer.stop()


# The schedule, by hand: one AIR, t^t = 10 s, two tool-paths.
TASKS = [Task("L1-P01", 0, 10.0, 14.0, 0.0), Task("L1-P02", 0, 30.0, 35.0, 6.0)]


@pytest.mark.parametrize(
    "t, expected",
    [
        (5.0, "transition to L1-P01"),  # the first transition runs from 0 to t^t
        (10.0, "laying L1-P01"),
        (20.0, "transition to L1-P02"),  # 14 .. 24
        (26.0, "waiting for L1-P02"),  # 24 .. 30: the idle 6 s
        (34.9, "laying L1-P02"),
        (35.0, "done"),
    ],
)
def test_air_states(t, expected):
    assert air_state(TASKS, 10.0, t).describe() == expected


def test_gantt_bars_and_roller_position(dome_part):
    instance = dome_part[0]
    air = AIRSpec(speed=0.1, transition_time=10.0)
    bars = [(b.kind, b.begin, b.end) for b in gantt_bars(TASKS, (air,))]
    assert bars == [
        ("transition", 0.0, 10.0),
        ("laying", 10.0, 14.0),
        ("transition", 14.0, 24.0),
        ("idle", 24.0, 30.0),
        ("laying", 30.0, 35.0),
    ]
    first, second = (instance.toolpath(instance.index[p]).waypoints for p in ("L1-P01", "L1-P02"))
    np.testing.assert_allclose(roller_position(TASKS, instance, air, 3.0), first[0])
    # Laying: 0.1 m/s for 0.5 s from the start is 0.05 m along the polyline (on its first segment).
    at = roller_position(TASKS, instance, air, 10.5)
    assert np.linalg.norm(first[1] - first[0]) > 0.05
    np.testing.assert_allclose(at, first[0] + 0.05 * (first[1] - first[0]) / np.linalg.norm(first[1] - first[0]))
    # Half-way through the transition, half-way from one's end to the next one's start; then waiting there.
    np.testing.assert_allclose(roller_position(TASKS, instance, air, 19.0), (first[-1] + second[0]) / 2)
    np.testing.assert_allclose(roller_position(TASKS, instance, air, 27.0), second[0])
    assert roller_position(TASKS, instance, air, 36.0) is None


def test_a_plans_waits_shift_the_gantt_chart(dome_part):
    # The whole dome for one AIR (t^t 10 s, 0.1 m/s) in file order: a 3 s wait before its second tool-path
    # starts that one, and so its bar, 3 s later than Stage 1's schedule, with the wait counted as idle.
    from fpjax.viewer.schedule_view import solution_tasks

    instance = dome_part[0]
    air = AIRSpec(speed=0.1, transition_time=10.0)
    solution = {"sequences": [list(instance.ids)]}
    plain, waited = (solution_tasks(solution, instance, (air,), w) for w in (None, {"L1-P02": 3.0}))
    length = float(instance.lengths[instance.index["L1-P01"]])
    assert [t.toolpath for t in waited[:2]] == ["L1-P01", "L1-P02"]
    assert (
        waited[0] == plain[0]
        and plain[0].start == pytest.approx(10.0)
        and plain[0].finish == pytest.approx(10.0 + length / 0.1)
    )
    assert waited[1].start == pytest.approx(plain[1].start + 3.0) and waited[1].idle == pytest.approx(
        plain[1].idle + 3.0
    )
    bars = [(b.kind, b.begin, b.end) for b in gantt_bars(waited, (air,))]
    assert bars[3] == ("idle", pytest.approx(plain[0].finish + 10.0), pytest.approx(waited[1].start))


def test_gantt_time_marker():
    gantt = render_gantt(gantt_bars(TASKS, (AIRSpec(transition_time=10.0),)), ["air1"], 35.0)
    columns = [gantt.column(t) for t in (0.0, 17.5, 35.0)]
    assert columns[0] < columns[1] < columns[2] and abs(columns[1] - sum(columns[::2]) / 2) <= 1
    top, bottom = gantt.row_range
    marked = gantt.marked(17.5)
    assert (marked[top:bottom, columns[1]] == 0).all() and not (gantt.image[top:bottom, columns[1]] == 0).all()


def test_server_serves_the_page_on_a_free_port(app):
    assert app.server.get_port() > 0
    with urllib.request.urlopen(app.url, timeout=10) as page:
        assert page.status == 200 and b"<html" in page.read(2000)


def test_scene_holds_every_toolpath_and_one_robot_per_air(app, dome_part):
    instance = dome_part[0]
    assert len(app.toolpath_lines) == instance.n_paths == 80
    for k, line in enumerate(app.toolpath_lines):
        assert line.points.shape == (instance.n_waypoints[k] - 1, 2, 3)
        assert line.name == f"/toolpaths/layer{instance.layer[k] + 1}/{instance.ids[k]}"
    chain = app.plan.robot.chain
    assert len(app.robots) == 2
    for robot in app.robots:
        assert len(robot.links) == len(chain.link_names) and len(robot.spheres) == len(app.plan.robot.spheres.radii)
    # The picked solution at start is the planned one.
    assert app.solution == PLANNED and app.gui_solution.value == "#1 (planned)"


def _rotation(axis, angle):
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def _flange(chain, base, base_z, q):
    """T_world_flange by the chain's definition (chain.py), written out for this test."""
    x, y, yaw = base
    t = np.eye(4)
    t[:3, :3], t[:3, 3] = _rotation([0, 0, 1], yaw), [x, y, base_z]
    movable = iter(q)
    for j, kind in enumerate(chain.joint_types):
        t = t @ chain.origins[j]
        if kind == "revolute":
            motion = np.eye(4)
            motion[:3, :3] = _rotation(chain.axes[j], next(movable))
            t = t @ motion
        if j + 1 == chain.flange:
            return t
    raise AssertionError("no flange")


def _matrix(wxyz):
    w, x, y, z = wxyz / np.linalg.norm(wxyz)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@pytest.mark.parametrize(
    "t, step, weight",
    [(0.0, 0, 0.0), (PLAN_TIMES[1], 1, 0.0), ((PLAN_TIMES[1] + PLAN_TIMES[2]) / 2, 1, 0.5), (500.0, 3, 0.0)],
)
def test_timeline_moves_each_flange_to_the_plans_pose(app, t, step, weight):
    app.set_time(t)
    assert app.time == t
    plan = app.plan
    nxt = min(step + 1, len(PLAN_TIMES) - 1)
    for i, robot in enumerate(app.robots):
        q = (1 - weight) * plan.joints[step, i] + weight * plan.joints[nxt, i]
        base = (1 - weight) * plan.bases[step, i] + weight * plan.bases[nxt, i]
        if i == 0 and step == 1:  # yaw 3.0 -> -3.0: the short way, through pi
            base[2] = 3.0 + weight * (2 * np.pi - 6.0)
        expected = _flange(plan.robot.chain, base, 0.3, q)
        np.testing.assert_allclose(robot.flange.position, expected[:3, 3], atol=1e-6)
        np.testing.assert_allclose(_matrix(np.asarray(robot.flange.wxyz)), expected[:3, :3], atol=1e-6)
    assert app.gui_status.content.startswith(f"**t = {t:.1f} s** of ")


def test_status_names_each_airs_state(app, dome_part):
    ids = dome_part[0].ids
    app.set_time(5.0)
    lines = app.gui_status.content.splitlines()
    # Solution #1 gives air1 tool-paths 0-2, air2 3-5, ...: both start in transition to their first.
    assert lines[1:] == [f"- air1: transition to {ids[0]}", f"- air2: transition to {ids[3]}"]
    app.set_time(app.end)
    assert app.gui_status.content.splitlines()[1:] == ["- air1: done", "- air2: done"]


def test_play_from_the_end_restarts_and_pause_holds(app):
    app.set_time(app.end)
    app.gui_play.value = True  # what a click does
    assert app.playing and app.time < 5.0  # back to the start (the player may have moved it since)
    deadline = time.monotonic() + 10.0
    while app.time < 1.0:  # 30x: a second of the timeline in 1/30 s of play
        assert time.monotonic() < deadline, "the player did not move the timeline"
        time.sleep(0.05)
    app.gui_play.value = True
    held = app.time
    time.sleep(0.3)
    assert not app.playing and app.time == held and app.gui_time.value == held


def test_picking_a_solution_recolours_by_its_allocation(app):
    before = app.gui_front.image.copy()
    app.pick_solution(0)
    for k, line in enumerate(app.toolpath_lines):  # solution 0 alternates
        assert (line.colors == AIR_COLOURS[k % 2]).all()
    assert app.gui_objectives.content == "**#0**: makespan 960, min_distance 0.2"
    assert app.gui_front.image.shape == before.shape and (app.gui_front.image != before).any()
    assert app.gui_status.content.endswith(f"robots: the plan of #{PLANNED}")
    app.pick_solution(1)
    for k, line in enumerate(app.toolpath_lines):  # solution 1 goes in threes
        assert (line.colors == AIR_COLOURS[(k // 3) % 2]).all()
    assert app.gui_objectives.content == "**#1**: makespan 990, min_distance 0.3"


def test_picked_toolpath_shows_its_prerequisites(app, dome_part):
    instance = dome_part[0]
    k = instance.index["L2-P18"]
    prerequisites = set(np.flatnonzero(instance.prerequisites[k]))
    assert len(prerequisites) > 3
    app.pick_solution(PLANNED)
    app.pick_toolpath("L2-P18")
    for j, line in enumerate(app.toolpath_lines):
        own = AIR_COLOURS[(j // 3) % 2]
        if j == k:
            assert (line.colors == PICKED_COLOUR).all() and line.thickness > app.toolpath_lines[0].thickness
        elif j in prerequisites:
            assert (line.colors == PREREQUISITE_COLOUR).all()
        else:  # faded towards white
            assert (line.colors >= own).all() and (line.colors > own).any()
    app.pick_toolpath(None)
    assert all((line.colors == AIR_COLOURS[(j // 3) % 2]).all() for j, line in enumerate(app.toolpath_lines))


def test_layer_toggles_and_sphere_overlay(app, dome_part):
    layer = dome_part[0].layer
    app.set_layer_visible(1, False)
    assert [line.visible for line in app.toolpath_lines] == list(layer != 1)
    app.set_layer_visible(1, True)
    assert all(line.visible for line in app.toolpath_lines)
    assert not any(s.visible for robot in app.robots for s in robot.spheres)
    app.show_spheres(True)
    assert all(s.visible for robot in app.robots for s in robot.spheres)
    app.show_spheres(False)


def test_allocation_alone_moves_the_schedules_rollers(run_dir, dome_part):
    from fpjax.viewer.app import ViewerApp
    from fpjax.viewer.inputs import load_inputs

    instance = dome_part[0]
    viewer = ViewerApp(load_inputs(str(run_dir / "dome.alloc.json")), port=0)
    try:
        assert viewer.robots == [] and viewer.solution == 0  # the chosen one
        viewer.set_time(10.0)  # in the first transition: at the first tool-path's first waypoint
        for i, marker in enumerate(viewer.markers):
            assert marker.visible
            np.testing.assert_allclose(marker.position, instance.toolpath(i).waypoints[0], atol=1e-6)
    finally:
        viewer.stop()


def test_view_command_checks_the_files(run_dir, tmp_path, capsys):
    assert main(["view", str(run_dir), "--no-view"]) == 0
    out = capsys.readouterr().out
    assert out == (
        f"{run_dir / 'dome.alloc.json'}: dome, 2 AIRs, 2 solutions on the front (chosen #0)\n"
        f"{run_dir / 'dome.plan.json'}: 4 steps of solution #1\n"
    )
    assert main(["view", str(run_dir / "dome.alloc.json"), "--no-view"]) == 0
    assert "no plan: the schedule's roller positions move, no robots" in capsys.readouterr().out
    assert main(["view", str(tmp_path), "--no-view"]) == 2
    assert capsys.readouterr().err == (
        f"fpjax: {tmp_path}: no allocation file in the folder (allocation.json or *.alloc.json)\n"
    )
    assert main(["view", str(run_dir / "dome.alloc.json"), str(tmp_path / "none.json"), "--no-view"]) == 2
    assert capsys.readouterr().err == f"fpjax: {tmp_path / 'none.json'}: no such file\n"
