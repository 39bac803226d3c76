"""A case study of both stages on a built-in part with mobile AIRs (the paper's Sections 7.1 and 7.2):
Stage 1's front and its Table 2 beside the paper's, Stage 2's validated plan of the chosen solution, the
figures, and `report.md`, all in the study's run folder; the report is made from the files alone."""

from __future__ import annotations

import dataclasses
import sys
import threading
from dataclasses import dataclass
from pathlib import Path

from experiments.common import (
    UNITS,
    RunFolder,
    allocate_once,
    best_index,
    command_line,
    fmt,
    gantt_figure,
    markdown_table,
    one_air_time,
    pareto_figure,
    plan_once,
    planned_waypoints,
    study_folder,
)
from fpjax.files import read_json, write_text_atomic
from fpjax.surfaces import PAPER_PARTS


@dataclass(frozen=True)
class PaperTable:
    """The paper's Table 2 numbers for a case study (None where it gives none)."""

    section: str
    chosen: dict[str, float]
    best: dict[str, float]


@dataclass(frozen=True)
class CaseConfig:
    module: str  # the study (experiments.MODULE), its run folder runs/MODULE by default
    part: str  # dome or curved
    airs: int = 2
    objectives: tuple[str, ...] = ("makespan", "min_distance", "consecutive_distance")
    population: int = 200
    generations: int = 500
    seed: int = 0
    plan_steps: int | None = None  # None: the whole plan; N: only its first N steps (quick runs)
    # Compile Stage 2's kernels in a thread beside Stage 1. Off: on 2 cores the thread slows Stage 1 and
    # compiles kernels the plan never calls (the serial search's; benchmarks/case_warm_up.py); it may pay
    # where cores are idle.
    warm_up: bool = False
    mode: str = "default"  # the preset that made it, for the report's command line
    out: str | None = None

    @property
    def folder(self) -> str:
        return study_folder(self.module, self.mode, self.out)


def run_case(config: CaseConfig, paper: PaperTable) -> int:
    """Both stages (each skipped when its file is there from the same settings), then figures and report.
    Returns 0 when the plan is feasible, 1 when not (the report says which waypoints failed)."""
    run = RunFolder(config.folder)
    stage1 = {
        "part": config.part,
        "airs": config.airs,
        "objectives": list(config.objectives),
        "population": config.population,
        "generations": config.generations,
        "seed": config.seed,
    }
    args = ["allocate", config.part, "--airs", config.airs, "--objectives", ",".join(config.objectives)]
    args += ["--population", config.population, "--generations", config.generations, "--seed", config.seed]
    stage2 = {**stage1, "plan_steps": config.plan_steps}
    planned = run.done("plan", stage2, "plan.json")
    warming = warm_up_stage2(config.part, config.airs) if config.warm_up and not planned else None
    allocate_once(run, "allocation.json", stage1, args, stage="allocation")
    if warming is not None:
        warming.join()
    plan_once(run, "allocation.json", "plan.json", stage2, stage="plan", steps=config.plan_steps)
    write_report(run.path, paper, command_line(config.module, config.mode))
    print(f"wrote {run / 'report.md'}")
    return 0 if read_json(run / "plan.json")["report"]["feasible"] else 1


def warm_up_stage2(part: str, airs: int) -> threading.Thread | None:
    """With JAX's persistent compilation cache on, compile Stage 2's kernels for this part and number of
    AIRs in a thread while Stage 1 runs (XLA compiles one program per core; `fpjax plan` then reads them
    from disk): a first run saves most of Stage 2's compiling. Without the cache it would compile them
    twice, so it does nothing. A failure here only loses the head start."""
    import jax

    if not jax.config.jax_compilation_cache_dir:
        return None

    def work():
        try:
            from fpjax.kinematics.robots import load_robot
            from fpjax.parts import open_part
            from fpjax.planning.planner import Planner

            built = open_part(part)
            Planner(built.instance, built.mesh, load_robot()).warm_up(airs)
        except Exception as err:  # noqa: BLE001  (the plan compiles for itself then)
            print(f"Stage 2 warm-up skipped: {err}", file=sys.stderr)

    thread = threading.Thread(target=work, name="stage2-warm-up", daemon=True)
    thread.start()
    return thread


