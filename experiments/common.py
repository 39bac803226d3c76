"""What every study shares: its run folder, resuming finished stages, the commands it runs, and the
figures and tables it makes from the files it wrote (never from memory: the report is what the files say)."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import io
import sys
from pathlib import Path

import numpy as np

from fpjax.cli import main as fpjax_main
from fpjax.files import read_json, save_figure, write_json_atomic, write_text_atomic

UNITS = {"makespan": "s", "min_distance": "m", "consecutive_distance": "m", "reachability": "m"}
DIGITS = {"makespan": 1, "min_distance": 3, "consecutive_distance": 2, "reachability": 1}


def fmt(name: str, value) -> str:
    return "-" if value is None else f"{value:.{DIGITS[name]}f}"


class RunFolder:
    """`runs/NAME/`: the files of one study and `stages.json`, what made each finished stage. A stage
    whose file exists and was made by the same settings is skipped when the study runs again."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self._stages_file = self.path / "stages.json"
        self.stages = read_json(self._stages_file) if self._stages_file.exists() else {}

    def __truediv__(self, name: str) -> Path:
        return self.path / name

    def done(self, stage: str, settings: dict, *files: str) -> bool:
        return self.stages.get(stage) == settings and all((self.path / f).exists() for f in files)

    def finish(self, stage: str, settings: dict) -> None:
        self.stages[stage] = settings
        write_json_atomic(self._stages_file, self.stages)

    def write_once(self, file: str, settings: dict, make) -> None:
        """FILE, the JSON document `make()` returns, unless it is there from the same settings (the
        stage is the file's name)."""
        if not self.done(file, settings, file):
            write_json_atomic(self.path / file, make())
            self.finish(file, settings)


def study_folder(module: str, mode: str, out: str | None) -> str:
    """Where a study writes: `out`, else runs/MODULE, with -MODE for a preset other than the default."""
    return out or f"runs/{module}" + ("" if mode == "default" else f"-{mode}")


def run_fpjax(args: list[str], log: Path) -> int:
    """One fpjax command in this process (compiled functions are shared between stages and studies);
    its output goes to `log` and is echoed. Which run is going is said on stderr, and on a terminal the
    command's own progress bar (generations, tool-paths) follows there."""
    sys.stderr.write(f"{log.parent.name}/{log.stem}: fpjax {args[0]}\n")
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = fpjax_main([str(a) for a in args])
    write_text_atomic(log, "$ fpjax " + " ".join(map(str, args)) + "\n" + out.getvalue())
    print(out.getvalue(), end="")
    return code


def allocate_once(run: RunFolder, file: str, settings: dict, args: list, stage: str | None = None) -> None:
    """`fpjax allocate ARGS -o run/FILE` (its output in FILE's .log), unless the stage (FILE by default)
    is done from the same settings; stops with the log's name when the command fails."""
    stage = stage or file
    if run.done(stage, settings, file):
        return
    log = run / file.replace(".json", ".log")
    if run_fpjax([*args, "-o", run / file], log) != 0:
        raise RuntimeError(f"fpjax allocate failed: see {log}")
    run.finish(stage, settings)


def plan_once(run: RunFolder, allocation: str, file: str, settings: dict, stage: str | None = None, steps=None) -> None:
    """`fpjax plan run/ALLOCATION -o run/FILE [--steps STEPS]` (its output in FILE's .log), unless the
    stage (FILE by default) is done from the same settings; stops with the log's name when the command
    fails (exit 1, a plan with unreached waypoints, is a plan: its report says so)."""
    stage = stage or file
    if run.done(stage, settings, file):
        return
    log = run / file.replace(".json", ".log")
    if run_fpjax(["plan", run / allocation, "-o", run / file] + (["--steps", steps] if steps else []), log) > 1:
        raise RuntimeError(f"fpjax plan failed: see {log}")
    run.finish(stage, settings)


def planned_waypoints(plan: dict) -> set[str]:
    """The waypoints ("ID/m") some AIR executes in a plan."""
    return {p["waypoint"] for s in plan["steps"] for p in s["poses"] if p.get("waypoint")}


def best_index(solutions: list[dict], name: str) -> int:
    pick = max if name == "min_distance" else min
    return pick(range(len(solutions)), key=lambda i: solutions[i]["objectives"][name])


def markdown_table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def pareto_figure(alloc: dict, path: Path) -> None:
    """The front projected on makespan against each other objective, the chosen solution marked."""
    import matplotlib.pyplot as plt

    from fpjax.viewer.figures import draw_front

    names = alloc["objectives"]
    values = {n: np.array([s["objectives"][n] for s in alloc["solutions"]]) for n in names}
    x_name = "makespan" if "makespan" in names else names[0]
    others = [n for n in names if n != x_name] or [x_name]
    fig, axes = plt.subplots(1, len(others), figsize=(4.2 * len(others), 3.6), squeeze=False)
    for ax, name in zip(axes[0], others):
        draw_front(ax, values[x_name], values[name], x_name, name, alloc["chosen"])
    axes[0][0].legend(loc="best", fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def gantt_figure(alloc: dict, k: int, path: Path) -> None:
    """Solution k's schedule per AIR: the transition before each tool-path, its idle wait, its laying."""
    import matplotlib.pyplot as plt

    from fpjax.allocation_file import parse_airs
    from fpjax.viewer.figures import draw_gantt
    from fpjax.viewer.schedule_view import Task, gantt_bars

    airs = parse_airs(alloc["airs"], str(path))
    tasks = [Task(**row) for row in alloc["solutions"][k]["schedule"]]
    fig, ax = plt.subplots(figsize=(10, 0.6 + 0.55 * len(airs)))
    draw_gantt(ax, gantt_bars(tasks, airs), [a.name for a in airs])
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def command_line(module: str, mode: str) -> str:
    return f"python -m experiments.{module}" + ("" if mode == "default" else f" --{mode}")


def cli(module: str, configs: dict, main) -> int:
    """`python -m experiments.NAME [--quick | --full] [--out DIR]`."""
    parser = argparse.ArgumentParser(prog=f"python -m experiments.{module}", description=(main.__doc__ or "").strip())
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", help="a minute-long run (what the tests run)")
    size.add_argument("--full", action="store_true", help="the paper's scale (meant for a GPU)")
    parser.add_argument("--out", help="run folder (default runs/NAME, runs/NAME-quick or runs/NAME-full)")
    args = parser.parse_args()
    from fpjax.compile_cache import enable

    enable()  # the next run of a study reads its compiled searches and kernels from disk
    mode = "quick" if args.quick else "full" if args.full else "default"
    config = configs[mode]
    if args.out:
        config = dataclasses.replace(config, out=args.out)
    return main(config)


def one_air_time(alloc: dict, k: int = 0) -> float:
    """s: every tool-path laid and every transition made by one AIR, from solution k's schedule (any
    solution: it is the same work)."""
    return sum(
        r["finish"] - r["start"] + alloc["airs"][r["air"]]["transition_time"] for r in alloc["solutions"][k]["schedule"]
    )
