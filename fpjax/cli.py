"""The `fpjax` command. Bad input prints one line naming the file, key and value, and exits 2."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fpjax import __version__
from fpjax.cli_args import degrees_list, positive_number
from fpjax.errors import InputError

DEFAULT_SPEED = 0.1  # m/s (paper, Table 1)


class _Parser(argparse.ArgumentParser):
    """Bad arguments: one line (`fpjax COMMAND: error: ...`) and exit status 2, no usage dump."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


def describe_part(part, speed: float, transition_time: float | None) -> str:
    """The summary `fpjax info` prints: layers, lengths, single-AIR time and prerequisites."""
    inst = part.instance
    t_t = part.default_transition_time if transition_time is None else transition_time
    origin = f"built-in, the paper's {part.paper.paper_case}" if part.paper else "instance file"
    lines = [f"{inst.name}: {inst.n_paths} tool-paths in {inst.n_layers} layers ({origin})"]
    for z, (offset, size) in enumerate(zip(inst.layer_offsets, inst.layer_sizes)):
        rows = slice(offset, offset + size)
        wp = inst.n_waypoints[rows]
        count = f"{wp.min()}" if wp.min() == wp.max() else f"{wp.min()}-{wp.max()}"
        lines.append(f"  layer {z + 1}: {size} tool-paths, {count} waypoints, {inst.lengths[rows].sum():.3f} m")
    lines.append(
        f"total length {inst.lengths.sum():.3f} m; waypoint spacing median {inst.median_spacing:.4f} m; "
        f"tow width {inst.tow_width:g} m"
    )
    single = inst.single_air_time(speed, t_t)
    paper = f" (paper: {part.paper.paper_single_air_time:g} s)" if part.paper and speed == DEFAULT_SPEED else ""
    lines.append(f"single-AIR time {single:.1f} s at {speed:g} m/s with transition {t_t:g} s{paper}")
    counts = inst.prerequisites.sum(axis=1)
    source = "given in the file" if inst.prerequisites_given else "from geometry"
    per_layer = ", ".join(
        f"layer {z + 1} mean {counts[o : o + s].mean():.1f} max {counts[o : o + s].max()}"
        for z, (o, s) in enumerate(zip(inst.layer_offsets, inst.layer_sizes))
        if z > 0
    )
    lines.append(
        f"prerequisites per tool-path ({source}): mean {counts.mean():.2f}, max {counts.max()}"
        + (f" ({per_layer})" if per_layer else "")
    )
    return "\n".join(lines)


def cmd_info(args) -> int:
    from fpjax.parts import open_part

    print(describe_part(open_part(args.part), args.speed, args.transition))
    return 0


def cmd_export(args) -> int:
    from fpjax.files import write_bytes_atomic
    from fpjax.instance_file import save_instance
    from fpjax.parts import open_part

    part = open_part(args.part)
    mesh = None if args.no_mesh else args.mesh or str(Path(args.output).with_suffix(".stl"))
    if mesh:  # first the mesh, then the file that names it
        suffix = Path(mesh).suffix.lstrip(".").lower() or "stl"
        write_bytes_atomic(mesh, part.mesh.export(file_type=suffix))
        print(f"wrote {mesh} ({len(part.mesh.faces)} triangles)")
    save_instance(part.instance, args.output, mesh=mesh)
    print(f"wrote {args.output} ({part.instance.n_paths} tool-paths{', naming its mesh' if mesh else ''})")
    return 0


