"""Convergence of the front (the paper's Fig. 10 and 13): a reference front PF* pooled from several long,
wide runs, then independent runs at the usual settings recording their front every generation, and the
IGD (Eq. 25) of each generation's front to PF*, averaged over the runs; the report gives the improvement
from the first generation to the last beside the paper's (95 % on the curved part, 42 % on the dome).

Each part's runs go through one call of fpjax.allocation.run.run_nsga2 (vmapped, or on a CPU one after
another); PF* and the curves are written as soon as they are made, so a restarted study skips them.

    python -m experiments.igd_convergence [--quick | --full]
"""

from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np

from experiments.common import RunFolder, cli, command_line, markdown_table, study_folder
from fpjax.files import read_json, save_figure, write_text_atomic

PAPER_IMPROVEMENT = {"curved": 95.0, "dome": 42.0}  # % from the first generation to the last
PAPER_FIGURE = {"curved": "Fig. 10", "dome": "Fig. 13"}


@dataclass(frozen=True)
class Config:
    parts: tuple[str, ...] = ("curved", "dome")
    airs: int = 2
    objectives: tuple[str, ...] = ("makespan", "min_distance", "consecutive_distance")
    reference_runs: int = 4  # PF*: pooled from these runs' final fronts
    reference_population: int = 400
    reference_generations: int = 1000
    runs: int = 10  # the runs whose IGD is averaged
    population: int = 200
    generations: int = 300
    seed: int = 0  # the reference runs take seeds 1000 + seed + r, the others seed + r
    mode: str = "default"
    out: str | None = None

    @property
    def folder(self) -> str:
        return study_folder("igd_convergence", self.mode, self.out)


DEFAULT = Config()
# quick: reference and measured runs share one compiled search, the one `fpjax allocate dome --airs 2`
# compiles (the default population; the recorded fronts are not compiled in)
QUICK = dataclasses.replace(
    DEFAULT,
    parts=("dome",),
    reference_runs=2,
    reference_population=200,
    reference_generations=60,
    runs=2,
    population=200,
    generations=40,  # two chunks; the seeded first generation is already near PF*
    mode="quick",
)
# full: the paper's scale (30 runs; PF* from 30 runs of population 10,000 and 10,000 generations), for a GPU
FULL = dataclasses.replace(
    DEFAULT,
    reference_runs=30,
    reference_population=10_000,
    reference_generations=10_000,
    runs=30,
    generations=500,
    mode="full",
)
CONFIGS = {"default": DEFAULT, "quick": QUICK, "full": FULL}


def _search(part: str, config: Config, population: int, generations: int, seeds: tuple[int, ...]):
    """Runs of NSGA-II on `part`, one per seed (`run_nsga2`): (final states, recorded fronts and masks)."""
    import fpjax.allocation  # noqa: F401
    from fpjax.allocation.problem import build_problem
    from fpjax.allocation.run import run_nsga2
    from fpjax.config import Stage1Config, identical_airs
    from fpjax.parts import open_part

    p = open_part(part)
    airs = identical_airs(config.airs, transition_time=p.default_transition_time)
    stage1 = Stage1Config(
        objectives=config.objectives,
        population=population,
        generations=generations,
        record_fronts=True,
        record_capacity=population,  # the whole front of every generation: IGD sees all of it
    )
    sys.stderr.write(f"{part}: {len(seeds)} runs of population {population}, {generations} generations\n")
    progress = sys.stderr.isatty()
    state, (history, mask), _ = run_nsga2(build_problem(p.instance, airs), stage1, seeds, progress=progress)
    return state, history, mask


def reference_front(part: str, config: Config) -> np.ndarray:
    """PF*: the non-dominated points of the reference runs' final fronts pooled (minimised objectives)."""
    from fpjax.allocation.indicators import nondominated

    seeds = tuple(1000 + config.seed + r for r in range(config.reference_runs))
    state, _, _ = _search(part, config, config.reference_population, config.reference_generations, seeds)
    objectives, rank = np.asarray(state.objectives, np.float64), np.asarray(state.rank)
    pooled = np.unique(objectives[rank == 0], axis=0)
    return pooled[nondominated(pooled)]


