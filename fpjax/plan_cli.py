"""`fpjax plan` (Stage 2 from an allocation file) and `fpjax validate` (the plan validator)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

from fpjax.cli_args import number, whole_number
from fpjax.errors import InputError


def add_plan_parsers(sub) -> None:
    p = sub.add_parser("plan", help="Stage 2: joint angles and base poses for every step of an allocation")
    p.add_argument("allocation", metavar="ALLOC.json")
    p.add_argument(
        "--instance", help="the part (dome, curved or an instance file): default, the one the allocation names"
    )
    p.add_argument(
        "--solution", type=whole_number(0), default=None, help="index into the front (default: the chosen one)"
    )
    p.add_argument("--robot", default="fpjax-6dof", help="built-in robot or URDF file (fpjax-6dof)")
    p.add_argument("--spheres", help="sphere model of a URDF robot (default: NAME.spheres.yml beside it)")
    p.add_argument("--seed", type=whole_number(0), default=0, help="seed of the base search (0)")
    p.add_argument(
        "--steps", type=whole_number(1), default=None, help="plan only the first N steps (a quick look; default: all)"
    )
    p.add_argument("--no-motion", action="store_true", help="plan no transitions between tool-paths (the steps alone)")
    p.add_argument(
        "--motion-limits",
        metavar="FILE",
        help="JSON or YAML of the motion's limits to change (e.g. joint_acceleration: [3, 3, 4, 8, 8, 10]; "
        "docs/model.md, Executable motion)",
    )
    p.add_argument(
        "--numerical-check",
        action="store_true",
        help="an arm without the closed-form inverse kinematics: check candidate bases in batch, numerically, "
        "instead of by the serial search alone (docs/model.md, Base placement)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("-o", "--output", required=True, help="plan file to write (JSON)")
    p.set_defaults(run=cmd_plan)

    v = sub.add_parser(
        "validate", help="recompute every Stage 2 constraint of a plan and of its motion; exit 1 on any violation"
    )
    v.add_argument("plan", metavar="PLAN.json")
    v.add_argument("--instance", help="the part, when not the one the plan names")
    v.add_argument("--all", action="store_true", help="list every violation (default: the first 20)")
    v.set_defaults(run=cmd_validate)

    t = sub.add_parser(
        "trajectory", help="a plan's motion per AIR for controllers: CSV, ROS 2 JointTrajectory YAML, rosbag2"
    )
    t.add_argument("plan", metavar="PLAN.json")
    t.add_argument("--instance", help="the part, when not the one the plan names")
    t.add_argument("--rate", type=number(positive=True), default=100.0, help="samples per second (100)")
    t.add_argument(
        "--format", type=formats, default=None, help=f"any of {','.join(FORMATS)} (all; rosbag with the ros extra)"
    )
    t.add_argument("-o", "--output", required=True, help="folder to write into")
    t.set_defaults(run=cmd_trajectory)


FORMATS = ("csv", "ros2", "rosbag")


def formats(text: str) -> tuple[str, ...]:
    """A comma-separated list of export formats (FORMATS)."""
    import argparse

    got = tuple(f.strip() for f in text.split(",") if f.strip())
    bad = [f for f in got if f not in FORMATS]
    if bad or not got:
        raise argparse.ArgumentTypeError(f"expected some of {','.join(FORMATS)}, got {text!r}")
    return got


def open_named_part(name: str, instance_file: str | None, beside: str, override: str | None):
    """The part a result file names: a built-in, or its instance file relative to the result's folder."""
    from fpjax.parts import open_part

    if override:
        return open_part(override)
    if instance_file:
        path = Path(instance_file)
        return open_part(str(path if path.is_absolute() else Path(beside).resolve().parent / path))
    try:
        return open_part(name)
    except InputError:
        raise InputError(
            beside, "instance", "not a built-in part and no instance_file: give --instance", name
        ) from None


def unreached_reason(u: dict) -> str:
    """A plan report's `unreached` entry's reason, in words."""
    if u["reason"] == "out of reach":
        return "out of reach of " + ("every base pose (proven)" if u["of"] == "every base" else "its base (proven)")
    if u["reason"] == "blocked":
        return "blocked by " + ", ".join(
            f"AIR {b['air']} ({'laying' if b['laying'] else 'holding its pose'})" for b in u["by"]
        )
    return "no solution found (not proven out of reach)"


