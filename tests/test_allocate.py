"""Stage 1 end to end: small runs on generated instances, files, determinism, compilation, the command."""

import dataclasses
import json

import numpy as np
import pytest

import fpjax.allocation  # noqa: F401
from fpjax.allocation.run import allocate
from fpjax.allocation_file import allocation_to_json, load_allocation
from fpjax.cli import main
from fpjax.compile_timer import CompileTimer
from fpjax.config import AIRSpec, Stage1Config, identical_airs
from fpjax.files import dumps
from fpjax.instance_file import save_instance
from tests.instances import PANEL_SEARCH_ARGS, flat_panel, reference_objectives

# The default chunk (25 generations a call): the command's PANEL_SEARCH_ARGS run the same compiled
# program (test_allocate_command_writes_the_file_and_table).
SMALL = Stage1Config(population=16, generations=6)


@pytest.fixture(scope="module")
def panel():
    return flat_panel()


def recompute(instance, airs, sequences, fixed):
    """Every objective from the instance, the AIRs and the sequences alone (FORMATS.md's promise)."""
    return reference_objectives(instance, airs, [[instance.index[p] for p in seq] for seq in sequences], fixed)


# Six AIRs of different speeds and transition times; two alike, as test_same_seed_... and the command
# have them (the time grid's sizes follow the AIRs: the same ones share one compiled search).
UNLIKE = tuple(AIRSpec(f"a{i}", speed=0.1 + 0.01 * i, transition_time=10.0 + i) for i in range(6))


@pytest.mark.xdist_group("panel_small")  # SMALL's search on the panel: compiled once, on one worker
@pytest.mark.parametrize("airs", [identical_airs(2, transition_time=10.0), UNLIKE], ids=["2", "6"])
def test_front_is_valid_and_recomputable(panel, airs, tmp_path):
    result = allocate(panel, airs, SMALL)
    path = tmp_path / "alloc.json"
    path.write_text(dumps(allocation_to_json(result, "panel", "panel.json")))
    data = load_allocation(path, panel)  # checks ids, every tool-path once, layer order per AIR
    assert len(data["solutions"]) == len(result.solutions) >= 1
    for sol in data["solutions"][:3]:
        want = recompute(panel, airs, sol["sequences"], fixed=False)
        for name in SMALL.objectives:
            assert sol["objectives"][name] == pytest.approx(want[name], rel=1e-9, abs=1e-9)
        for row in sol["schedule"]:
            k = panel.index[row["toolpath"]]
            assert (row["start"], row["finish"]) == pytest.approx((want["start"][k], want["finish"][k]), rel=1e-12)
    # The bound is below every makespan on the front.
    assert min(s.objectives["makespan"] for s in result.solutions) >= result.lower_bound["makespan"] - 1e-9


# Two fixed bases beside the panel and a search of the four objectives: test_reach_constraint_...'s setting.
FIXED_AIRS = identical_airs(2, transition_time=19.72, positions=[(-1.0, 0.0, 0.0), (1.0, 0.0, 0.0)])
FIXED_CONFIG = Stage1Config(
    objectives=("makespan", "min_distance", "consecutive_distance", "reachability"), population=32, generations=30
)


@pytest.mark.xdist_group("panel_fixed_bases")  # the search of test_reach_constraint_..., compiled once
def test_fixed_bases_and_reachability(panel):
    result = allocate(panel, FIXED_AIRS, FIXED_CONFIG)
    for sol in result.solutions[:3]:  # every objective, reachability too, from the sequences alone
        want = recompute(panel, FIXED_AIRS, sol.sequences, fixed=True)
        for name in FIXED_CONFIG.objectives:
            assert sol.objectives[name] == pytest.approx(want[name], rel=1e-9, abs=1e-9), name
    with pytest.raises(ValueError, match="fixed bases"):
        allocate(panel, identical_airs(2), FIXED_CONFIG)