def igd_curves(part: str, config: Config, reference: np.ndarray) -> np.ndarray:
    """[runs, generations]: each run's IGD to PF* at every generation."""
    from fpjax.allocation.indicators import igd

    seeds = tuple(config.seed + r for r in range(config.runs))
    _, history, mask = _search(part, config, config.population, config.generations, seeds)
    return np.array([[igd(h[m], reference) for h, m in zip(history[r], mask[r])] for r in range(config.runs)])


def reference_document(part: str, config: Config) -> dict:
    """PART-reference.json: PF*."""
    return {"objectives": list(config.objectives), "minimised": reference_front(part, config).tolist()}


def curves_document(part: str, config: Config, reference_file: Path) -> dict:
    """PART-igd.json: each run's IGD curve to the PF* in `reference_file`, and their mean."""
    curves = igd_curves(part, config, np.array(read_json(reference_file)["minimised"]))
    return {"per_run": curves.tolist(), "mean": curves.mean(axis=0).tolist()}


def main(config: Config = DEFAULT) -> int:
    """PF* and the IGD curves of each part (each skipped when done), then the figure and the report."""
    run = RunFolder(config.folder)
    for part in config.parts:
        ref_settings = {
            "airs": config.airs,
            "objectives": list(config.objectives),
            "runs": config.reference_runs,
            "population": config.reference_population,
            "generations": config.reference_generations,
            "seed": config.seed,
        }
        ref_file = f"{part}-reference.json"
        run.write_once(ref_file, ref_settings, partial(reference_document, part, config))
        igd_settings = {
            "reference": ref_settings,
            "runs": config.runs,
            "population": config.population,
            "generations": config.generations,
            "seed": config.seed,
        }
        run.write_once(f"{part}-igd.json", igd_settings, partial(curves_document, part, config, run / ref_file))
    write_report(run.path, config, command_line("igd_convergence", config.mode))
    print(f"wrote {run / 'report.md'}")
    return 0


def improvement(mean: list[float]) -> float:
    """% by which the mean IGD fell from the first generation to the last."""
    return 100.0 * (1.0 - mean[-1] / mean[0])


def write_report(folder: Path, config: Config, command: str) -> str:
    """report.md and igd.png from the parts' reference and IGD files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    rows = []
    fig, axes = plt.subplots(1, len(config.parts), figsize=(4.6 * len(config.parts), 3.6), squeeze=False)
    for ax, part in zip(axes[0], config.parts):
        curves = read_json(folder / f"{part}-igd.json")
        reference = read_json(folder / f"{part}-reference.json")["minimised"]
        mean = curves["mean"]
        rows.append(
            [
                part,
                str(len(reference)),
                str(len(curves["per_run"])),
                f"{mean[0]:.4f}",
                f"{mean[-1]:.4f}",
                f"{improvement(mean):.1f} %",
                f"{PAPER_IMPROVEMENT[part]:.0f} % ({PAPER_FIGURE[part]})",
            ]
        )
        gens = np.arange(1, len(mean) + 1)
        for run_curve in curves["per_run"]:
            ax.plot(gens, run_curve, color="0.8", lw=0.7)
        ax.plot(gens, mean, color="tab:blue", lw=1.8, label=f"mean of {len(curves['per_run'])} runs")
        ax.set_yscale("log")
        ax.set_title(part)
        ax.set_xlabel("generation")
        ax.set_ylabel("IGD to PF*")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, folder / "igd.png")
    plt.close(fig)
    lines = [
        "# IGD convergence (the paper's Fig. 10 and 13)",
        "",
        f"Made by `{command}`: {config.airs} mobile AIRs, objectives {', '.join(config.objectives)}. PF* pooled "
        f"from {config.reference_runs} runs of population {config.reference_population} and "
        f"{config.reference_generations} generations; IGD (Eq. 25, normalised by PF*'s range) of {config.runs} "
        f"runs of population {config.population}, each generation's whole front. Files `PART-reference.json`, "
        "`PART-igd.json`.",
        "",
        markdown_table(
            ["part", "PF* points", "runs", "mean IGD, first generation", "last", "improvement", "paper"], rows
        ),
        "",
        "![IGD](igd.png)",
        "",
    ]
    text = "\n".join(lines)
    write_text_atomic(folder / "report.md", text)
    return text


if __name__ == "__main__":
    sys.exit(cli("igd_convergence", CONFIGS, main))