def report_lines(report: dict, limit: int | None = 20) -> list[str]:
    w = report["worst"]
    lines = ["worst values (bound):"]
    bounds = report.get("bounds", {})
    for name in sorted(w):
        lines.append(f"  {name:26s} {w[name]: .6g}" + (f"  ({bounds[name]:g})" if name in bounds else ""))
    bad = report["violations"]
    if bad:
        lines.append(f"{len(bad)} violation{'s' if len(bad) > 1 else ''}:")
        for row in bad[: limit or len(bad)]:
            at = f" at {row['waypoint']}" if "waypoint" in row else ""
            lines.append(
                f"  step {row['step']} AIR {row['air']}{at}: {row['constraint']} = {row['value']:.6g} (bound {row['bound']:g})"
            )
        if limit and len(bad) > limit:
            lines.append(f"  ... and {len(bad) - limit} more (--all lists them)")
    for u in report.get("unreached", []):
        lines.append(
            f"unreached: AIR {u['air']} tool-path {u['toolpath']} waypoint {u['waypoint']} (step {u['step']})"
            + (f": {unreached_reason(u)}" if "reason" in u else "")
        )
    checked = report.get("checked", {})
    if checked.get("part_model") == "tow bands":
        lines.append(
            "part model: the tool-paths' tow bands (the part names no mesh: its edges, thickness and unlaid areas are not checked)"
        )
    if checked.get("complete") is False:
        done = checked["active_poses"]
        lines.append(f"partial plan: {checked['steps']} steps, {done} of the {checked['waypoints_due']} waypoints")
    lines += motion_lines(report.get("motion"), limit)
    if not report["feasible"]:
        lines.append("NOT feasible")
    elif checked.get("complete") is False:
        lines.append("feasible so far: every constraint holds on the steps planned (not a whole plan)")
    else:
        lines.append("feasible: every constraint holds")
    return lines


def motion_lines(motion: dict | None, limit: int | None = 20) -> list[str]:
    """The motion check's part of a report (motion_check.check_motion), in words."""
    if motion is None:
        return ["motion: not planned (no transitions between tool-paths: the steps alone were checked)"]
    c = motion["checked"]
    lines = [
        f"motion: {c['samples']} samples to {c['end']:.1f} s (at most {c['least_spacing'] * 1e3:.1f} ms apart where fastest), worst values:"
    ]
    for name, value in motion["worst"].items():
        lines.append(f"  {name:26s} {value: .6g}")
    bad = motion["violations"]
    if bad:
        lines.append(f"{len(bad)} motion violation{'s' if len(bad) > 1 else ''}:")
        for row in bad[: limit or len(bad)]:
            if row["constraint"] == "transition_time":
                lines.append(
                    f"  AIR {row['air']} after {row['after']} before {row['before']}: its transition needs "
                    f"{row['value']:.2f} s, has {row['bound']:.2f} s (a wait of {row['wait']:.2f} s would fit it)"
                )
                continue
            if row["constraint"] == "continuity":
                lines.append(
                    f"  {row['time']:.3f} s AIR {row['air']} ({row['doing']}): jumps by {row['value']:.6g} "
                    "(a piece starts away from where the one before ended)"
                )
                continue
            other = f" and AIR {row['other_air']}" if "other_air" in row else ""
            lines.append(
                f"  {row['from']:.3f}-{row['to']:.3f} s AIR {row['air']}{other} ({row['doing']}): {row['constraint']} = "
                f"{row['value']:.6g} (bound {row['bound']:g}) at {row['time']:.3f} s"
            )
        if limit and len(bad) > limit:
            lines.append(f"  ... and {len(bad) - limit} more (--all lists them)")
    if "shifted_makespan" in motion:
        lines.append(
            f"with those waits the makespan would be {motion['shifted_makespan']:.1f} s instead of "
            f"{motion['makespan']:.1f} s (the schedule shifted by them)"
        )
    return lines


