"""A robot at one configuration as a PNG: its links (URDF boxes and cylinders), frames and spheres."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; never opens a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from fpjax.files import save_figure
from fpjax.kinematics.fk import link_transforms  # noqa: E402
from fpjax.kinematics.robots import Robot  # noqa: E402
from fpjax.kinematics.spheres import world_centers  # noqa: E402

BODY_COLOURS = ("tab:gray", "tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown")


def _box_faces(t, size):
    hx, hy, hz = np.asarray(size) / 2
    corners = np.array([[x, y, z] for x in (-hx, hx) for y in (-hy, hy) for z in (-hz, hz)])
    world = corners @ t[:3, :3].T + t[:3, 3]
    quads = [(0, 1, 3, 2), (4, 5, 7, 6), (0, 1, 5, 4), (2, 3, 7, 6), (0, 2, 6, 4), (1, 3, 7, 5)]
    return [world[list(q)] for q in quads]


def _cylinder_faces(t, radius, length, sides=16):
    a = np.linspace(0, 2 * np.pi, sides + 1)
    ring = np.stack([radius * np.cos(a), radius * np.sin(a)], axis=1)
    faces = []
    for k in range(sides):
        quad = np.array(
            [
                [*ring[k], -length / 2],
                [*ring[k + 1], -length / 2],
                [*ring[k + 1], length / 2],
                [*ring[k], length / 2],
            ]
        )
        faces.append(quad @ t[:3, :3].T + t[:3, 3])
    return faces


def plot_robot(robot: Robot, path: str, q=None, title: str | None = None, spheres: bool = True) -> None:
    """Left: the links at configuration q (rest pose by default) with the sphere model; right: the side
    view (x-z) with link frames and the heights of the flange and the roller's centre."""
    q = np.zeros(robot.chain.dof) if q is None else np.asarray(q, dtype=np.float64)
    t = np.asarray(link_transforms(robot.chain, q))
    centers = np.asarray(world_centers(robot.spheres, t))
    bodies = robot.chain.bodies
    fig = plt.figure(figsize=(12, 6.4))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    for index, name in enumerate(robot.chain.link_names):
        colour = BODY_COLOURS[bodies[index] % len(BODY_COLOURS)]
        for shape in robot.visuals.get(name, []):
            m = t[index] @ shape.origin
            if shape.kind == "box":
                faces = _box_faces(m, shape.size)
            elif shape.kind == "cylinder":
                faces = _cylinder_faces(m, shape.radius, shape.length)
            else:
                continue
            ax.add_collection3d(Poly3DCollection(faces, facecolor=colour, edgecolor="none", alpha=0.35))
    origins = t[:, :3, 3]
    ax.plot(*origins.T, color="k", lw=1.5, marker="o", ms=3)
    if spheres:
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 14), np.linspace(0, np.pi, 8))
        for centre, radius, link in zip(centers, robot.spheres.radii, robot.spheres.link):
            colour = BODY_COLOURS[bodies[link] % len(BODY_COLOURS)]
            ax.plot_wireframe(
                centre[0] + radius * np.cos(u) * np.sin(v),
                centre[1] + radius * np.sin(u) * np.sin(v),
                centre[2] + radius * np.cos(v),
                color=colour,
                lw=0.4,
                alpha=0.8,
            )
    lo = np.minimum(origins.min(axis=0), -robot.base_size[2]) - 0.3
    hi = origins.max(axis=0) + 0.3
    span = (hi - lo).max() / 2
    mid = (hi + lo) / 2
    ax.set(
        xlim=(mid[0] - span, mid[0] + span), ylim=(mid[1] - span, mid[1] + span), zlim=(mid[2] - span, mid[2] + span)
    )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{robot.name}: links and {len(robot.spheres.radii)} spheres")

    side = fig.add_subplot(1, 2, 2)
    for centre, radius, link in zip(centers, robot.spheres.radii, robot.spheres.link):
        colour = BODY_COLOURS[bodies[link] % len(BODY_COLOURS)]
        side.add_patch(plt.Circle((centre[0], centre[2]), radius, fill=False, color=colour, lw=1.0))
    side.plot(origins[:, 0], origins[:, 2], color="k", marker="o", ms=3, lw=1.5)
    for index in (robot.chain.flange, len(origins) - 1):
        name = robot.chain.link_names[index]
        side.annotate(
            f"{name}: z = {origins[index, 2]:.3f} m",
            origins[index, [0, 2]],
            xytext=(12, 0),
            textcoords="offset points",
            va="center",
        )
    bx, by, bz = robot.base_size
    side.add_patch(plt.Rectangle((-bx / 2, -bz), bx, bz, color="tab:gray", alpha=0.3))
    side.set_aspect("equal")
    reach = np.abs(centers[:, 0]).max() + robot.spheres.radii.max() + 0.05
    side.set_xlim(-max(1.0, reach), max(1.0, reach))  # symmetric, the whole arm in view
    side.set_xlabel("x [m]")
    side.set_ylabel("z above base_top [m]")
    side.set_title("side view (x-z)")
    side.grid(alpha=0.3)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
