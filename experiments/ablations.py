"""Case study 3, Comparisons 1 to 4 (the paper's Section 7.3): the dome searched with an objective added or
left out, and the solution each search picks measured on every objective (recomputed from its sequences,
fpjax.allocation.sequences), beside case study 2's setting (objectives 1-3) and the paper's numbers.

Comparison 1 puts the AIRs on fixed bases: two cannot lay the whole dome with our arm, wherever they stand
(docs/model.md, Known limits), so ours uses four bases around it, 1.1 m from its axis, each facing it; the
default and full presets also plan its chosen solution (Stage 2) and report the validator's verdict.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from experiments.common import UNITS, allocate_once, best_index, fmt, markdown_table, plan_once, planned_waypoints
from fpjax.allocation_file import parse_airs
from fpjax.files import read_json, write_json_atomic

FIXED_BASES = "1.1,0,0.3;0,1.1,0.3;-1.1,0,0.3;0,-1.1,0.3"
REFERENCE = "dome-2-airs"  # Comparison 5's dome run with objectives 1-3: case study 2's setting
OBJECTIVES = ("makespan", "min_distance", "consecutive_distance", "reachability")


@dataclass(frozen=True)
class Ablation:
    stem: str  # the run's file, STEM.json
    title: str
    objectives: tuple[str, ...]
    fixed: bool
    pick: str  # "chosen" (the search's choice, nearest the ideal point) or the objective whose best is taken
    paper: dict[str, float]  # the paper's values of its picked solution


ABLATIONS = (
    Ablation(
        "c1-fixed-f124",
        "1: fixed bases, objectives 1, 2, 4",
        ("makespan", "min_distance", "reachability"),
        True,
        "chosen",
        {"makespan": 1057.0, "min_distance": 0.32, "reachability": 2328.0},
    ),
    Ablation(
        "c1-fixed-f12",
        "1: fixed bases, objectives 1, 2 (no 4)",
        ("makespan", "min_distance"),
        True,
        "chosen",
        {"makespan": 983.0, "min_distance": 0.25},
    ),
    Ablation(
        "c2-f12",
        "2: objectives 1, 2 (no 3)",
        ("makespan", "min_distance"),
        False,
        "chosen",
        {"makespan": 983.0, "min_distance": 0.25, "consecutive_distance": 24.26},
    ),
    Ablation("c3-f1", "3: makespan only", ("makespan",), False, "makespan", {"makespan": 982.0, "min_distance": 0.05}),
    Ablation(
        "c4-f2",
        "4: min distance only",
        ("min_distance",),
        False,
        "min_distance",
        {"makespan": 1367.0, "min_distance": 0.42},
    ),
)
# What the comparisons are read beside: Comparison 5's dome run with 2 AIRs (made by case_study_3.main).
REFERENCE_RUN = Ablation(
    REFERENCE,
    "case study 2's setting",
    ("makespan", "min_distance", "consecutive_distance"),
    False,
    "chosen",
    {"makespan": 1009.0, "min_distance": 0.41, "consecutive_distance": 9.75},
)


def allocate_args(ablation: Ablation, population: int, generations: int, seed: int) -> list:
    where = ["--fixed-bases", FIXED_BASES] if ablation.fixed else ["--airs", 2]
    budget = ["--population", population, "--generations", generations, "--seed", seed]
    return ["allocate", "dome", *where, "--objectives", ",".join(ablation.objectives), *budget]


def run_ablations(run, budget: dict) -> None:
    """Each comparison's search (skipped when its file is there from the same settings)."""
    for ab in ABLATIONS:
        args = allocate_args(ab, budget["population"], budget["generations"], budget["seed"])
        allocate_once(run, f"{ab.stem}.json", {"command": [str(a) for a in args]}, args)


FIXED_PLAN = "c1-fixed-f124.plan.json"  # Stage 2 of Comparison 1's chosen solution


def plan_fixed(run, budget: dict) -> None:
    """`fpjax plan` of Comparison 1's chosen solution (skipped when done from the same settings)."""
    plan_once(run, f"{ABLATIONS[0].stem}.json", FIXED_PLAN, {**budget, "stage": "plan"})