def cmd_plan(args) -> int:
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.allocation_cli import relative_to_output
    from fpjax.allocation_file import parse_allocation
    from fpjax.files import read_json
    from fpjax.kinematics.robots import load_robot
    from fpjax.plan_file import read_motion_limits, save_plan
    from fpjax.planning.candidates import PathCheckConfig
    from fpjax.planning.config import PlannerConfig
    from fpjax.planning.motion import DEFAULT_MOTION
    from fpjax.planning.planner import DEFAULT_CONFIG, Planner
    from fpjax.planning.stage2 import plan_solution
    from fpjax.progress import Progress

    data = read_json(args.allocation)
    if not isinstance(data, dict):
        raise InputError(args.allocation, None, "expected a JSON object")
    part = open_named_part(str(data.get("instance")), data.get("instance_file"), args.allocation, args.instance)
    alloc = parse_allocation(data, args.allocation, part.instance)
    k = alloc["chosen"] if args.solution is None else args.solution
    if k >= len(alloc["solutions"]):
        raise InputError(args.allocation, "solutions", f"--solution {k}: the front has {len(alloc['solutions'])}")
    if part.instance.normals is None:
        raise InputError(str(args.instance or data.get("instance")), "normals", "Stage 2 needs surface normals")
    robot = load_robot(args.robot, args.spheres)
    limits = read_motion_limits(args.motion_limits, robot.chain.dof) if args.motion_limits else DEFAULT_MOTION
    t0 = time.perf_counter()
    config = PlannerConfig(check=PathCheckConfig(numerical=True)) if args.numerical_check else DEFAULT_CONFIG
    planner = Planner(part.instance, part.mesh, robot, config)
    scene_seconds = time.perf_counter() - t0
    ref_file = None
    if data.get("instance_file") and not args.instance:
        ref_file = relative_to_output(Path(args.allocation).resolve().parent / data["instance_file"], args.output)
    elif args.instance and args.instance not in ("dome", "curved"):
        ref_file = relative_to_output(Path(args.instance).resolve(), args.output)
    refs = (str(data.get("instance")), ref_file, f"{Path(args.allocation).name}#{k}")
    bar = Progress(part.instance.n_paths, not args.quiet and sys.stderr.isatty(), label="tool-path")
    got = plan_solution(
        planner,
        part,
        alloc["airs"],
        alloc["solutions"][k]["sequences"],
        refs,
        seed=args.seed,
        limits=limits,
        motion=not args.no_motion,
        max_steps=args.steps,
        progress=bar.show,
        file=args.output,
    )
    result, plan, report, sec = got.result, got.plan, got.plan.report, got.seconds
    save_plan(plan, args.output)  # no timings in the file: the same seed writes the same file
    rounds = f" over {got.rounds} rounds (below)" if got.rounds > 1 else ""
    last = "the last round's " if got.rounds > 1 else ""
    print(
        f"{part.instance.name}: solution #{k}, {len(alloc['airs'])} AIRs, {part.instance.n_paths} tool-paths, "
        f"{len(plan.times)} steps{f' (the first {args.steps} only)' if args.steps else ''}, {result.base_moves} base "
        f"moves; planned in {scene_seconds + sec['steps']:.1f} s{rounds} "
        f"(scene {scene_seconds:.1f} s; {last}start poses {result.seconds['start_poses']:.1f} s, steps "
        f"{result.seconds['steps']:.1f} s, of which placing bases {result.seconds['placing']:.1f} s; the first run of a session includes compiling), "
        f"motion (layings and transitions) in {sec['motion']:.1f} s, validated in {sec['check']:.1f} s"
    )
    if plan.waits:  # every one is in the file (`waits`)
        longest = max(plan.waits, key=plan.waits.get)
        scheduled = alloc["solutions"][k]["objectives"].get("makespan")
        print(
            f"waits: {len(plan.waits)} tool-paths wait for a transition that did not fit, "
            f"{sum(plan.waits.values()):.1f} s in all (the longest {plan.waits[longest]:.2f} s, before {longest}); "
            f"makespan {plan.times[-1]:.1f} s"
            + (f" (the allocation's {scheduled:.1f} s)" if scheduled is not None else "")
        )
    if got.fast:
        print(
            f"timed: {len(got.fast)} layings were too fast for the joints ({', '.join(got.fast)}); the later "
            "rounds timed every laying at each candidate base"
        )
    tried = got.rerouted[-1] if got.rerouted else []
    if tried:
        mended = sum(e["clearance"] >= 0.0 for e in tried)
        print(
            f"rerouted: {len(tried)} transitions came within another AIR and were re-planned around it, "
            f"{mended} clear of it now" + (f", {len(tried) - mended} not (below)" if mended < len(tried) else "")
        )
    print("\n".join(report_lines(report)))
    print(f"wrote {args.output}")
    return 0 if report["feasible"] else 1


def cmd_validate(args) -> int:
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.plan_file import load_plan
    from fpjax.planning.motion_check import validate_all

    plan = load_plan(args.plan)
    part = open_named_part(plan.instance, plan.instance_file, args.plan, args.instance)
    report = validate_all(plan, part, args.plan)
    print(f"{args.plan}: {len(plan.times)} steps, {len(plan.airs)} AIRs")
    print("\n".join(report_lines(report, None if args.all else 20)))
    return 0 if report["feasible"] else 1


def cmd_trajectory(args) -> int:
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.plan_file import load_plan
    from fpjax.planning.export import export, have_rosbags
    from fpjax.planning.motion_check import plan_motions
    from fpjax.planning.validate import resolve

    chosen = args.format or FORMATS
    if "rosbag" in chosen and not have_rosbags():
        if args.format is not None:
            raise InputError("--format", None, "rosbag needs the rosbags package: pip install 'fpjax[ros]'", "rosbag")
        chosen = tuple(f for f in chosen if f != "rosbag")
        print("rosbag2 left out: pip install 'fpjax[ros]' for it")
    plan = load_plan(args.plan)
    if plan.motion is None:
        raise InputError(args.plan, "motion", "the plan has no motion to export: plan it again without --no-motion")
    part = open_named_part(plan.instance, plan.instance_file, args.plan, args.instance)
    waypoint_of, _ = resolve(plan, part, args.plan)
    motions = plan_motions(plan, waypoint_of)
    labels = list(part.instance.ids)
    written = export(motions, plan.times, plan.robot.joint_names, labels, args.output, args.rate, chosen)
    for path in written:
        print(f"wrote {path}")
    return 0
