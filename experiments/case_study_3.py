"""Case study 3, the paper's Section 7.3: Comparisons 1 to 4 (the dome searched with fixed bases and
objective 4, without objective 3, for makespan only, for min distance only; experiments/ablations.py), and
Comparison 5: the best makespan on the front for 1 to 6 mobile AIRs on both parts, beside the ideal makespan
(the one-AIR time over n; the paper's Fig. 16) and fpjax's lower bound.

    python -m experiments.case_study_3 [--quick | --full]
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path

from experiments.ablations import measure, plan_fixed, report_lines, run_ablations
from experiments.common import (
    RunFolder,
    allocate_once,
    cli,
    command_line,
    markdown_table,
    one_air_time,
    study_folder,
)
from fpjax.files import read_json, save_figure, write_text_atomic
from fpjax.surfaces import PAPER_PARTS


@dataclass(frozen=True)
class Config:
    parts: tuple[str, ...] = ("curved", "dome")
    airs: tuple[int, ...] = (1, 2, 3, 4, 5, 6)
    objectives: tuple[str, ...] = ("makespan", "min_distance", "consecutive_distance")
    population: int = 200
    generations: int = 500
    seed: int = 0
    plan_fixed: bool = True  # Stage 2 of Comparison 1's chosen solution (the fixed bases)
    mode: str = "default"
    out: str | None = None

    @property
    def folder(self) -> str:
        return study_folder("case_study_3", self.mode, self.out)


DEFAULT = Config()
# quick: the whole study on each search's initial population (no generation: its seven searches
# compile no generation step, which is most of their compiling), for the tests and a first look
QUICK = dataclasses.replace(DEFAULT, parts=("dome",), airs=(1, 2), generations=0, plan_fixed=False, mode="quick")
FULL = dataclasses.replace(DEFAULT, population=1000, generations=5000, mode="full")
CONFIGS = {"default": DEFAULT, "quick": QUICK, "full": FULL}


def main(config: Config = DEFAULT) -> int:
    """Comparisons 1 to 5: one allocation per comparison, part and number of AIRs (each skipped when done),
    the comparisons' solutions measured on every objective, then the report."""
    run = RunFolder(config.folder)
    budget = {"population": config.population, "generations": config.generations, "seed": config.seed}
    # Comparisons 1 to 4 are read beside the dome's 2-AIR run of Comparison 5 (case study 2's setting).
    sweep = [(part, n) for part in config.parts for n in config.airs]
    for part, n in sweep + ([("dome", 2)] if ("dome", 2) not in sweep else []):
        args = ["allocate", part, "--airs", n, "--objectives", ",".join(config.objectives)]
        args += ["--population", config.population, "--generations", config.generations, "--seed", config.seed]
        allocate_once(run, f"{part}-{n}-airs.json", {"objectives": list(config.objectives), **budget}, args)
    run_ablations(run, budget)
    if config.plan_fixed:
        plan_fixed(run, budget)
    measure(run.path)
    write_report(run.path, config.parts, config.airs, command_line("case_study_3", config.mode))
    print(f"wrote {run / 'report.md'}")
    return 0


def sweep_rows(folder: Path, part: str, airs) -> list[dict]:
    """Per number of AIRs, from its allocation file: the best makespan, the ideal (one-AIR time / n, as
    the paper computes it, with our part's one-AIR time) and the lower bound."""
    rows = []
    for n in airs:
        alloc = read_json(Path(folder) / f"{part}-{n}-airs.json")
        single = one_air_time(alloc)
        best = min(s["objectives"]["makespan"] for s in alloc["solutions"])
        rows.append(
            {"airs": n, "best": best, "ideal": single / n, "bound": alloc["lower_bound"]["makespan"], "single": single}
        )
    return rows


def write_report(folder: Path, parts, airs, command: str) -> str:
    """report.md and makespan_vs_airs.png from the allocation files in `folder`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    lines = [
        "# Case study 3: comparisons (the paper's Section 7.3)",
        "",
        f"Made by `{command}`.",
        "",
        *report_lines(folder),
        "## Comparison 5: makespan against the number of AIRs (the paper's Fig. 16)",
        "",
        "Files `PART-N-airs.json`. The ideal makespan is the one-AIR time over n (the paper's definition); the "
        "lower bound is the larger of that and the longest prerequisite chain (docs/model.md).",
        "",
    ]
    fig, axes = plt.subplots(1, len(parts), figsize=(4.6 * len(parts), 3.6), squeeze=False)
    for ax, part in zip(axes[0], parts):
        rows = sweep_rows(folder, part, airs)
        paper_single = PAPER_PARTS[part].paper_single_air_time
        lines += [
            f"### {part} (one AIR: {rows[0]['single']:.1f} s; the paper: {paper_single:.0f} s)",
            "",
            markdown_table(
                ["AIRs", "best makespan [s]", "ideal [s]", "gap to ideal", "lower bound [s]", "paper's ideal [s]"],
                [
                    [
                        str(r["airs"]),
                        f"{r['best']:.1f}",
                        f"{r['ideal']:.1f}",
                        f"{100 * (r['best'] / r['ideal'] - 1):.2f} %",
                        f"{r['bound']:.1f}",
                        f"{paper_single / r['airs']:.1f}",
                    ]
                    for r in rows
                ],
            ),
            "",
        ]
        ns = [r["airs"] for r in rows]
        ax.plot(ns, [r["best"] for r in rows], "o-", label="best makespan")
        ax.plot(ns, [r["ideal"] for r in rows], "s--", label="ideal (one-AIR time / n)")
        ax.set_title(part)
        ax.set_xlabel("AIRs")
        ax.set_ylabel("makespan [s]")
        ax.set_xticks(ns)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, folder / "makespan_vs_airs.png")
    plt.close(fig)
    lines += ["![makespan against AIRs](makespan_vs_airs.png)", ""]
    text = "\n".join(lines)
    write_text_atomic(folder / "report.md", text)
    return text


if __name__ == "__main__":
    sys.exit(cli("case_study_3", CONFIGS, main))