def write_report(folder: Path, paper: PaperTable, command: str) -> str:
    """report.md and its figures from allocation.json and plan.json in `folder`."""
    folder = Path(folder)
    alloc, plan = read_json(folder / "allocation.json"), read_json(folder / "plan.json")
    pareto_figure(alloc, folder / "pareto.png")
    gantt_figure(alloc, alloc["chosen"], folder / "gantt.png")
    part = PAPER_PARTS[alloc["instance"]]
    names, sols, k = alloc["objectives"], alloc["solutions"], alloc["chosen"]
    run, lb = alloc["run"], alloc["lower_bound"]
    n = len(alloc["airs"])
    head = [""] + [f"{name} [{UNITS[name]}]" for name in names]
    rows = [[f"chosen (#{k}), fpjax"] + [fmt(m, sols[k]["objectives"][m]) for m in names]]
    rows.append(["chosen, paper"] + [fmt(m, paper.chosen.get(m)) for m in names])
    for name in names:
        b = best_index(sols, name)
        rows.append([f"best {name} (#{b}), fpjax"] + [fmt(m, sols[b]["objectives"][m]) for m in names])
        rows.append([f"best {name}, paper"] + [fmt(m, paper.best.get(name) if m == name else None) for m in names])
    best_t = min(s["objectives"]["makespan"] for s in sols) if "makespan" in names else None
    single = one_air_time(alloc, k)
    rep = plan["report"]
    steps = len(plan["steps"])
    planned = planned_waypoints(plan)
    total = int(part.build()[0].waypoint_mask.sum())
    lines = [
        f"# {part.paper_case}: the {alloc['instance']}, {n} mobile AIRs ({paper.section} of the paper)",
        "",
        f"Made by `{command}`: objectives {', '.join(names)}; population {run['population']}, "
        f"{run['generations']} generations, seed {run['seed']}. Files: `allocation.json`, `plan.json` "
        "(and the commands' output in `allocation.log`, `plan.log`).",
        "",
        "## Stage 1: tool-path allocation (the paper's Table 2)",
        "",
        markdown_table(head, rows),
        "",
        f"Lower bound on the makespan: {lb['makespan']:.1f} s (work / n {lb['work']:.1f} s, longest "
        f"prerequisite chain {lb['chain']:.1f} s)"
        + (f"; best makespan {100 * (best_t / lb['makespan'] - 1):.2f} % above it." if best_t else "."),
        f"The front holds {len(sols)} solutions.",
        "",
        "![front](pareto.png)",
        "",
        f"Our {alloc['instance']} laid by one AIR takes {single:.1f} s (the paper: "
        f"{part.paper_single_air_time:.0f} s); docs/parts.md says why the two parts differ, so makespans "
        "compare through their ratio to that time rather than one to one.",
        "",
        "## Stage 2: coordinated path planning of the chosen solution",
        "",
        f"{steps} steps, {len(planned)} of the part's {total} waypoints planned"
        + ("" if len(planned) == total else " (a partial plan: the quick preset plans the first steps only)")
        + "; "
        + (
            "**every constraint holds**."
            if rep["feasible"]
            else f"**not feasible**: {len(rep['unreached'])} waypoints unreached."
        ),
        "",
        markdown_table(
            ["constraint", "worst value", "bound"],
            [[c, f"{v:.6g}", f"{rep['bounds'].get(c, '')}"] for c, v in sorted(rep["worst"].items())],
        ),
        "",
        "Schedule of the chosen solution:",
        "",
        "![schedule](gantt.png)",
        "",
    ]
    if rep["unreached"]:
        lines += ["Unreached:", ""] + [
            f"- step {u['step']}, AIR {u['air']}, {u['toolpath']} waypoint {u['waypoint']}" for u in rep["unreached"]
        ]
    text = "\n".join(lines) + "\n"
    write_text_atomic(folder / "report.md", text)
    return text


def presets(module: str, part: str) -> dict[str, CaseConfig]:
    """Default (a few minutes on 2 cores), quick (about a minute: 20 generations of the default population,
    the search a default run compiles, and the plan's first steps) and full (a search five times wider and
    ten times longer, meant for a GPU)."""
    default = CaseConfig(module=module, part=part)
    return {
        "default": default,
        "quick": dataclasses.replace(default, generations=20, plan_steps=12, mode="quick"),
        "full": dataclasses.replace(default, population=1000, generations=5000, mode="full"),
    }
