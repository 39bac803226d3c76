"""`fpjax allocate`: Stage 1 from the command line, and the Table 2-like summary it prints."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from fpjax.cli_args import nonnegative_number, positive_number, whole_number
from fpjax.config import DEFAULT_SPEED, OBJECTIVES, AIRSpec, Stage1Config, identical_airs
from fpjax.errors import InputError

UNITS = {"makespan": "s", "min_distance": "m", "consecutive_distance": "m", "reachability": "m"}


def _objectives(text: str) -> tuple[str, ...]:
    names = tuple(t.strip() for t in text.split(",") if t.strip())
    bad = [n for n in names if n not in OBJECTIVES]
    if bad or not names or len(set(names)) != len(names):
        raise argparse.ArgumentTypeError(f"expected distinct names from {','.join(OBJECTIVES)}, got {text!r}")
    return names


def _bases(text: str) -> list[tuple[float, float, float]]:
    try:
        bases = [tuple(float(c) for c in item.split(",")) for item in text.split(";") if item.strip()]
    except ValueError:
        bases = []
    if not bases or any(len(b) != 3 or not np.all(np.isfinite(b)) for b in bases):
        raise argparse.ArgumentTypeError(f"expected x,y,z;x,y,z (one base top centre per AIR), got {text!r}")
    return bases


def add_allocate_parser(sub) -> None:
    p = sub.add_parser("allocate", help="Stage 1: split and order the tool-paths among the AIRs (NSGA-II)")
    p.add_argument("part", metavar="INSTANCE|dome|curved")
    p.add_argument("--airs", type=whole_number(1), default=None, help="number of identical AIRs (2)")
    p.add_argument(
        "--objectives",
        type=_objectives,
        default=None,
        help=f"comma-separated, from {','.join(OBJECTIVES)} (makespan,min_distance,consecutive_distance; with fixed bases also reachability)",
    )
    p.add_argument("--speed", type=positive_number, default=None, help=f"end-effector speed, m/s ({DEFAULT_SPEED})")
    p.add_argument(
        "--transition",
        type=nonnegative_number,
        default=None,
        help="transition time t^t, s (the paper's for a built-in part, else 19.72)",
    )
    p.add_argument("--idle-weight", type=nonnegative_number, default=None, help="idle weight omega (1)")
    p.add_argument("--airs-file", help="JSON with the `airs` list of FORMATS.md, for AIRs that differ")
    p.add_argument(
        "--fixed-bases",
        type=_bases,
        default=None,
        help="fixed bases, x,y,z;x,y,z: the centre of each base's top; each base faces the part's centre",
    )
    p.add_argument(
        "--robot",
        default="fpjax-6dof",
        help="with fixed bases: the arm (built-in or URDF) whose reach limits each AIR's tool-paths (fpjax-6dof)",
    )
    p.add_argument("--spheres", help="sphere model of a URDF robot (default: NAME.spheres.yml beside it)")
    p.add_argument("--population", type=whole_number(1), default=200, help="population size, even (200)")
    p.add_argument("--generations", type=whole_number(0), default=500, help="generations (500)")
    p.add_argument(
        "--seed", type=whole_number(0), default=0, help="random seed (0): the same seed writes the same file"
    )
    p.add_argument(
        "--choose",
        default="ideal",
        help="ideal (nearest the ideal point) or within:X (best min_distance within X %% of the best makespan)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("-o", "--output", required=True, help="allocation file to write (JSON)")
    p.set_defaults(run=cmd_allocate)


def airs_from_args(args, part) -> tuple[AIRSpec, ...]:
    """The AIRs: from --airs-file, or --airs identical ones (mobile, or fixed at --fixed-bases). A fixed
    base given no yaw faces the part's centre (the mean of its waypoints, in x and y)."""
    centre = part.instance.centre_xy
    if args.airs_file:
        clash = [
            flag
            for flag, v in (
                ("--airs", args.airs),
                ("--speed", args.speed),
                ("--transition", args.transition),
                ("--idle-weight", args.idle_weight),
                ("--fixed-bases", args.fixed_bases),
            )
            if v is not None
        ]
        if clash:
            raise InputError(args.airs_file, None, f"--airs-file describes every AIR: drop {', '.join(clash)}")
        from fpjax.allocation_file import read_airs_file

        return read_airs_file(args.airs_file, face=centre)
    n = args.airs if args.airs is not None else (len(args.fixed_bases) if args.fixed_bases else 2)
    if args.fixed_bases is not None and len(args.fixed_bases) != n:
        raise InputError("--fixed-bases", None, f"{len(args.fixed_bases)} bases for {n} AIRs")
    return identical_airs(
        n,
        speed=args.speed if args.speed is not None else DEFAULT_SPEED,
        transition_time=args.transition if args.transition is not None else part.default_transition_time,
        idle_weight=args.idle_weight if args.idle_weight is not None else 1.0,
        positions=args.fixed_bases,
        face=centre,
    )


