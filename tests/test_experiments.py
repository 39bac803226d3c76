"""The case studies' quick presets end to end: both stages, the report's tables from the files, resuming
a finished run, and the report following the files when they change."""

import dataclasses
import json

import numpy as np
import pytest

from experiments import ablations, case_study_1, case_study_2, case_study_3, fixed_bases, igd_convergence
from experiments.common import fmt
from experiments.paper_case import write_report
from fpjax.cli import main


# The tests of the module's quick case study 2 run on one worker (so it runs once), the one that plans the
# session's dome patch: the study plans the dome with the same robot and AIR count, so its Stage 2 reads
# the patch's distance field and compiled kernels from memory instead of compiling them again.
@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "case_study_2-quick"
    code = case_study_2.main(dataclasses.replace(case_study_2.QUICK, out=str(out)))
    return out, code


def check_case_report(out, code, module, paper_chosen, paper_best_makespan):
    """A quick case study's files and report: Table 2's rows are the file's numbers beside the paper's."""
    for name in ("allocation.json", "plan.json", "report.md", "pareto.png", "gantt.png", "stages.json"):
        assert (out / name).stat().st_size > 0
    alloc = json.loads((out / "allocation.json").read_text())
    plan = json.loads((out / "plan.json").read_text())
    assert alloc["run"]["population"] == 200 and alloc["run"]["generations"] == 20
    assert len(plan["steps"]) == 12  # the quick preset plans the first 12 steps
    # Those steps are feasible and every waypoint due by the last of them is planned.
    report = plan["report"]
    assert code == 0 and report["feasible"] and report["unreached"] == [], report["violations"][:3]
    assert report["checked"]["complete"] is False and report["checked"]["active_poses"] >= 12
    report = (out / "report.md").read_text()
    k = alloc["chosen"]
    chosen = alloc["solutions"][k]["objectives"]
    row = f"| chosen (#{k}), fpjax | " + " | ".join(fmt(n, chosen[n]) for n in alloc["objectives"]) + " |"
    assert row in report
    assert paper_chosen in report
    best = min(s["objectives"]["makespan"] for s in alloc["solutions"])
    assert best >= alloc["lower_bound"]["makespan"] - 1e-9
    best_row = next(line for line in report.splitlines() if line.startswith("| best makespan (#"))
    assert best_row.split(" | ")[1] == fmt("makespan", best)
    assert paper_best_makespan in report
    assert f"{len(plan['steps'])} steps" in report
    assert f"python -m experiments.{module} --quick" in report


@pytest.mark.xdist_group("patch_plan")  # with the patch plan (quick_run)
def test_quick_case_study_2_writes_both_stages_figures_and_report(quick_run):
    out, code = quick_run
    check_case_report(
        out,
        code,
        "case_study_2",
        "| chosen, paper | 1009.0 | 0.410 | 9.75 |",
        "| best makespan, paper | 982.0 | - | - |",
    )


@pytest.mark.xdist_group("curved_search")  # with the five seeds on the curved panel: one compiled search
def test_quick_case_study_1_writes_both_stages_figures_and_report(tmp_path):
    out = tmp_path / "case_study_1-quick"
    code = case_study_1.main(dataclasses.replace(case_study_1.QUICK, out=str(out)))
    check_case_report(
        out,
        code,
        "case_study_1",
        "| chosen, paper | 825.0 | 0.850 | 6.41 |",
        "| best makespan, paper | 781.0 | - | - |",
    )
    assert "| best min_distance, paper | - | 1.660 | - |" in (out / "report.md").read_text()


@pytest.mark.xdist_group("patch_plan")  # with the patch plan (quick_run)
def test_report_follows_the_files_and_a_finished_run_is_skipped(quick_run, tmp_path, capsys):
    out, _ = quick_run
    # Resumed: both stages are found done (same settings), so nothing is recomputed and the files stay.
    before = {n: (out / n).read_bytes() for n in ("allocation.json", "plan.json")}
    assert case_study_2.main(dataclasses.replace(case_study_2.QUICK, out=str(out))) == 0
    printed = capsys.readouterr().out
    assert f"wrote {out / 'allocation.json'}" not in printed and f"wrote {out / 'plan.json'}" not in printed
    assert f"wrote {out / 'report.md'}" in printed
    assert {n: (out / n).read_bytes() for n in before} == before
    # A copy whose chosen makespan is edited: the regenerated report shows the edited number.
    for name in ("allocation.json", "plan.json"):
        (tmp_path / name).write_bytes((out / name).read_bytes())
    alloc = json.loads((tmp_path / "allocation.json").read_text())
    alloc["solutions"][alloc["chosen"]]["objectives"]["makespan"] = 1234.5
    (tmp_path / "allocation.json").write_text(json.dumps(alloc))
    text = write_report(tmp_path, case_study_2.PAPER, "test")
    assert f"| chosen (#{alloc['chosen']}), fpjax | 1234.5 |" in text


def test_experiment_command_refuses_an_unknown_study(capsys):
    assert main(["experiment", "case_study_9"]) == 2
    assert "unknown study 'case_study_9'" in capsys.readouterr().err