@pytest.mark.xdist_group("panel_fixed_bases")  # compiles the search test_allocate_with_fixed_bases_... reuses
def test_reach_constraint_is_honoured_by_every_solution(panel):
    # AIR 0 may lay only the tool-paths left of x = 0.1, AIR 1 only those right of -0.1 (a band both may).
    # The shapes of test_allocate_with_fixed_bases_holds_tool_paths_out_of_reach's command (a file's
    # transition time, the objectives for fixed bases, population 32): one compilation serves both.
    airs, config = FIXED_AIRS, FIXED_CONFIG
    x = np.array([panel.toolpath(k).waypoints[:, 0].mean() for k in range(panel.n_paths)])
    reachable = np.stack([x < 0.1, x > -0.1])
    assert reachable.all(axis=0).any() and not reachable.all()
    result = allocate(panel, airs, config, reachable=reachable)
    assert result.solutions
    for sol in result.solutions:
        assert sol.out_of_reach == 0
        for i, seq in enumerate(sol.sequences):
            assert all(reachable[i, panel.index[p]] for p in seq), (i, seq)
    # Unconstrained, the same search gives tool-paths to an AIR the mask would forbid.
    free = allocate(panel, airs, config)
    assert any(not reachable[i, panel.index[p]] for s in free.solutions for i, q in enumerate(s.sequences) for p in q)


@pytest.mark.xdist_group("panel_small")  # SMALL's search on the panel: compiled once, on one worker
def test_same_seed_same_file_and_no_recompilation(panel):
    airs = identical_airs(2, transition_time=10.0)
    first = dumps(allocation_to_json(allocate(panel, airs, SMALL), "panel"))
    with CompileTimer() as compiling:
        again = allocate(panel, airs, SMALL)
    assert dumps(allocation_to_json(again, "panel")) == first
    assert compiling.compiles == 0  # same shapes: every compiled function is reused
    with CompileTimer() as compiling:
        other_seed = allocate(panel, airs, Stage1Config(population=16, generations=9, seed=5))
    assert compiling.compiles == 0  # seed and budget are not compiled in, nor the front's size
    assert dumps(allocation_to_json(other_seed, "panel")) != first


@pytest.mark.xdist_group("panel_small")  # SMALL's search on the panel: compiled once, on one worker
def test_recorded_fronts(panel):
    # SMALL's shapes (recording and the budget are not compiled in): no compilation of its own. 30
    # generations: two chunks' records (25 and 5) joined. A front larger than the capacity keeps its
    # least crowded members (test_nsga2's front_record test).
    config = dataclasses.replace(SMALL, record_fronts=True, generations=30)
    result = allocate(panel, identical_airs(2, transition_time=10.0), config)
    assert result.history.shape == (30, 16, 3) and result.history_mask.shape == (30, 16)  # min(population, 64)
    assert result.history_mask.any(axis=1).all()
    # The last generation's record is the final population's front: its best makespan is the result's.
    best = min(s.objectives["makespan"] for s in result.solutions)
    assert result.history[-1][result.history_mask[-1]][:, 0].min() == pytest.approx(best, rel=1e-5)
    # The capacity is applied to the compiled search's whole-population records: a smaller one compiles
    # nothing and keeps their first rows, the front's least crowded members first.
    with CompileTimer() as compiling:
        fewer = allocate(panel, identical_airs(2, transition_time=10.0), dataclasses.replace(config, record_capacity=5))
    assert compiling.compiles == 0
    assert fewer.history.shape == (30, 5, 3)
    np.testing.assert_array_equal(fewer.history, result.history[:, :5])
    np.testing.assert_array_equal(fewer.history_mask, result.history_mask[:, :5])


