"""Nothing lost: `fpjax allocate`, `fpjax plan` and a study killed (SIGKILL) at several moments, from the
start to the very write of a file, leave each file either as it was before or complete as the run writes
it, never part of one; and the study, run again, resumes and ends with the files of a run never killed.

The moments: "during the write" (the writer's temporary file complete, the rename onto its target
about to happen: WRITE_KILLER), and a random one (seeded) before it."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from experiments import igd_convergence
from fpjax.cli import main
from fpjax.instance_file import save_instance
from tests.instances import save_patch

pytestmark = pytest.mark.xdist_group("patch_plan")  # one worker computes the session's patch plan

ROOT = Path(__file__).resolve().parents[1]


def start(args: list[str]) -> subprocess.Popen:
    """A command in a fresh process (the session's compilation cache: conftest.py sets it in the env)."""
    return subprocess.Popen(
        [sys.executable, *args], cwd=ROOT, env=os.environ.copy(), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )


def whole_run(args: list[str]) -> float:
    """Seconds a run takes to the end (it must succeed)."""
    t0 = time.perf_counter()
    proc = start(args)
    _, err = proc.communicate()
    assert proc.returncode == 0, err.decode()[-2000:]
    return time.perf_counter() - t0


# `python -c WRITE_KILLER WATCH -m MODULE ARG...` runs the command, but the rename that would put WATCH in
# place (fpjax.files.write_bytes_atomic's os.replace) SIGKILLs the process instead: the moment a write is
# closest to done, its temporary file complete and the target not yet replaced. A kill at a time read by
# polling for that temporary file missed it when the write was quicker than the poll.
WRITE_KILLER = """
import os, runpy, signal, sys
watch, module = os.path.abspath(sys.argv[1]), sys.argv[3]
replace = os.replace


def replace_or_die(src, dst, *args, **kwargs):
    if os.path.abspath(os.fspath(dst)) == watch:
        os.kill(os.getpid(), signal.SIGKILL)
    return replace(src, dst, *args, **kwargs)


os.replace = replace_or_die
sys.argv = [module, *sys.argv[4:]]
runpy.run_module(module, run_name="__main__", alter_sys=True)
"""


def killed(args: list[str], delay: float | None, watch: Path | None = None) -> tuple[bool, float]:
    """Run `args` (-m MODULE ARG...) and SIGKILL it after `delay` seconds, or (`delay` None) at its write of
    `watch` (WRITE_KILLER). Returns whether it was killed before it ended, and when (s from its start)."""
    t0 = time.perf_counter()
    proc = start(args if delay is not None else ["-c", WRITE_KILLER, str(watch), *args])
    try:
        proc.wait(timeout=delay)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGKILL)
    proc.communicate()
    return proc.returncode == -signal.SIGKILL, time.perf_counter() - t0


def moment(until: float, seed: int) -> float:
    """A random moment of a run before `until` s (from its start-up on)."""
    return float(np.random.default_rng(seed).uniform(0.1, 0.8)) * until


@pytest.fixture(scope="module")
def patch_files(patch_plan, tmp_path_factory):
    """The patch's instance file (naming the dome's mesh, as the session's patch plan has it: the plan's
    kernels are the ones compiled for it), an allocation of it and a plan of it (tests/test_fuzz.py's
    documents)."""
    from fpjax.plan_file import plan_to_json
    from tests.test_fuzz import allocation_document

    part, _, airs, _, plan = patch_plan
    folder = tmp_path_factory.mktemp("kill")
    save_patch(folder, part.instance, part.mesh)
    (folder / "allocation.json").write_text(json.dumps(allocation_document(part, airs)))
    (folder / "plan.json").write_text(json.dumps({**plan_to_json(plan), "instance_file": "patch.json"}))
    return folder


def check_kills(args, out: Path, before: bytes, seed: int) -> tuple[int, bytes]:
    """Kill the command `args` (writing `out`, which holds `before`) during its write, then at a random
    moment before it (a run's start-up, its compiling and its work); returns how many runs were killed
    before they ended, and the whole run's file (the same command run to its end in this process: the
    same seed writes the same bytes). Each time `out` is `before` or the whole run's file."""
    out.write_bytes(before)
    assert main(args[2:]) == 0  # args: -m fpjax.cli COMMAND ...
    after = out.read_bytes()
    assert after != before
    hits = 0
    out.write_bytes(before)
    hit, writing = killed(args, None, out)
    hits += hit
    assert out.read_bytes() in (before, after), f"{out.name} is neither file after a kill while written"
    out.write_bytes(before)
    hits += killed(args, moment(writing, seed))[0]
    assert out.read_bytes() == before, f"{out.name} changed after a kill before it was written"
    return hits, after


def test_allocate_killed_leaves_the_old_file_or_the_new_one(patch_files):
    # The panel's search of tests/test_allocate.py's command (PANEL_SEARCH_ARGS: one compiled program for both).
    from tests.instances import PANEL_SEARCH_ARGS, flat_panel

    save_instance(flat_panel(), patch_files / "panel.json")
    out = patch_files / "a.json"
    before = (patch_files / "allocation.json").read_bytes()  # an earlier allocation, which a kill must not lose
    args = ["-m", "fpjax.cli", "allocate", str(patch_files / "panel.json"), *PANEL_SEARCH_ARGS, "--quiet"]
    assert check_kills([*args, "-o", str(out)], out, before, seed=0)[0] == 2


def test_plan_killed_leaves_the_old_file_or_the_new_one(patch_files):
    out = patch_files / "p.json"
    before = (patch_files / "plan.json").read_bytes()
    args = ["-m", "fpjax.cli", "plan", str(patch_files / "allocation.json"), "--steps", "6", "-o", str(out)]
    hits, after = check_kills(args, out, before, seed=1)
    assert hits == 2
    assert len(json.loads(after)["steps"]) == 6


def test_a_study_killed_resumes_to_the_files_of_an_unbroken_run(tmp_path):
    # The quick IGD study writes its reference front, its curves, the figure and the report, recording
    # each finished stage in stages.json. Killed while writing files picked at random (each run resumes
    # what the last one left), then run to its end: the files of a run never killed, byte for byte.
    # The unbroken run is the study run in this process (the command's --quick is this config).
    reference, broken = tmp_path / "reference", tmp_path / "broken"
    args = ["-m", "experiments.igd_convergence", "--quick", "--out"]
    assert igd_convergence.main(dataclasses.replace(igd_convergence.QUICK, out=str(reference))) == 0
    final = {p.name: p.read_bytes() for p in reference.iterdir() if p.is_file()}
    stages = json.loads(final["stages.json"])
    written = sorted(name for name in final if name != "stages.json")
    targets = list(np.random.default_rng(2).permutation(written)[:2])
    targets.sort(key=written.index)
    hits = 0
    for name in targets:
        broken.mkdir(exist_ok=True)
        hits += killed([*args, str(broken)], None, broken / name)[0]
        for p in broken.iterdir():
            if p.name.startswith("."):  # a writer's temporary file, never read
                continue
            if p.name == "stages.json":  # rewritten as stages finish: each time a subset of the last
                done = json.loads(p.read_bytes())
                assert all(stages[k] == v for k, v in done.items())
            else:
                assert p.read_bytes() == final[p.name], f"{p.name} differs after a kill while writing {name}"
    assert hits == 2
    whole_run([*args, str(broken)])
    assert {p.name: p.read_bytes() for p in broken.iterdir() if p.is_file() and not p.name.startswith(".")} == final
