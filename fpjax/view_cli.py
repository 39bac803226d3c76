"""`fpjax view RUN_DIR | ALLOC.json [PLAN.json]`: the interactive viewer (fpjax/viewer/app.py)."""

from __future__ import annotations

from pathlib import Path

from fpjax.cli_args import whole_number


def add_view_parser(sub) -> None:
    p = sub.add_parser("view", help="the viewer in a browser: part, tool-paths, robots along the plan, schedule, front")
    p.add_argument("files", nargs="+", metavar="RUN_DIR | ALLOC.json [PLAN.json]")
    p.add_argument(
        "--port", type=whole_number(0, 65535), default=8080, help="port to serve on, 0 for any free one (8080)"
    )
    p.add_argument("--host", default="127.0.0.1", help="address to serve on; 0.0.0.0 for other machines (127.0.0.1)")
    p.add_argument("--no-view", action="store_true", help="read and check the files, print what would be shown, exit")
    p.set_defaults(run=cmd_view)


def describe_inputs(inputs) -> str:
    alloc = inputs.allocation
    lines = [
        f"{inputs.allocation_file}: {inputs.part.instance.name}, {len(alloc['airs'])} AIRs, "
        f"{len(alloc['solutions'])} solutions on the front (chosen #{alloc['chosen']})"
    ]
    if inputs.plan is None:
        lines.append("no plan: the schedule's roller positions move, no robots")
    else:
        solution = "" if inputs.planned_solution is None else f" of solution #{inputs.planned_solution}"
        lines.append(f"{inputs.plan_file}: {len(inputs.plan.times)} steps{solution}")
    return "\n".join(lines)


def cmd_view(args) -> int:
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.errors import InputError
    from fpjax.viewer.inputs import load_inputs, run_folder_files

    first = Path(args.files[0])
    if len(args.files) > 2:
        raise InputError(args.files[2], None, "expected RUN_DIR, or ALLOC.json and at most one PLAN.json")
    if first.is_dir():
        if len(args.files) > 1:
            raise InputError(args.files[1], None, "a run folder brings its own plan: give the folder alone")
        allocation_file, plan_file = run_folder_files(first)
    else:
        allocation_file, plan_file = str(first), (args.files[1] if len(args.files) > 1 else None)
    inputs = load_inputs(allocation_file, plan_file)
    print(describe_inputs(inputs))
    if args.no_view:
        return 0
    from fpjax.viewer.app import ViewerApp

    app = ViewerApp(inputs, host=args.host, port=args.port, verbose=False)
    print(f"viewer at {app.url} (Ctrl-C stops it)", flush=True)
    try:
        app.serve_forever()
    finally:
        app.stop()
    return 0
