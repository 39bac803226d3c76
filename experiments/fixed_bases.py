"""How many fixed AIRs the dome needs: n bases in a ring about its axis, each facing it, over the ring's
radius, the base tops' height (0.3 m: standing on the floor; higher: on a pedestal) and its turn about the
axis; for each n, the most tool-paths the bases reach together, by the reach test Stage 1 uses for fixed
bases (fpjax.kinematics.reach.reachable_toolpaths, with its planning margins, and again without them).
Every ring keeps the base boxes outside the fixture (the part's footprint, docs/model.md).

The answer behind Comparison 1 of case study 3: two fixed AIRs cannot lay the whole dome wherever they
stand; four 1.1 m out on the floor can.

    python -m experiments.fixed_bases [--quick]
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass

import numpy as np

from experiments.common import RunFolder, cli, command_line, markdown_table, study_folder
from fpjax.files import write_json_atomic, write_text_atomic

ANGLES = 24  # candidate bases every 15 deg about the axis: every ring below is made of them
RIM = 0.45  # m: the dome's rim from its axis (docs/parts.md)


@dataclass(frozen=True)
class Config:
    airs: tuple[int, ...] = (2, 3, 4)
    radii: tuple[float, ...] = (0.66, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3)  # m from the axis
    heights: tuple[float, ...] = (0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.5)  # m: the base top above the floor
    mode: str = "default"
    out: str | None = None

    @property
    def folder(self) -> str:
        return study_folder("fixed_bases", self.mode, self.out)


DEFAULT = Config()
QUICK = dataclasses.replace(DEFAULT, radii=(0.9, 1.1), heights=(0.3,), mode="quick")
CONFIGS = {"default": DEFAULT, "quick": QUICK, "full": DEFAULT}  # the default grid is already the whole study


def candidate_reach(radii, heights, margins: bool = True) -> np.ndarray:
    """[R, Z, ANGLES, N] bool: tool-path k reached from the base top at radius r, height z, angle a."""
    import fpjax.allocation  # noqa: F401  (float64)
    from fpjax.kinematics.reach import reachable_toolpaths
    from fpjax.kinematics.robots import load_robot
    from fpjax.parts import open_part

    instance = open_part("dome").instance
    a = 2 * np.pi * np.arange(ANGLES) / ANGLES
    tops = [[r * np.cos(t), r * np.sin(t), z] for r in radii for z in heights for t in a]
    if margins:
        mask = reachable_toolpaths(instance, load_robot(), tops)
    else:
        mask = reachable_toolpaths(instance, load_robot(), tops, fraction=1.0, margin=0.0)
    return mask.reshape(len(radii), len(heights), ANGLES, instance.n_paths)


def best_rings(reach: np.ndarray, n: int, radii, heights) -> dict:
    """The ring of n bases (every radius, height and turn) that reaches the most tool-paths together; of
    those, the lowest (on the floor where one is), then the farthest from the part."""
    best = {"reached": -1, "height": 0.0, "radius": 0.0}
    for i, r in enumerate(radii):
        for j, z in enumerate(heights):
            for turn in range(ANGLES // n):  # turns beyond 360/n deg repeat the same rings
                ring = turn + np.arange(n) * (ANGLES // n)
                reached = int(reach[i, j, ring].any(axis=0).sum())
                if (reached, -z, r) > (best["reached"], -best["height"], best["radius"]):
                    best = {"reached": reached, "radius": r, "height": z, "turn_deg": 360.0 * turn / ANGLES}
    return best


def main(config: Config = DEFAULT) -> int:
    """The best ring for each number of AIRs, with and without the reach test's margins; report.md."""
    from fpjax.kinematics.robots import load_robot
    from fpjax.planning.problem import CLEARANCE_MARGIN

    if any(n <= 0 or ANGLES % n for n in config.airs):
        raise ValueError(f"numbers of AIRs must divide {ANGLES}: {config.airs}")
    # Facing the axis, a base box's near face is half its side nearer than its centre: it stays off the
    # footprint (the rim, RIM m out) with the solver's margin.
    side = float(load_robot().base_size[0]) / 2
    bad = [r for r in config.radii if r - side < RIM + CLEARANCE_MARGIN]
    if bad:
        raise ValueError(f"radii {bad} m put a base box over the dome's footprint (rim {RIM} m, half box {side} m)")
    run = RunFolder(config.folder)
    with_margins = candidate_reach(config.radii, config.heights)
    exact = candidate_reach(config.radii, config.heights, margins=False)
    rows = []
    for n in config.airs:
        got = best_rings(with_margins, n, config.radii, config.heights)
        rows.append({"airs": n, "margins": got, "no_margins": best_rings(exact, n, config.radii, config.heights)})
    write_json_atomic(run / "rings.json", rows)
    lines = [
        "# How many fixed AIRs the dome needs",
        "",
        f"Made by `{command_line('fixed_bases', config.mode)}`. Rings of bases about the dome's axis, each "
        f"facing it: radius {', '.join(map(str, config.radii))} m, base top at "
        f"{', '.join(map(str, config.heights))} m above the floor, turned in {360 // ANGLES} deg steps. "
        "Reached: the tool-paths whose every waypoint some base of the ring reaches (80 in all), by Stage 1's "
        "reach test with its margins (97 % of the stretch, 2 deg inside the limits of joints 2, 3 and 5) "
        "and without them. Collisions aside: a ring that reaches everything still has to be planned.",
        "",
        markdown_table(
            ["AIRs", "reached (margins)", "at radius, height, turn", "reached (no margins)", "at"],
            [
                [
                    str(r["airs"]),
                    str(r["margins"]["reached"]),
                    _where(r["margins"]),
                    str(r["no_margins"]["reached"]),
                    _where(r["no_margins"]),
                ]
                for r in rows
            ],
        ),
        "",
    ]
    write_text_atomic(run / "report.md", "\n".join(lines))
    print("\n".join(lines))
    print(f"wrote {run / 'report.md'}")
    return 0


def _where(best: dict) -> str:
    return f"{best['radius']} m, {best['height']} m, {best['turn_deg']:.0f} deg"


if __name__ == "__main__":
    sys.exit(cli("fixed_bases", CONFIGS, main))
