"""Schedule and front figures (matplotlib): the Gantt chart and the Pareto front, drawn on an axes
(the experiments' PNGs) or rendered to RGB arrays for the viewer's panel, with the current time and the
picked solution marked."""

from __future__ import annotations

from dataclasses import dataclass

import matplotlib

matplotlib.use("Agg")  # files and arrays only; never opens a window
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from fpjax.allocation_cli import UNITS  # noqa: E402
from fpjax.viewer.schedule_view import Bar  # noqa: E402

BAR_COLOURS = {"laying": "tab:blue", "transition": "0.75", "idle": "tab:red"}
MARKER_RGB = (0, 0, 0)


def draw_gantt(ax, bars: list[Bar], air_names: list[str]) -> None:
    """One row per AIR: laying (blue), transition (grey), idle (red)."""
    for bar in bars:
        ax.barh(bar.air, bar.end - bar.begin, left=bar.begin, color=BAR_COLOURS[bar.kind], height=0.6)
    ax.set_yticks(range(len(air_names)), air_names)
    ax.set_ylim(len(air_names) - 0.5, -0.5)  # the first AIR on top
    ax.set_xlabel("time [s]")
    ax.set_title("laying (blue), transition (grey), idle (red)", fontsize=9)


def draw_front(ax, x: np.ndarray, y: np.ndarray, x_name: str, y_name: str, chosen: int, picked: int | None = None):
    """The front's solutions, the chosen one ringed in red and the picked one (if any) filled in orange."""
    ax.scatter(x, y, s=14, color="tab:blue", label="front")
    ax.scatter([x[chosen]], [y[chosen]], s=70, facecolor="none", edgecolor="tab:red", label="chosen")
    if picked is not None:
        ax.scatter([x[picked]], [y[picked]], s=40, color="tab:orange", label=f"#{picked}", zorder=3)
    ax.set_xlabel(f"{x_name} [{UNITS[x_name]}]")
    ax.set_ylabel(f"{y_name} [{UNITS[y_name]}]")
    ax.grid(alpha=0.3)


def _pixels(fig) -> np.ndarray:
    fig.canvas.draw()
    image = np.array(fig.canvas.buffer_rgba())[..., :3]
    plt.close(fig)
    return image


@dataclass(frozen=True)
class GanttImage:
    """A rendered Gantt chart and where its time axis lies in pixels."""

    image: np.ndarray  # [H, W, 3] uint8
    t_range: tuple[float, float]  # s: the axis limits
    column_range: tuple[float, float]  # the pixel columns of t_range
    row_range: tuple[int, int]  # the pixel rows of the axes (top, bottom)

    def column(self, t: float) -> int:
        (t0, t1), (c0, c1) = self.t_range, self.column_range
        return int(round(c0 + (np.clip(t, t0, t1) - t0) / (t1 - t0) * (c1 - c0)))

    def marked(self, t: float) -> np.ndarray:
        """The image with a vertical line at time t (cheap: no redrawing while the timeline plays)."""
        out = self.image.copy()
        c, (top, bottom) = self.column(t), self.row_range
        out[top:bottom, max(c - 1, 0) : c + 2] = MARKER_RGB
        return out


def render_gantt(bars: list[Bar], air_names: list[str], end: float, size=(6.4, 2.2), dpi: int = 100) -> GanttImage:
    fig, ax = plt.subplots(figsize=(size[0], size[1] + 0.3 * max(len(air_names) - 2, 0)), dpi=dpi)
    draw_gantt(ax, bars, air_names)
    t_range = (min([0.0] + [b.begin for b in bars]), max(end, 1e-9))
    ax.set_xlim(*t_range)
    fig.tight_layout()
    fig.canvas.draw()
    height = fig.canvas.get_width_height()[1]
    (c0, y0), (c1, y1) = ax.transData.transform([(t_range[0], len(air_names) - 0.5), (t_range[1], -0.5)])
    # Display coordinates count from the bottom, image rows from the top.
    rows = (int(height - max(y0, y1)), int(height - min(y0, y1)))
    return GanttImage(_pixels(fig), t_range, (float(c0), float(c1)), rows)


def render_front(alloc: dict, x_name: str, y_name: str, picked: int, size=(4.2, 3.2), dpi: int = 100) -> np.ndarray:
    """[H, W, 3] uint8: the front on two objectives, the picked solution marked."""
    values = {n: np.array([s["objectives"][n] for s in alloc["solutions"]]) for n in (x_name, y_name)}
    fig, ax = plt.subplots(figsize=size, dpi=dpi)
    draw_front(ax, values[x_name], values[y_name], x_name, y_name, alloc["chosen"], picked)
    ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    return _pixels(fig)
