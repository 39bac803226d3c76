"""What the viewer draws, as numpy (no server): tool-path polylines and their colours per solution,
and the robots' link frames at any time by forward kinematics of the plan's joints.

Between two plan steps the joints and the base pose are interpolated linearly (the yaw the short way
round); before the first step the AIRs hold the first step's pose, after the last the last one's.
"""

from __future__ import annotations

import numpy as np

from fpjax.instance import Instance
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.robots import Robot
from fpjax.kinematics.transforms import planar_pose
from fpjax.plan_file import PlanData

AIR_COLOURS = np.array(  # matplotlib's tab10, as RGB bytes
    [[31, 119, 180], [255, 127, 14], [44, 160, 44], [148, 103, 189], [140, 86, 75], [227, 119, 194]], np.uint8
)
PICKED_COLOUR = np.array([0, 0, 0], np.uint8)
PREREQUISITE_COLOUR = np.array([220, 20, 20], np.uint8)
FADE = 0.75  # how far the other tool-paths fade to white while one is picked


def air_colour(i: int) -> np.ndarray:
    return AIR_COLOURS[i % len(AIR_COLOURS)]


def toolpath_segments(instance: Instance, lift: float = 0.0) -> list[np.ndarray]:
    """Per tool-path, its polyline as line segments [M - 1, 2, 3] (real waypoints only), moved `lift`
    metres along the surface normals (when the instance has them) so that the part hides none of it."""
    points = instance.waypoints if instance.normals is None else instance.waypoints + lift * instance.normals
    out = []
    for k in range(instance.n_paths):
        p = points[k, : instance.n_waypoints[k]]
        out.append(np.stack([p[:-1], p[1:]], axis=1))
    return out


def air_of_toolpaths(instance: Instance, sequences: list[list[str]]) -> np.ndarray:
    """[N] int: the AIR each tool-path goes to in a solution."""
    out = np.full(instance.n_paths, -1)
    for i, seq in enumerate(sequences):
        out[[instance.index[p] for p in seq]] = i
    return out


def toolpath_colours(instance: Instance, air_of: np.ndarray, picked: int | None = None) -> np.ndarray:
    """[N, 3] uint8: each tool-path in its AIR's colour; with a picked tool-path (the paper's Fig. 3),
    it in black, its prerequisites in red and every other faded."""
    colours = np.array([air_colour(i) for i in air_of], np.uint8)
    if picked is None:
        return colours
    colours = (colours + FADE * (255 - colours.astype(float))).astype(np.uint8)
    colours[instance.prerequisites[picked]] = PREREQUISITE_COLOUR
    colours[picked] = PICKED_COLOUR
    return colours


def plan_pose_at(plan: PlanData, t: float, motions=None) -> tuple[np.ndarray, np.ndarray]:
    """(bases [n, 3] as x, y, yaw; joints [n, dof]) at time t: on the plan's motion (`motions`, per AIR a
    planning.motion.AirMotion: the transitions as planned) when given, else between the steps' poses."""
    if motions is not None:
        c = np.stack([m.evaluate(np.array([float(t)]))[0][0] for m in motions])
        return c[:, :3], c[:, 3:]
    times = plan.times
    if t <= times[0] or len(times) == 1:
        return plan.bases[0].copy(), plan.joints[0].copy()
    if t >= times[-1]:
        return plan.bases[-1].copy(), plan.joints[-1].copy()
    s = int(np.searchsorted(times, t, side="right")) - 1
    w = (t - times[s]) / (times[s + 1] - times[s])
    b0, b1 = plan.bases[s], plan.bases[s + 1]
    step = b1 - b0
    step[:, 2] = (step[:, 2] + np.pi) % (2 * np.pi) - np.pi  # the yaw the short way round
    joints = plan.joints[s] + w * (plan.joints[s + 1] - plan.joints[s])
    return b0 + w * step, joints


def base_transforms(bases: np.ndarray, base_z: np.ndarray) -> np.ndarray:
    """[n, 4, 4] T_world_base_top: (x, y, base_z), turned by yaw about the world z axis (FORMATS.md)."""
    return np.asarray(planar_pose(bases[:, 0], bases[:, 1], bases[:, 2], base_z))


def link_frames(robot: Robot, bases: np.ndarray, base_z: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """[n, J + 1, 4, 4]: every AIR's link frames in the world (link 0 is base_top)."""
    return np.asarray(link_transforms(robot.chain, joints, base_transforms(bases, base_z)))


def link_roles(robot: Robot) -> list[str]:
    """Per link: `base`, `arm` (up to the flange), `head` (the tool after it) or `roller` (the last),
    so that the drawing can colour the base and head by AIR."""
    last = len(robot.chain.link_names) - 1
    return [
        "base" if j == 0 else "roller" if j == last else "head" if j > robot.chain.flange else "arm"
        for j in range(last + 1)
    ]
