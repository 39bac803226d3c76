"""Case study 2: the dome with a polar opening, two mobile AIRs, objectives 1-3, both stages (the paper's
Section 7.2; its chosen solution 1009 s / 0.41 m / 9.75 m, its best makespan 982 s)."""

from __future__ import annotations

import sys

from experiments.common import cli
from experiments.paper_case import CaseConfig, PaperTable, presets, run_case

PAPER = PaperTable(
    section="Section 7.2",
    chosen={"makespan": 1009.0, "min_distance": 0.41, "consecutive_distance": 9.75},
    best={"makespan": 982.0},
)
CONFIGS = presets("case_study_2", "dome")
Config = CaseConfig
DEFAULT, QUICK, FULL = CONFIGS["default"], CONFIGS["quick"], CONFIGS["full"]


def main(config: CaseConfig = DEFAULT) -> int:
    """Case study 2 (the dome): allocation, plan, figures and report in runs/case_study_2."""
    return run_case(config, PAPER)


if __name__ == "__main__":
    sys.exit(cli("case_study_2", CONFIGS, main))