def fixed_plan_lines(folder: Path) -> list[str]:
    """What Stage 2 made of Comparison 1's chosen solution, when it was planned."""
    if not (folder / FIXED_PLAN).exists():
        return [
            "Stage 2 of Comparison 1 is not run by the quick preset (`python -m experiments.case_study_3` plans it).",
            "",
        ]
    plan = read_json(folder / FIXED_PLAN)
    rep = plan["report"]
    planned = planned_waypoints(plan)
    verdict = "every constraint holds" if rep["feasible"] else f"{len(rep['violations'])} violations"
    return [
        f"Stage 2 of Comparison 1's chosen solution (`{FIXED_PLAN}`): {len(plan['steps'])} steps, "
        f"{len(planned)} waypoints planned, {len(rep['unreached'])} unreached; {verdict}.",
        "",
    ]


def picked(alloc: dict, pick: str) -> int:
    return alloc["chosen"] if pick == "chosen" else best_index(alloc["solutions"], pick)


def measure(folder: Path) -> dict:
    """`measured.json`: every objective of each comparison's picked solution (and of the reference's
    chosen one), recomputed from its sequences; reachability only where the bases are fixed."""
    from fpjax.allocation.sequences import objectives_of
    from fpjax.parts import open_part

    instance = open_part("dome").instance
    out = {}
    for ab in (REFERENCE_RUN, *ABLATIONS):
        file = folder / f"{ab.stem}.json"
        alloc = read_json(file)
        airs = parse_airs(alloc["airs"], str(file))
        names = OBJECTIVES if not airs[0].mobile else OBJECTIVES[:3]
        k = picked(alloc, ab.pick)
        sequences = alloc["solutions"][k]["sequences"]
        working = sum(1 for seq in sequences if seq)
        out[ab.stem] = {"solution": k, "working_airs": working, **objectives_of(instance, airs, [sequences], names)[0]}
    write_json_atomic(folder / "measured.json", out)
    return out


def report_lines(folder: Path) -> list[str]:
    """The comparisons' table, from measured.json and the allocation files."""
    measured = read_json(folder / "measured.json")
    head = ["comparison", "searched", "picked", ""] + [f"{n} [{UNITS[n]}]" for n in OBJECTIVES]
    rows = []
    for ab in (REFERENCE_RUN, *ABLATIONS):
        got = measured[ab.stem]
        searched = ", ".join(str(OBJECTIVES.index(o) + 1) for o in ab.objectives)
        what = f"{'chosen' if ab.pick == 'chosen' else 'best ' + ab.pick} (#{got['solution']})"
        rows.append([ab.title, searched, what, "fpjax"] + [fmt(n, got.get(n)) for n in OBJECTIVES])
        rows.append(["", "", "", "paper"] + [fmt(n, ab.paper.get(n)) for n in OBJECTIVES])
    n_fixed = len(read_json(folder / f"{ABLATIONS[0].stem}.json")["airs"])
    alone = [
        f"Comparison {ab.title}: its picked solution gives every tool-path to one AIR. Where no two AIRs ever "
        "work at once, min_distance is the waypoints' bounding-box diagonal (docs/model.md), at least what any "
        "allocation that keeps two AIRs working can have, so a search for min distance alone ends there."
        for ab in ABLATIONS
        if measured[ab.stem]["working_airs"] < 2
    ]
    return [
        "## Comparisons 1 to 4: objectives added and left out (the dome)",
        "",
        "Each search's picked solution measured on every objective (recomputed from its sequences; "
        "`measured.json`). Objectives: 1 makespan, 2 min distance, 3 consecutive distance, 4 reachability. "
        f"Comparison 1 uses {n_fixed} fixed bases ({FIXED_BASES}, each facing the dome): two cannot lay the "
        "whole dome with our arm (docs/model.md, Known limits); the others 2 mobile AIRs. Files `c*.json`.",
        "",
        markdown_table(head, rows),
        "",
        *[line + "\n" for line in alone],
        *fixed_plan_lines(folder),
    ]