def summary(result) -> str:
    """The paper's Table 2 for this run: the chosen solution and the best in each objective."""
    names = result.config.objectives
    sols = result.solutions
    rows = [(f"chosen solution (#{result.chosen})", sols[result.chosen])]
    for name in names:
        pick = max if name == "min_distance" else min
        best = pick(range(len(sols)), key=lambda i: sols[i].objectives[name])
        rows.append((f"best {name} (#{best})", sols[best]))
    head = [f"{n} [{UNITS[n]}]" for n in names]
    width = max(len(r[0]) for r in rows) + 2
    lines = ["".ljust(width) + "  ".join(h.rjust(max(len(h), 10)) for h in head)]
    for label, sol in rows:
        cells = [
            f"{sol.objectives[n]:.{1 if n in ('makespan', 'reachability') else 3}f}".rjust(max(len(h), 10))
            for n, h in zip(names, head)
        ]
        lines.append(label.ljust(width) + "  ".join(cells))
    lb = result.lower_bound
    best_t = min(s.objectives.get("makespan", np.inf) for s in sols) if "makespan" in names else None
    chosen_t = sols[result.chosen].objectives.get("makespan")
    same = len({(a.speed, a.transition_time) for a in result.airs}) == 1
    work = "work / n" if same else "work shared fractionally"
    line = f"lower bound on makespan {lb['makespan']:.1f} s ({work} {lb['work']:.1f} s, prerequisite chain {lb['chain']:.1f} s)"
    if best_t is not None:
        best_gap, chosen_gap = (round(100 * (t / lb["makespan"] - 1), 2) + 0.0 for t in (best_t, chosen_t))  # no -0.00
        line += f"; gap: best {best_gap:.2f} %, chosen {chosen_gap:.2f} %"
    lines.append(line)
    rate = result.evaluations / max(result.run_seconds, 1e-9)
    lines.append(
        f"front: {len(sols)} solution{'' if len(sols) == 1 else 's'}; {result.evaluations:,} evaluations in {result.run_seconds:.1f} s "
        f"({rate:,.0f} per second), after {result.compile_seconds:.1f} s of compiling"
    )
    return "\n".join(lines)


