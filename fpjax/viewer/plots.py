"""Matplotlib figures (PNG): a part with its layers, and the prerequisites of one tool-path (the paper's Fig. 3)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")  # files only; never opens a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from fpjax.files import save_figure
from fpjax.instance import Instance  # noqa: E402

LAYER_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")


def plot_part(instance: Instance, mesh, path: str, highlight: str | None = None, title: str | None = None) -> None:
    """Left: the part's mesh and every tool-path, coloured by layer, in 3-D. Right: top view of layers 1
    and 2 with `highlight` (a layer-2 tool-path id) in black and its prerequisites in red."""
    fig = plt.figure(figsize=(13, 5.6))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    if mesh is not None:
        ax3.add_collection3d(Poly3DCollection(mesh.triangles, facecolor="0.85", edgecolor="none", alpha=0.5))
    for k in range(instance.n_paths):
        wp = instance.toolpath(k).waypoints
        colour = LAYER_COLOURS[instance.layer[k] % len(LAYER_COLOURS)]
        ax3.plot(*wp.T, color=colour, lw=1.2)
        ax3.scatter(*wp.T, color=colour, s=4)
    for z in range(instance.n_layers):
        ax3.plot(
            [], [], color=LAYER_COLOURS[z % len(LAYER_COLOURS)], label=f"layer {z + 1} ({instance.layer_sizes[z]})"
        )
    pts = instance.waypoints[instance.waypoint_mask]
    span = (pts.max(0) - pts.min(0)).max() / 2
    mid = (pts.max(0) + pts.min(0)) / 2
    ax3.set(
        xlim=(mid[0] - span, mid[0] + span), ylim=(mid[1] - span, mid[1] + span), zlim=(mid[2] - span, mid[2] + span)
    )
    ax3.set_xlabel("x [m]")
    ax3.set_ylabel("y [m]")
    ax3.set_zlabel("z [m]")
    ax3.view_init(elev=35, azim=-60)
    ax3.legend(loc="upper left", fontsize=8)
    ax3.set_title(title or instance.name)

    ax = fig.add_subplot(1, 2, 2)
    k = instance.index[highlight] if highlight else instance.layer_offsets[min(1, instance.n_layers - 1)]
    prereq = set(np.flatnonzero(instance.prerequisites[k]).tolist())
    for j in range(instance.n_paths):
        if instance.layer[j] > instance.layer[k]:
            continue
        wp = instance.toolpath(j).waypoints
        if j == k:
            ax.plot(wp[:, 0], wp[:, 1], color="black", lw=3, zorder=3)
        elif j in prereq:
            ax.plot(wp[:, 0], wp[:, 1], color="red", lw=2.2, zorder=2)
        else:
            ax.plot(wp[:, 0], wp[:, 1], color=LAYER_COLOURS[instance.layer[j]], lw=0.8, alpha=0.5)
    names = sorted(instance.ids[j] for j in prereq)
    band = f"{names[0]} .. {names[-1]}" if names else "none"
    ax.set_title(f"{instance.ids[k]} (black) rests on {len(prereq)} tool-paths (red): {band}", fontsize=10)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def main(out_dir: str = "docs/images") -> None:
    """Write the pictures of docs/parts.md and docs/robot.md: `python -m fpjax.viewer.plots [DIR]`."""
    import sys
    from pathlib import Path

    from fpjax.surfaces import PAPER_PARTS

    out = Path(sys.argv[1] if len(sys.argv) > 1 else out_dir)
    out.mkdir(parents=True, exist_ok=True)
    for name, paper in PAPER_PARTS.items():
        instance, mesh = paper.build()
        sizes = " + ".join(str(s) for s in instance.layer_sizes)
        plot_part(
            instance,
            mesh,
            str(out / f"{name}.png"),
            highlight="L2-P18",
            title=f"{name} ({paper.paper_case}): {sizes} tool-paths",
        )
        print(f"wrote {out / f'{name}.png'}")

    import numpy as np

    from fpjax.kinematics.robots import load_robot
    from fpjax.viewer.robot_plot import plot_robot

    robot = load_robot("fpjax-6dof")
    plot_robot(robot, str(out / "robot.png"), title="fpjax-6dof at rest (every joint at zero)")
    bent = np.radians([0.0, 60.0, 60.0, 0.0, 45.0, 0.0])
    plot_robot(robot, str(out / "robot-bent.png"), q=bent, title="fpjax-6dof at joints (0, 60, 60, 0, 45, 0) deg")
    print(f"wrote {out / 'robot.png'} and {out / 'robot-bent.png'}")


if __name__ == "__main__":
    main()
