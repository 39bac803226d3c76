"""Every reader fuzzed (tests/fuzzing.py): allocation, plan, airs, instance and sphere files, URDFs and the
command's arguments. Each mutation makes the input invalid; each must be refused with one line naming the
file (the commands: exit 2, one line, the output file untouched). benchmarks/fuzz_readers.py runs
thousands; the suite runs a few hundred a reader."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

from fpjax.allocation_file import air_to_json, load_allocation, read_airs_file
from fpjax.cli import main
from fpjax.instance_file import instance_to_json, load_instance, save_instance
from fpjax.kinematics.robots import ROBOTS_DIR, load_robot
from fpjax.plan_file import load_plan, plan_to_json
from fpjax.planning.motion_check import plan_motions
from fpjax.planning.validate import resolve
from tests import fuzzing
from tests.instances import PATCH_SEQUENCES

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan

COUNT = 250  # mutations a reader in the suite (the benchmark: 2,000)
URDF = ROBOTS_DIR / "fpjax-6dof.urdf"
SPHERES = ROBOTS_DIR / "fpjax-6dof.spheres.yml"


def allocation_document(part, airs) -> dict:
    """A valid allocation of the dome patch: one solution (the patch's sequences) with its schedule."""
    from fpjax.planning.execution import schedule_visits

    inst = part.instance
    seqs = [[inst.index[p] for p in seq] for seq in PATCH_SEQUENCES]
    toolpaths = [inst.toolpath(k) for k in range(inst.n_paths)]
    prereqs = [list(np.flatnonzero(inst.prerequisites[k])) for k in range(inst.n_paths)]
    due = schedule_visits([tp.waypoints for tp in toolpaths], prereqs, list(inst.layer), airs, seqs)
    rows, free = [], [0.0, 0.0]
    for i, visits in enumerate(due):
        for d in visits:
            if d.m == 0:
                start = d.time
            if d.m == inst.n_waypoints[d.k] - 1:
                idle = max(0.0, start - free[i] - airs[i].transition_time)  # start = max(ready, release)
                rows.append({"toolpath": inst.ids[d.k], "air": i, "start": start, "finish": d.time, "idle": idle})
                free[i] = d.time
    return {
        "format": "fpjax-allocation/1",
        "instance": inst.name,
        "instance_file": "patch.json",
        "airs": [air_to_json(a) for a in airs],
        "objectives": ["makespan", "min_distance"],
        "lower_bound": {"makespan": 50.0, "work": 50.0, "chain": 30.0},
        "solutions": [
            {"objectives": {"makespan": 92.5, "min_distance": 0.4}, "sequences": PATCH_SEQUENCES, "schedule": rows}
        ],
        "chosen": 0,
        "run": {"seed": 0, "population": 40},
    }


AIRS = [
    {"name": "left", "speed": 0.1, "transition_time": 19.72, "idle_weight": 1.0,
     "base": {"mobile": False, "position": [1.1, 0.0, 0.3], "yaw": 3.14}},
    {"name": "right", "base": {"mobile": True}},
]  # fmt: skip


def write_valid_files(folder, part, airs, plan) -> dict:
    """Valid files of every kind in `folder`, side by side (the allocation and the plan name the instance
    file patch.json): the patch's instance, an allocation of it, `plan` (a PlanData of it), an airs file,
    the built-in URDF and its sphere model. Returns the JSON documents by kind."""
    docs = {
        "allocation": allocation_document(part, airs),
        "plan": {**plan_to_json(plan), "instance_file": "patch.json"},
        "instance": instance_to_json(part.instance),
        "airs": AIRS,
        "spheres": yaml.safe_load(SPHERES.read_text()),
    }
    save_instance(part.instance, folder / "patch.json")
    for name, doc in docs.items():
        (folder / f"{name}.json").write_text(json.dumps(doc))
    (folder / "robot.urdf").write_text(URDF.read_text())
    (folder / "robot.spheres.yml").write_text(SPHERES.read_text())
    return docs


@pytest.fixture(scope="module")
def files(patch_plan, tight_patch_plan, tmp_path_factory):
    """Valid files of every kind (`write_valid_files`) of the session's patch plans: (part, folder, docs). The
    plan is the one with transitions too short (conftest.py), so it has waits and motion."""
    part, _, airs, _, _ = patch_plan
    folder = tmp_path_factory.mktemp("valid")
    plan = tight_patch_plan[1].plan
    assert plan.waits and plan.motion is not None
    return part, folder, write_valid_files(folder, part, airs, plan)


def read_plan_and_motion(path, part):
    """What `fpjax validate` reads before it checks: the plan, its waypoints against the part, and its motion
    (each laying on the AIR's next tool-path, with every step time)."""
    plan = load_plan(path)
    waypoint_of, _ = resolve(plan, part, str(path))
    if plan.motion is not None:
        plan_motions(plan, waypoint_of, list(part.instance.ids), str(path))


READERS = {
    "allocation": (fuzzing.ALLOCATION, lambda part: lambda p: load_allocation(p, part.instance)),
    "plan": (fuzzing.PLAN, lambda part: lambda p: read_plan_and_motion(p, part)),
    "airs": (fuzzing.AIRS, lambda part: read_airs_file),
    "instance": (fuzzing.INSTANCE, lambda part: load_instance),
    "spheres": (fuzzing.SPHERES, lambda part: lambda p: load_robot(str(URDF), spheres=str(p))),
}


def test_the_valid_files_are_read(files):
    part, folder, docs = files
    for name, (_, reader) in READERS.items():
        reader(part)(folder / f"{name}.json")  # nothing raised
    load_robot(str(folder / "robot.urdf"))
    assert main(["validate", str(folder / "plan.json")]) == 0


@pytest.mark.parametrize("name", READERS)
def test_json_readers_refuse_every_mutation(files, tmp_path, name):
    part, _, docs = files
    rules, reader = READERS[name]
    path = tmp_path / f"mutated-{name}.json"
    tally = fuzzing.fuzz(reader(part), path, lambda rng: fuzzing.json_mutation(docs[name], rules, rng), COUNT, 0)
    assert tally.failures == 0, tally.summary()
    assert tally.refused == COUNT
    assert len(tally.kinds) >= 8  # every kind that applies was tried (airs files have no ids)
    if name == "plan":  # its motion and its waits were among the places mutated
        assert tally.places["motion"] >= 25 and tally.places["waits"] >= 1, tally.places


def test_sphere_files_in_yaml_refuse_every_mutation(files, tmp_path):
    # The same mutations in a .yml file (JSON is YAML): read by the YAML parser.
    _, _, docs = files
    path = tmp_path / "mutated.spheres.yml"
    tally = fuzzing.fuzz(
        lambda p: load_robot(str(URDF), spheres=str(p)),
        path,
        lambda rng: fuzzing.json_mutation(docs["spheres"], fuzzing.SPHERES, rng),
        COUNT // 2,
        1,
    )
    assert tally.failures == 0, tally.summary()


def test_urdf_reader_refuses_every_mutation(tmp_path):
    path = tmp_path / "mutated.urdf"
    text = URDF.read_text()
    tally = fuzzing.fuzz(lambda p: load_robot(str(p), spheres=str(SPHERES)), path,
                         lambda rng: fuzzing.urdf_mutation(text, rng), COUNT, 0)  # fmt: skip
    assert tally.failures == 0, tally.summary()
    assert len(tally.kinds) == 9


def test_the_commands_refuse_every_bad_argument(files, tmp_path, capsys):
    part, folder, docs = files
    cases = fuzzing.argument_cases(folder, docs, tmp_path, np.random.default_rng(0), COUNT)
    failures = []
    for argv, guard in cases:
        guard.write_text("precious")
        capsys.readouterr()
        code = main(argv)
        err = capsys.readouterr().err
        if code != 2 or err.count("\n") != 1 or not err.startswith("fpjax") or guard.read_text() != "precious":
            failures.append((argv, code, err))
    assert failures == []