def cmd_toolpaths(args) -> int:
    from fpjax.instance_file import save_instance
    from fpjax.parts import Part
    from fpjax.toolpaths import load_mesh, toolpaths_from_mesh

    mesh = load_mesh(args.mesh)
    name = args.name or Path(args.mesh).stem
    instance = toolpaths_from_mesh(
        mesh, args.angles, tow_width=args.tow_width, spacing=args.spacing, name=name, source=args.mesh
    )
    save_instance(instance, args.output, mesh=args.mesh)  # the file names its mesh: Stage 2 models the part by it
    print(describe_part(Part(instance, mesh, None), DEFAULT_SPEED, None))
    print(f"wrote {args.output}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fpjax", description="Multi-robot collaborative fiber placement planner.")
    parser.add_argument("--version", action="version", version=f"fpjax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_Parser)

    info = sub.add_parser("info", help="summarise a part: layers, lengths, single-AIR time, prerequisites")
    info.add_argument("part", metavar="INSTANCE|dome|curved")
    info.add_argument("--speed", type=positive_number, default=DEFAULT_SPEED, help="end-effector speed, m/s (0.1)")
    info.add_argument(
        "--transition",
        type=positive_number,
        default=None,
        help="transition time t^t, s (the paper's for a built-in part, else 19.72)",
    )
    info.set_defaults(run=cmd_info)

    export = sub.add_parser("export", help="write a built-in part as an instance file (and its mesh)")
    export.add_argument("part", choices=["dome", "curved"])
    export.add_argument("-o", "--output", required=True, help="instance file to write (JSON)")
    where = export.add_mutually_exclusive_group()
    where.add_argument(
        "--mesh", help="the part's mesh file to write (STL, OBJ, PLY by extension; default: OUTPUT with .stl)"
    )
    where.add_argument(
        "--no-mesh", action="store_true", help="write no mesh (Stage 2 then models the part by its tow bands)"
    )
    export.set_defaults(run=cmd_export)

    tp = sub.add_parser("toolpaths", help="tool-paths from a mesh: one layer per ply angle")
    tp.add_argument("mesh", metavar="PART.stl")
    tp.add_argument(
        "--angles",
        type=degrees_list("0,90,45,-45"),
        default=[0.0, 90.0, 45.0, -45.0],
        help="ply angles in degrees about +z from +x, one layer each, laid in this order (0,90,45,-45); write --angles=-45,45 when the first is negative",
    )
    tp.add_argument(
        "--tow-width", type=positive_number, default=0.0762, help="tow band width and plane spacing, m (0.0762)"
    )
    tp.add_argument("--spacing", type=positive_number, default=0.08, help="largest waypoint spacing, m (0.08)")
    tp.add_argument("--name", help="the part's name (default: the file's stem)")
    tp.add_argument("-o", "--output", required=True, help="instance file to write (JSON)")
    tp.set_defaults(run=cmd_toolpaths)

    from fpjax.allocation_cli import add_allocate_parser  # the stage's own options live with it

    add_allocate_parser(sub)
    from fpjax.plan_cli import add_plan_parsers

    add_plan_parsers(sub)
    from fpjax.robot_cli import add_robot_parser

    add_robot_parser(sub)
    from fpjax.view_cli import add_view_parser

    add_view_parser(sub)

    ex = sub.add_parser("experiment", help="run one of the paper's case studies (experiments/): both stages, report")
    ex.add_argument("name", metavar="NAME", help="case_study_1, case_study_2, case_study_3 or igd_convergence")
    size = ex.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="about a minute (what the tests run)")
    size.add_argument("--full", action="store_true", help="a larger search, meant for a GPU")
    ex.add_argument("--out", help="run folder (default runs/NAME, runs/NAME-quick or runs/NAME-full)")
    ex.set_defaults(run=cmd_experiment)
    return parser


def cmd_experiment(args) -> int:
    import dataclasses
    import importlib

    try:
        from experiments import STUDIES
    except ImportError as err:  # installed without the experiments package
        raise InputError("experiments", None, f"the experiments package is not installed ({err})") from None
    if args.name not in STUDIES:
        raise InputError("NAME", None, f"unknown study {args.name!r}; one of {', '.join(STUDIES)}")
    study = importlib.import_module(f"experiments.{args.name}")
    config = study.CONFIGS["quick" if args.quick else "full" if args.full else "default"]
    if args.out:
        config = dataclasses.replace(config, out=args.out)
    return study.main(config)


def main(argv: list[str] | None = None) -> int:
    """The `fpjax` command. Run as the program (no argv), it keeps compiled functions on disk for the
    next run (fpjax/compile_cache.py); called from Python, it leaves JAX's settings as they are."""
    if argv is None:
        from fpjax.compile_cache import enable

        enable()
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # bad arguments (status 2) or --help / --version (status 0)
        return int(stop.code or 0)
    try:
        return args.run(args)
    except InputError as err:
        print(f"fpjax: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
