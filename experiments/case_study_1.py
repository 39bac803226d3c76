"""Case study 1: the curved panel, two mobile AIRs, objectives 1-3, both stages (the paper's Section 7.1;
its chosen solution 825 s / 0.85 m / 6.41 m, its best makespan 781 s, best min_distance 1.66 m, best
consecutive distance 5.98 m)."""

from __future__ import annotations

import sys

from experiments.common import cli
from experiments.paper_case import CaseConfig, PaperTable, presets, run_case

PAPER = PaperTable(
    section="Section 7.1",
    chosen={"makespan": 825.0, "min_distance": 0.85, "consecutive_distance": 6.41},
    best={"makespan": 781.0, "min_distance": 1.66, "consecutive_distance": 5.98},
)
CONFIGS = presets("case_study_1", "curved")
Config = CaseConfig
DEFAULT, QUICK, FULL = CONFIGS["default"], CONFIGS["quick"], CONFIGS["full"]


def main(config: CaseConfig = DEFAULT) -> int:
    """Case study 1 (the curved panel): allocation, plan, figures and report in runs/case_study_1."""
    return run_case(config, PAPER)


if __name__ == "__main__":
    sys.exit(cli("case_study_1", CONFIGS, main))
