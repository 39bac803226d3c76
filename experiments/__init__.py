"""The paper's case studies as Python configs: `python -m experiments.NAME [--quick | --full]` or
`fpjax experiment NAME`, each writing `runs/NAME/` (allocation and plan JSON, figures, report.md).

- case_study_1: the curved panel, 2 mobile AIRs, objectives 1-3, both stages (the paper's Section 7.1)
- case_study_2: the dome, the same (Section 7.2)
- case_study_3: Section 7.3: Comparisons 1 to 4 (fixed bases with objective 4, objectives left out), and
  Comparison 5, the best makespan for 1 to 6 AIRs on both parts (Fig. 16)
- igd_convergence: the front's convergence to a pooled reference front PF* by IGD (Fig. 10 and 13)

Each module holds a frozen `Config` (its defaults sized for a 2-core CPU; `QUICK` for tests, `FULL` for
the paper's scale) and `main(config)`, so a study can be changed and run from Python:

    import dataclasses
    from experiments import case_study_2
    case_study_2.main(dataclasses.replace(case_study_2.Config(), airs=3, out="runs/dome3"))
"""

STUDIES = ("case_study_1", "case_study_2", "case_study_3", "igd_convergence")