def cmd_allocate(args) -> int:
    import fpjax.allocation  # noqa: F401  (float64 for the reported numbers)
    from fpjax.allocation.run import allocate
    from fpjax.allocation_file import save_allocation
    from fpjax.parts import open_part

    part = open_part(args.part)
    airs = airs_from_args(args, part)
    fixed = all(not a.mobile for a in airs)
    if any(not a.mobile for a in airs) and not fixed:
        raise InputError(args.airs_file or "--fixed-bases", None, "give every AIR a fixed base, or none")
    objectives = args.objectives or (
        ("makespan", "min_distance", "consecutive_distance") + (("reachability",) if fixed else ())
    )
    if not fixed and (args.robot != "fpjax-6dof" or args.spheres):
        flag = "--robot" if args.robot != "fpjax-6dof" else "--spheres"
        raise InputError(flag, None, "the arm's reach limits fixed bases only: give --fixed-bases or drop it")
    if "reachability" in objectives and not fixed:
        raise InputError("--objectives", None, "reachability needs fixed bases (--fixed-bases or an airs file)")
    if args.population % 2 or args.population < 4:
        raise InputError("--population", None, f"must be even and at least 4, got {args.population}")
    if not (args.choose == "ideal" or (args.choose.startswith("within:") and _is_number(args.choose[7:]))):
        raise InputError("--choose", None, f"expected ideal or within:X, got {args.choose!r}")
    if args.choose.startswith("within:") and not {"makespan", "min_distance"} <= set(objectives):
        raise InputError("--choose", None, "within:X needs the objectives makespan and min_distance")
    config = Stage1Config(
        objectives=objectives,
        population=args.population,
        generations=args.generations,
        seed=args.seed,
        choose=args.choose,
    )
    reachable, reach_lines = _fixed_reach(args, part.instance, airs) if fixed else (None, [])
    result = allocate(part.instance, airs, config, progress=not args.quiet and sys.stderr.isatty(), reachable=reachable)
    if reachable is not None:
        result.extra["reach"] = {
            "robot": args.robot,
            "out_of_reach": {
                a.name: [part.instance.ids[k] for k in np.flatnonzero(~reachable[i])] for i, a in enumerate(airs)
            },
        }
    ref, ref_file = (
        (args.part, None) if part.paper else (part.instance.name, relative_to_output(args.part, args.output))
    )
    save_allocation(result, args.output, ref, ref_file)
    n = len(airs)
    print(
        f"{part.instance.name}: {n} AIR{'s' if n > 1 else ''}, objectives {', '.join(objectives)}; population {config.population}, {config.generations} generations, seed {config.seed}"
    )
    for line in reach_lines:
        print(line)
    if result.solutions[0].out_of_reach:
        print(
            f"warning: no allocation found keeps every tool-path in reach: the front's solutions each give "
            f"{result.solutions[0].out_of_reach} to an AIR that cannot reach them (more generations may find one)"
        )
    print(summary(result))
    print(f"wrote {args.output}")
    return 0


def _fixed_reach(args, instance, airs):
    """([n, N] which AIR may lay which tool-path, the lines saying so) for fixed bases."""
    from fpjax.kinematics.reach import JOINT_MARGIN, REACH_FRACTION, fixed_base_reach
    from fpjax.kinematics.robots import load_robot

    if instance.normals is None:
        return None, ["reach: the instance has no normals, so no tool-path is held out of an AIR's reach"]
    robot = load_robot(args.robot, args.spheres)
    mask, nobody = fixed_base_reach(instance, robot, [a.position for a in airs])
    counts = ", ".join(f"{a.name} {int(mask[i].sum())}" for i, a in enumerate(airs))
    lines = [
        f"reach ({robot.name}: {100 * REACH_FRACTION:.0f} % of its stretch, joints 2, 3 and 5 "
        f"{np.degrees(JOINT_MARGIN):.0f} deg inside their limits): tool-paths each fixed AIR may lay: "
        f"{counts} of {instance.n_paths}"
    ]
    if nobody:
        lines.append(
            f"warning: {len(nobody)} tool-path{'s are' if len(nobody) > 1 else ' is'} out of every base's reach "
            f"(left to any AIR; Stage 2 will report them unreached): {', '.join(nobody)}"
        )
    return mask, lines


def _is_number(text: str) -> bool:
    try:
        return float(text) >= 0
    except ValueError:
        return False


def relative_to_output(instance_path, output: str) -> str:
    """The instance file's path as the allocation file records it: relative to the output's folder."""
    import os

    return os.path.relpath(Path(instance_path).resolve(), Path(output).resolve().parent)