@pytest.mark.xdist_group("patch_plan")  # with the patch plan (quick_run)
def test_quick_case_study_3_makespan_falls_as_airs_are_added_and_stays_above_the_bound(quick_run, tmp_path):
    out = tmp_path / "cs3"
    assert case_study_3.main(dataclasses.replace(case_study_3.QUICK, out=str(out))) == 0
    rows = case_study_3.sweep_rows(out, "dome", (1, 2))
    assert [r["airs"] for r in rows] == [1, 2]
    best = [r["best"] for r in rows]
    assert best[0] > best[1]
    for r in rows:
        alloc = json.loads((out / f"dome-{r['airs']}-airs.json").read_text())
        assert r["best"] == min(s["objectives"]["makespan"] for s in alloc["solutions"])
        assert r["best"] >= alloc["lower_bound"]["makespan"] - 1e-9 >= r["ideal"] - 1e-6
        assert abs(r["single"] - 1874.0) < 0.1  # the dome's one-AIR time (docs/parts.md)
    # One AIR has nothing to share: its makespan is the one-AIR time.
    assert abs(best[0] - rows[0]["single"]) < 1e-6
    report = (out / "report.md").read_text()
    assert f"| 2 | {best[1]:.1f} | {rows[1]['ideal']:.1f} |" in report
    assert (out / "makespan_vs_airs.png").stat().st_size > 0
    # Comparisons 1 to 4: each picked solution measured on every objective from its sequences alone agrees
    # with what its own search reported for the objectives it searched (float64 both ways).
    measured = json.loads((out / "measured.json").read_text())
    for ab in ablations.ABLATIONS:
        alloc = json.loads((out / f"{ab.stem}.json").read_text())
        got = measured[ab.stem]
        assert alloc["objectives"] == list(ab.objectives)
        assert len(alloc["airs"]) == (4 if ab.fixed else 2)
        for air in alloc["airs"] if ab.fixed else []:  # each fixed base turned towards the dome's axis
            x, y, _ = air["base"]["position"]
            assert abs(np.cos(air["base"]["yaw"]) * -x + np.sin(air["base"]["yaw"]) * -y - np.hypot(x, y)) < 1e-9
        own = alloc["solutions"][got["solution"]]["objectives"]
        assert got["working_airs"] == sum(1 for seq in alloc["solutions"][got["solution"]]["sequences"] if seq)
        for name in ab.objectives:
            assert abs(got[name] - own[name]) <= 1e-9 * max(1.0, abs(own[name])), (ab.stem, name)
        assert ("reachability" in got) == ab.fixed
        assert got["makespan"] >= alloc["lower_bound"]["makespan"] - 1e-9
        if ab.pick != "chosen":  # the best of the searched objective on the front
            values = [s["objectives"][ab.pick] for s in alloc["solutions"]]
            assert own[ab.pick] == (max(values) if ab.pick == "min_distance" else min(values))
        row = f"| {ab.title} | " + ", ".join(str(ablations.OBJECTIVES.index(o) + 1) for o in ab.objectives)
        assert (
            row + f" | {'chosen' if ab.pick == 'chosen' else 'best ' + ab.pick} (#{got['solution']}) | fpjax | "
            in report
        )
        fpjax_row = next(line for line in report.splitlines() if line.startswith(row))
        assert fpjax_row.split(" | ")[4:7] == [fmt(n, got[n]) for n in ablations.OBJECTIVES[:3]]
    assert "| 3: makespan only | 1 | " in report and "| paper | 982.0 | 0.050 | - | - |" in report
    assert "Stage 2 of Comparison 1 is not run by the quick preset" in report
    assert not (out / ablations.FIXED_PLAN).exists()


@pytest.mark.xdist_group("patch_plan")  # the dome's search of case study 2's quick run: compiled once
def test_quick_igd_convergence_falls_from_the_first_generation_to_the_last(tmp_path):
    from fpjax.allocation.indicators import igd, nondominated

    out = tmp_path / "igd"
    config = dataclasses.replace(igd_convergence.QUICK, out=str(out))
    assert igd_convergence.main(config) == 0
    reference = np.array(json.loads((out / "dome-reference.json").read_text())["minimised"])
    assert reference.shape[1] == 3 and nondominated(reference).all()
    assert igd(reference, reference) == 0.0
    curves = json.loads((out / "dome-igd.json").read_text())
    per_run = np.array(curves["per_run"])
    assert per_run.shape == (config.runs, config.generations)
    np.testing.assert_allclose(curves["mean"], per_run.mean(axis=0))
    assert curves["mean"][-1] < curves["mean"][0]
    report = (out / "report.md").read_text()
    fall = igd_convergence.improvement(curves["mean"])
    assert f"| {curves['mean'][0]:.4f} | {curves['mean'][-1]:.4f} | {fall:.1f} % | 42 % (Fig. 13) |" in report
    assert (out / "igd.png").stat().st_size > 0


def test_quick_fixed_bases_two_on_the_floor_miss_tool_paths_four_reach_all(tmp_path):
    from fpjax.kinematics.reach import reachable_toolpaths
    from fpjax.kinematics.robots import load_robot
    from fpjax.parts import open_part

    out = tmp_path / "fb"
    assert fixed_bases.main(dataclasses.replace(fixed_bases.QUICK, out=str(out))) == 0
    rows = {r["airs"]: r for r in json.loads((out / "rings.json").read_text())}
    assert rows[4]["margins"]["reached"] == 80 and rows[2]["margins"]["reached"] < 80
    # Each best ring, rebuilt and tested directly, reaches what the study says.
    instance = open_part("dome").instance
    for n, row in rows.items():
        best = row["margins"]
        angles = np.radians(best["turn_deg"]) + 2 * np.pi * np.arange(n) / n
        tops = [[best["radius"] * np.cos(a), best["radius"] * np.sin(a), best["height"]] for a in angles]
        assert reachable_toolpaths(instance, load_robot(), tops).any(axis=0).sum() == best["reached"]
        assert row["no_margins"]["reached"] >= best["reached"]
    assert f"| 2 | {rows[2]['margins']['reached']} | " in (out / "report.md").read_text()
