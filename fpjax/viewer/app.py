"""The viewer: a viser server showing the part, its tool-paths coloured by AIR, the robots moving along
the plan, a timeline, the Gantt chart and the Pareto front to pick a solution from.

Everything the page shows is held in handles on the app (`toolpath_lines`, `robots`, the GUI inputs),
so that tests can read the scene without a browser. The methods that change it (`set_time`,
`pick_solution`, `pick_toolpath`, ...) set the GUI input, whose callback redraws: the page and the
Python side go through the same path.

Picking a solution: viser 1.1 passes no click events from its Plotly or image elements, so the front
is a matplotlib scatter with the picked solution marked, and a dropdown of the front picks.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import viser
import viser.transforms as vtf

from fpjax.viewer.figures import GanttImage, render_front, render_gantt
from fpjax.viewer.inputs import ViewInputs
from fpjax.viewer.scene_data import (
    air_colour,
    air_of_toolpaths,
    link_frames,
    link_roles,
    plan_pose_at,
    toolpath_colours,
    toolpath_segments,
)
from fpjax.viewer.schedule_view import air_state, gantt_bars, makespan, roller_position, solution_tasks, tasks_by_air

PART_COLOUR = (205, 205, 210)
ARM_COLOUR = (190, 190, 198)
ROLLER_COLOUR = (40, 40, 40)
LINE_THICKNESS = 0.008  # m
LIFT = 0.004  # m: tool-paths are drawn this far off the surface, along its normals, so that it hides none
SPEEDS = ("1x", "10x", "30x", "100x")
FRAME_SECONDS = 0.05  # the player's tick (20 frames per second)
NO_TOOLPATH = "none"


@dataclass
class RobotNodes:
    """One AIR's scene nodes: a frame per link (its shapes and spheres are children), the flange."""

    links: list[viser.FrameHandle]
    flange: viser.FrameHandle
    spheres: list[viser.IcosphereHandle]


def _pose(node, transform: np.ndarray) -> None:
    node.position = transform[:3, 3]
    node.wxyz = vtf.SO3.from_matrix(transform[:3, :3]).wxyz


def _solution_label(alloc: dict, k: int, planned: int | None) -> str:
    notes = [n for n, on in (("chosen", k == alloc["chosen"]), ("planned", k == planned)) if on]
    return f"#{k}" + (f" ({', '.join(notes)})" if notes else "")