@pytest.mark.xdist_group("panel_small")  # SMALL's search on the panel: compiled once, on one worker
def test_allocate_command_writes_the_file_and_table(tmp_path, capsys, panel):
    part = tmp_path / "panel.json"
    save_instance(panel, part)
    out = tmp_path / "out" / "alloc.json"
    assert main(["allocate", str(part), *PANEL_SEARCH_ARGS, "--quiet", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert (
        "panel: 2 AIRs, objectives makespan, min_distance, consecutive_distance; population 16, 6 generations, seed 0"
        in text
    )
    assert "chosen solution (#" in text and "best makespan (#" in text and "lower bound on makespan" in text
    data = json.loads(out.read_text())
    assert data["instance"] == "panel" and data["instance_file"] == "../panel.json"
    assert data["airs"][0] == {
        "name": "air1",
        "speed": 0.1,
        "transition_time": 10.0,
        "idle_weight": 1.0,
        "base": {"mobile": True},
    }
    assert data["run"]["seed"] == 0 and "seconds" not in data["run"]


@pytest.mark.xdist_group("panel_fixed_bases")  # test_reach_constraint_...'s compiled search, on the same worker
def test_allocate_with_fixed_bases_holds_tool_paths_out_of_reach(tmp_path, capsys, panel):
    from fpjax.kinematics.reach import fixed_base_reach
    from fpjax.kinematics.robots import load_robot

    part = tmp_path / "panel.json"
    save_instance(panel, part)
    out = tmp_path / "alloc.json"
    bases = [(0.0, -1.1, 0.3), (0.0, 1.1, 0.3)]  # each reaches 38 of the 44 tool-paths, together all
    args = ["allocate", str(part), "--fixed-bases", ";".join(",".join(map(str, b)) for b in bases)]
    assert main(args + ["--population", "32", "--generations", "30", "--quiet", "-o", str(out)]) == 0
    text = capsys.readouterr().out
    mask, nobody = fixed_base_reach(panel, load_robot(), bases)
    assert 0 < mask[1].sum() < panel.n_paths and 0 < mask[0].sum() < panel.n_paths and not nobody
    assert (
        "reach (fpjax-6dof: 97 % of its stretch, joints 2, 3 and 5 2 deg inside their limits): tool-paths each "
        f"fixed AIR may lay: air1 {mask[0].sum()}, "
        f"air2 {mask[1].sum()} of {panel.n_paths}" in text
    )
    data = json.loads(out.read_text())
    # Each base faces the part's centre (the mean waypoint): its +x axis points there.
    centre = panel.waypoints[panel.waypoint_mask].mean(axis=0)
    for air, b in zip(data["airs"], bases):
        to_centre = (centre[:2] - np.array(b[:2])) / np.linalg.norm(centre[:2] - np.array(b[:2]))
        assert np.allclose([np.cos(air["base"]["yaw"]), np.sin(air["base"]["yaw"])], to_centre, atol=1e-8)
    held = data["run"]["reach"]["out_of_reach"]
    assert held == {f"air{i + 1}": [panel.ids[k] for k in np.flatnonzero(~mask[i])] for i in range(2)}
    for sol in data["solutions"]:
        for i, seq in enumerate(sol["sequences"]):
            assert not set(seq) & set(held[f"air{i + 1}"])


@pytest.mark.xdist_group("panel_fixed_bases")  # the bases and population of the command above: its compiled _init
def test_allocate_warns_when_no_solution_keeps_every_tool_path_in_reach(tmp_path, capsys, panel, monkeypatch):
    import fpjax.kinematics.reach as reach

    # An interleaved mask (each AIR may lay every other tool-path): none of the 32 initial allocations
    # honours it (the seeds give each AIR whole strips of neighbours).
    interleaved = np.stack([np.arange(panel.n_paths) % 2 == 0, np.arange(panel.n_paths) % 2 == 1])
    monkeypatch.setattr(reach, "fixed_base_reach", lambda instance, robot, bases: (interleaved.copy(), []))
    part = tmp_path / "panel.json"
    save_instance(panel, part)
    args = ["allocate", str(part), "--fixed-bases", "0,-1.1,0.3;0,1.1,0.3", "--population", "32"]
    assert main(args + ["--generations", "0", "--quiet", "-o", str(tmp_path / "a.json")]) == 0
    text = capsys.readouterr().out
    assert "warning: no allocation found keeps every tool-path in reach: the front's solutions each give " in text


BAD = [
    (
        ["--objectives", "makespan,speed"],
        "fpjax allocate: error: argument --objectives: expected distinct names from makespan,min_distance,consecutive_distance,reachability, got 'makespan,speed'",
    ),
    (["--population", "7"], "fpjax: --population: must be even and at least 4, got 7"),
    (
        ["--fixed-bases", "1,2"],
        "fpjax allocate: error: argument --fixed-bases: expected x,y,z;x,y,z (one base top centre per AIR), got '1,2'",
    ),
    (
        ["--objectives", "makespan,reachability"],
        "fpjax: --objectives: reachability needs fixed bases (--fixed-bases or an airs file)",
    ),
    (["--airs", "3", "--fixed-bases", "0,0,0;1,1,0"], "fpjax: --fixed-bases: 2 bases for 3 AIRs"),
    (["--choose", "best"], "fpjax: --choose: expected ideal or within:X, got 'best'"),
    (["--speed", "-1"], "fpjax allocate: error: argument --speed: must be a positive number, got '-1'"),
]


@pytest.mark.parametrize("extra, message", BAD)
def test_bad_arguments_one_line_exit_2(extra, message, tmp_path, capsys):
    out = tmp_path / "alloc.json"
    assert main(["allocate", "dome", "-o", str(out), *extra]) == 2
    assert capsys.readouterr().err == message + "\n"
    assert not out.exists()


def test_bad_airs_file(tmp_path, capsys):
    airs = tmp_path / "airs.json"
    airs.write_text(json.dumps({"airs": [{"speed": 0.1, "base": {"mobile": False}}]}))
    assert main(["allocate", "dome", "--airs-file", str(airs), "-o", str(tmp_path / "a.json")]) == 2
    assert (
        capsys.readouterr().err
        == f"fpjax: {airs}: airs[0].base.position: a fixed base needs [x, y, z] (the centre of the base's top): null\n"
    )


def test_airs_file_bases_without_a_yaw_face_the_part():
    from fpjax.allocation_file import parse_airs

    airs = [
        {"base": {"mobile": False, "position": [1.0, 1.0, 0.3]}},
        {"base": {"mobile": False, "position": [-1.0, 0.0, 0.3], "yaw": 0.5}},
        {"base": {"mobile": True}},
    ]
    got = parse_airs(airs, "airs.json", face=(0.0, 2.0))
    assert abs(got[0].yaw - np.radians(135.0)) < 1e-12  # from (1, 1) towards (0, 2): up and left
    assert got[1].yaw == 0.5 and got[2].yaw == 0.0
    assert parse_airs(airs, "airs.json")[0].yaw == 0.0  # no part to face: yaw 0


# SMALL's search on the panel (its one-run program, which the runs in this process reuse, one after the
# other), 30 generations: two chunks (25 and 5) that must share one compiled _chunk, and their fronts.
SPREAD_SCRIPT = """
import sys, jax, numpy as np
import fpjax.allocation
from fpjax.allocation.problem import build_problem
from fpjax.allocation.run import run_nsga2, runs_sharding
from fpjax.config import Stage1Config, identical_airs
from tests.instances import flat_panel
assert len(jax.devices()) == 2
assert runs_sharding(3) is None and len(runs_sharding(4).device_set) == 2
problem = build_problem(flat_panel(), identical_airs(2, transition_time=10.0))
spread, (h, m), timing = run_nsga2(problem, Stage1Config(population=16, generations=30, record_fronts=True), (0, 1))
print(len(spread.objectives.sharding.device_set), timing["compiles"])  # _init, then one _chunk for both chunks
arrays = dict(objectives=spread.objectives, perm=spread.population.perm, h=h, m=m)
np.savez(sys.argv[1], **{k: np.asarray(v) for k, v in arrays.items()})
"""


@pytest.mark.xdist_group("panel_small")  # SMALL's search on the panel: compiled once, on one worker
def test_independent_runs_spread_over_two_devices_give_the_same_results(panel, tmp_path):
    # Two CPU devices stand in for two accelerators (XLA's host device count, in a fresh process); the
    # same runs on this process's one device give the same numbers.
    import os
    import subprocess
    import sys
    from pathlib import Path

    from fpjax.allocation.problem import build_problem
    from fpjax.allocation.run import run_nsga2

    root = Path(__file__).resolve().parent.parent
    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2", "PYTHONPATH": str(root)}
    saved = tmp_path / "spread.npz"
    args = [sys.executable, "-c", SPREAD_SCRIPT, str(saved)]
    out = subprocess.run(args, env=env, cwd=root, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["2", "2"]
    problem = build_problem(panel, identical_airs(2, transition_time=10.0))
    alone, (h, m), _ = run_nsga2(problem, dataclasses.replace(SMALL, generations=30, record_fronts=True), (0, 1))
    assert len(alone.objectives.sharding.device_set) == 1
    spread = np.load(saved)
    mine = {"objectives": alone.objectives, "perm": alone.population.perm, "h": h, "m": m}
    mine = {k: np.asarray(v) for k, v in mine.items()}
    assert sorted(spread.files) == sorted(mine) and mine["h"].shape == (2, 30, 16, 3)
    for name, value in mine.items():
        assert np.array_equal(spread[name], value), name