class ViewerApp:
    def __init__(self, inputs: ViewInputs, host: str = "127.0.0.1", port: int = 8080, verbose: bool = True):
        self.inputs = inputs
        self.instance = inputs.part.instance
        self.alloc = inputs.allocation
        self.airs = self.alloc["airs"]
        self.plan = inputs.plan
        self.motions = None  # the plan's motion, when it has one: the robots play it, transitions and all
        if self.plan is not None and self.plan.motion is not None:
            from fpjax.planning.motion_check import plan_motions
            from fpjax.planning.validate import resolve

            self.motions = plan_motions(self.plan, resolve(self.plan, inputs.part, inputs.plan_file or "plan")[0])
        self.server = viser.ViserServer(host=host, port=port, verbose=verbose)
        self.server.scene.set_up_direction("+z")
        self._lock = threading.RLock()  # GUI callbacks and the player run on different threads
        self.time = 0.0
        self.solution = inputs.planned_solution if inputs.planned_solution is not None else self.alloc["chosen"]
        self.picked_toolpath: int | None = None
        self.playing = False
        self._add_part()
        self._add_toolpaths()
        self.robots = [] if self.plan is None else self._add_robots()
        # MODEL.md's o_i(t): where the schedule puts each roller (what moves when there is no plan).
        self.markers = [
            self.server.scene.add_icosphere(
                f"/air{i}/schedule_marker", radius=0.03, color=tuple(int(c) for c in air_colour(i)), visible=False
            )
            for i in range(len(self.airs))
        ]
        self._add_gui()
        self._show_solution(self.solution)
        self._stop = threading.Event()
        self._player = threading.Thread(target=self._play, daemon=True)
        self._player.start()

    @property
    def url(self) -> str:
        host = self.server.get_host()
        return f"http://{'localhost' if host == '0.0.0.0' else host}:{self.server.get_port()}"

    # The scene.
    def _add_part(self) -> None:
        mesh = self.inputs.part.mesh
        points = self.instance.waypoints[self.instance.waypoint_mask]
        if mesh is not None:
            self.server.scene.add_mesh_simple(
                "/part", mesh.vertices, mesh.faces, color=PART_COLOUR, side="double", flat_shading=False
            )
        self.server.scene.add_grid("/ground", width=6.0, height=6.0, cell_size=0.5, position=(0.0, 0.0, 0.0))
        centre = (points.max(0) + points.min(0)) / 2
        span = float(np.max(points.max(0) - points.min(0)))
        self.server.initial_camera.look_at = tuple(centre)
        self.server.initial_camera.position = tuple(centre + np.array([1.2, -1.7, 1.2]) * max(span, 1.0))

    def _add_toolpaths(self) -> None:
        inst = self.instance
        segments = toolpath_segments(inst, LIFT)
        self.toolpath_lines = [
            self.server.scene.add_line_segments(
                f"/toolpaths/layer{inst.layer[k] + 1}/{inst.ids[k]}",
                segments[k],
                colors=(0, 0, 0),
                thickness=LINE_THICKNESS,
            )
            for k in range(inst.n_paths)
        ]

    def _add_robots(self) -> list[RobotNodes]:
        robot = self.plan.robot
        roles = link_roles(robot)
        out = []
        for i in range(len(self.airs)):
            colours = {"base": air_colour(i), "head": air_colour(i), "arm": ARM_COLOUR, "roller": ROLLER_COLOUR}
            links = []
            for j, link in enumerate(robot.chain.link_names):
                name = f"/air{i}/links/{link}"
                links.append(self.server.scene.add_frame(name, show_axes=False))
                for s, shape in enumerate(robot.visuals.get(link, [])):
                    self._add_shape(f"{name}/shape{s}", shape, tuple(int(c) for c in colours[roles[j]]))
            spheres = [
                self.server.scene.add_icosphere(
                    f"/air{i}/links/{robot.spheres.link_names[s]}/sphere{s}",
                    radius=float(robot.spheres.radii[s]),
                    color=(255, 60, 60),
                    opacity=0.35,
                    position=robot.spheres.centers[s],
                    subdivisions=2,
                    visible=False,
                )
                for s in range(len(robot.spheres.radii))
            ]
            flange = self.server.scene.add_frame(f"/air{i}/flange", axes_length=0.12, axes_radius=0.008)
            out.append(RobotNodes(links, flange, spheres))
        return out

    def _add_shape(self, name: str, shape, colour) -> None:
        pose = {"position": shape.origin[:3, 3], "wxyz": vtf.SO3.from_matrix(shape.origin[:3, :3]).wxyz}
        scene = self.server.scene
        if shape.kind == "box":
            scene.add_box(name, color=colour, dimensions=shape.size, **pose)
        elif shape.kind == "cylinder":  # viser's cylinder, like URDF's, runs along its z axis
            scene.add_cylinder(name, radius=shape.radius, height=shape.length, color=colour, **pose)
        elif shape.kind == "sphere":
            scene.add_icosphere(name, radius=shape.radius, color=colour, **pose)
        # meshes are named, not shipped, in a plan's URDF: nothing to draw

    # The panel.
    def _add_gui(self) -> None:
        gui = self.server.gui
        files = Path(self.inputs.allocation_file).name
        if self.plan is not None:
            files += f", {Path(self.inputs.plan_file).name} ({len(self.plan.times)} steps)"
        gui.add_markdown(
            f"**{self.instance.name}**: {self.instance.n_paths} tool-paths, {len(self.airs)} AIRs  \n{files}"
        )
        with gui.add_folder("Timeline"):
            self.gui_time = gui.add_slider("time [s]", min=0.0, max=1.0, step=0.1, initial_value=0.0)
            self.gui_play = gui.add_button("play / pause", icon=viser.Icon.PLAYER_PLAY)
            self.gui_speed = gui.add_dropdown("speed", SPEEDS, initial_value="30x")
            self.gui_status = gui.add_markdown("")
            self.gui_gantt = gui.add_image(np.zeros((8, 8, 3), np.uint8), label="schedule")
        with gui.add_folder("Pareto front"):
            names = self.alloc["objectives"]
            labels = [
                _solution_label(self.alloc, k, self.inputs.planned_solution)
                for k in range(len(self.alloc["solutions"]))
            ]
            self._solution_labels = labels
            self.gui_solution = gui.add_dropdown("solution", labels, initial_value=labels[self.solution])
            self.gui_x = gui.add_dropdown("x", names, initial_value=names[0])
            self.gui_y = gui.add_dropdown("y", names, initial_value=names[1 % len(names)])
            self.gui_objectives = gui.add_markdown("")
            self.gui_front = gui.add_image(np.zeros((8, 8, 3), np.uint8), label="front")
        with gui.add_folder("Tool-paths"):
            self.gui_layers = [gui.add_checkbox(f"layer {z + 1}", True) for z in range(self.instance.n_layers)]
            self.gui_toolpath = gui.add_dropdown(
                "prerequisites of", (NO_TOOLPATH,) + self.instance.ids, initial_value=NO_TOOLPATH
            )
        with gui.add_folder("Robots"):
            self.gui_spheres = gui.add_checkbox("sphere model", False, disabled=self.plan is None)
            self.gui_markers = gui.add_checkbox("schedule markers", self.plan is None)

        self.gui_time.on_update(lambda _: self._show_time(self.gui_time.value))
        self.gui_play.on_click(lambda _: self._toggle_play())
        self.gui_solution.on_update(lambda _: self._show_solution(labels.index(self.gui_solution.value)))
        self.gui_x.on_update(lambda _: self._show_front())
        self.gui_y.on_update(lambda _: self._show_front())
        for z, box in enumerate(self.gui_layers):
            box.on_update(lambda _, z=z: self._show_layer(z))
        self.gui_toolpath.on_update(lambda _: self._show_toolpath_pick())
        self.gui_spheres.on_update(lambda _: self._show_spheres())
        self.gui_markers.on_update(lambda _: self._show_markers())

    # What the callbacks draw.
    def _show_solution(self, k: int) -> None:
        with self._lock:
            self.solution = k
            solution = self.alloc["solutions"][k]
            self.air_of = air_of_toolpaths(self.instance, solution["sequences"])
            planned = self.plan is not None and k == self.inputs.planned_solution
            tasks = solution_tasks(solution, self.instance, self.airs, self.plan.waits if planned else None)
            self.tasks = tasks_by_air(tasks, len(self.airs))
            self.makespan = makespan(tasks)
            last_step = 0.0 if self.plan is None else float(self.plan.times[-1])
            if self.motions:  # the AIRs retract and fold after their last waypoints
                last_step = max([last_step] + [m.pieces[-1].t1 for m in self.motions if m.pieces])
            self.end = math.ceil(max(self.makespan, last_step) * 10) / 10  # the slider's 0.1 s steps
            self.gantt: GanttImage = render_gantt(gantt_bars(tasks, self.airs), [a.name for a in self.airs], self.end)
            self.gui_time.max = self.end
            self._recolour()
            self._show_front()
            values = ", ".join(f"{n} {v:.4g}" for n, v in solution["objectives"].items())
            self.gui_objectives.content = f"**#{k}**: {values}"
            self.gui_time.value = min(self.gui_time.value, self.end)
            self._show_time(self.gui_time.value, force=True)

    def _recolour(self) -> None:
        colours = toolpath_colours(self.instance, self.air_of, self.picked_toolpath)
        for k, line in enumerate(self.toolpath_lines):
            # One colour for the whole line: three.js takes it as sRGB (per-vertex colours would be linear,
            # and show lighter than the AIR's colour).
            line.colors = colours[k]
            line.thickness = LINE_THICKNESS * (2.0 if k == self.picked_toolpath else 1.0)

    def _show_front(self) -> None:
        self.gui_front.image = render_front(self.alloc, self.gui_x.value, self.gui_y.value, self.solution)

    def _show_time(self, t: float, force: bool = False) -> None:
        with self._lock:
            t = float(np.clip(t, 0.0, self.end))
            if t == self.time and not force:
                return
            self.time = t
            if self.plan is not None:
                bases, joints = plan_pose_at(self.plan, t, self.motions)
                frames = link_frames(self.plan.robot, bases, self.plan.base_z, joints)
                flange = self.plan.robot.chain.flange
                for i, nodes in enumerate(self.robots):
                    for j, node in enumerate(nodes.links):
                        _pose(node, frames[i, j])
                    _pose(nodes.flange, frames[i, flange])
            lines = [f"**t = {t:.1f} s** of {self.makespan:.1f} s (makespan of #{self.solution})"]
            for i, air in enumerate(self.airs):
                state = air_state(self.tasks[i], air.transition_time, t)
                lines.append(f"- {air.name}: {state.describe()}")
                marker = roller_position(self.tasks[i], self.instance, air, t)
                if marker is not None:
                    self.markers[i].position = marker
                self.markers[i].visible = self.gui_markers.value and marker is not None
            if self.plan is not None and self.solution != self.inputs.planned_solution:
                lines.append(f"robots: the plan of #{self.inputs.planned_solution}")
            self.gui_status.content = "\n".join(lines)
            self.gui_gantt.image = self.gantt.marked(t)

    def _show_layer(self, z: int) -> None:
        for k in np.flatnonzero(self.instance.layer == z):
            self.toolpath_lines[k].visible = self.gui_layers[z].value

    def _show_toolpath_pick(self) -> None:
        value = self.gui_toolpath.value
        self.picked_toolpath = None if value == NO_TOOLPATH else self.instance.index[value]
        self._recolour()

    def _show_spheres(self) -> None:
        for nodes in self.robots:
            for sphere in nodes.spheres:
                sphere.visible = self.gui_spheres.value

    def _show_markers(self) -> None:
        self._show_time(self.time, force=True)

    # Playing.
    def _toggle_play(self) -> None:
        with self._lock:
            self.playing = not self.playing
            if self.playing and self.time >= self.end:
                self.set_time(0.0)

    def _play(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(FRAME_SECONDS):
            now = time.monotonic()
            with self._lock:  # a pause or a slider move waits for the frame, never lost under it
                if self.playing:
                    # Real seconds since the last frame (drawing takes some): the speed holds.
                    t = min(self.time + (now - last) * float(self.gui_speed.value.rstrip("x")), self.end)
                    self.set_time(t)
                    self.playing = t < self.end
            last = now

    # What a test (or a script) drives: the same paths as the page.
    def set_time(self, t: float) -> None:
        self.gui_time.value = float(np.clip(t, 0.0, self.end))

    def pick_solution(self, k: int) -> None:
        self.gui_solution.value = self._solution_labels[k]

    def pick_toolpath(self, toolpath: str | None) -> None:
        self.gui_toolpath.value = toolpath or NO_TOOLPATH

    def set_layer_visible(self, layer: int, visible: bool) -> None:
        self.gui_layers[layer].value = visible

    def show_spheres(self, visible: bool) -> None:
        self.gui_spheres.value = visible

    def serve_forever(self) -> None:
        """Block until Ctrl-C."""
        try:
            while True:
                time.sleep(1.0)
        except KeyboardInterrupt:
            pass

    def stop(self) -> None:
        self._stop.set()
        self._player.join(timeout=1.0)
        self.server.stop()
