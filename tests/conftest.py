"""Shared fixtures: the built-in parts are built once per test session, and so is the dome patch's plan
that the planner's and the validator's tests read. Compiled functions are kept on disk for the session
(JAX's persistent compilation cache in a temporary folder, shared with the commands the tests start as
subprocesses through FPJAX_COMPILATION_CACHE): a kernel compiled by one test is read back by the next."""

import dataclasses
import os

import jax
import numpy as np
import pytest

from fpjax.surfaces import curved_surface, dome


@pytest.fixture(scope="session", autouse=True)
def compilation_cache(tmp_path_factory):
    # One folder for the whole run: with pytest-xdist each worker has a base folder of its own below a
    # shared one, and every worker reads what the others compiled.
    root = tmp_path_factory.getbasetemp()
    folder = root.parent if root.name.startswith("popen-gw") else root
    folder = str(folder / "jax-cache")
    before = jax.config.jax_compilation_cache_dir, jax.config.jax_persistent_cache_min_compile_time_secs
    jax.config.update("jax_compilation_cache_dir", folder)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)  # as fpjax.compile_cache.enable
    os.environ["FPJAX_COMPILATION_CACHE"] = folder
    yield folder
    jax.config.update("jax_compilation_cache_dir", before[0])
    jax.config.update("jax_persistent_cache_min_compile_time_secs", before[1])


@pytest.fixture(scope="session")
def dome_part():
    return dome()


@pytest.fixture(scope="session")
def curved_part():
    return curved_surface()


@pytest.fixture(scope="session")
def patch_plan(dome_part):
    """The dome patch (tests/instances.py) planned with two mobile AIRs, the second 0.4 s later to start
    (its transition 20.12 s): the steps alternate between the AIRs, and the second one holds a start pose
    at step 0. Returns (part, planner, airs, result, plan) with plan the PlanData the validator reads."""
    import fpjax.kinematics  # noqa: F401  (float64)
    from fpjax.config import identical_airs
    from fpjax.kinematics.robots import load_robot
    from fpjax.parts import Part
    from fpjax.planning.planner import Planner, plan_data
    from tests.instances import PATCH_SEQUENCES, patch_instance

    inst = patch_instance(dome_part)
    part = Part(inst, dome_part[1], None)
    planner = Planner(inst, part.mesh, load_robot())
    first, second = identical_airs(2, transition_time=19.72)
    airs = (first, dataclasses.replace(second, transition_time=20.12))
    result = planner.plan(airs, PATCH_SEQUENCES)
    return part, planner, airs, result, plan_data(result, planner, airs, "dome-patch", None, "patch.alloc.json#0")


@pytest.fixture(scope="session")
def ur_patch_plan(dome_part):
    """The same patch and AIRs as `patch_plan` with the UR-like arm of tests/robots (an offset wrist: every
    seed and reach test numerical, tool-paths checked by `solve_path`), planned as `fpjax plan` plans it:
    the steps, the motion, the report (stage2.plan_solution). Returns (part, planner, airs, the last
    round's steps, plan)."""
    from pathlib import Path

    from fpjax.config import identical_airs
    from fpjax.kinematics.robots import load_robot
    from fpjax.parts import Part
    from fpjax.planning.planner import Planner
    from fpjax.planning.stage2 import plan_solution
    from tests.instances import PATCH_SEQUENCES, patch_instance

    inst = patch_instance(dome_part)
    part = Part(inst, dome_part[1], None)
    planner = Planner(inst, part.mesh, load_robot(str(Path(__file__).parent / "robots" / "ur-like.urdf")))
    first, second = identical_airs(2, transition_time=19.72)
    airs = (first, dataclasses.replace(second, transition_time=20.12))
    got = plan_solution(planner, part, airs, PATCH_SEQUENCES, ("dome-patch", None, "ur.alloc.json#0"))
    return part, planner, airs, got.result, got.plan


@pytest.fixture(scope="session")
def patch_motion(patch_plan):
    """The patch plan with its motion planned: (part, model, plan, its motions)."""
    from fpjax.planning.motion_check import plan_motions
    from fpjax.planning.transitions import plan_motion
    from fpjax.planning.validate import PartModel, resolve

    part, _, _, _, plan = patch_plan
    plan = dataclasses.replace(plan)
    model = PartModel.of(part)
    plan.motion = plan_motion(plan, part, model=model)
    waypoint_of, _ = resolve(plan, part)
    return part, model, plan, plan_motions(plan, waypoint_of)


FIXED_BASES = [(1.1 * np.cos(np.radians(a)), 1.1 * np.sin(np.radians(a)), 0.3) for a in (30.0, 180.0)]


@pytest.fixture(scope="session")
def patch_fixed_plan(patch_plan):
    """The same patch and sequences with two fixed bases, 1.1 m from the dome's axis at 30 and 180 deg
    (from 0.75 m the wrist could not bend down onto the opening's waypoints). Returns (part, plan)."""
    from fpjax.planning.planner import plan_data
    from tests.instances import PATCH_SEQUENCES

    part, planner, airs, _, _ = patch_plan
    fixed = tuple(dataclasses.replace(a, mobile=False, position=p, yaw=0.0) for a, p in zip(airs, FIXED_BASES))
    result = planner.plan(fixed, PATCH_SEQUENCES)
    assert result.failures == []
    return part, plan_data(result, planner, fixed, "dome-patch", None, "fixed.alloc.json#0")


TIGHT = 8.0  # s: the patch's t^t for `tight_patch_plan` (a drive and a fold take 10-12 s)


@pytest.fixture(scope="session")
def tight_patch_plan(patch_plan, tmp_path_factory):
    """`fpjax plan` of the patch's allocation (its instance file naming the dome's mesh) with t^t = 8 s
    (8.4 s for the second AIR): transitions short of their windows, so the plan waits (planning/stage2.py).
    Returns (part, the Stage2 that plan_solution returned to the command, what it printed, the plan file)."""
    import contextlib
    import io

    from fpjax.cli import main
    from fpjax.planning import stage2
    from tests.instances import save_patch
    from tests.test_planner import write_patch_allocation

    part, _, airs, _, _ = patch_plan
    folder = tmp_path_factory.mktemp("tight")
    save_patch(folder, part.instance, part.mesh)
    tight = [
        {
            "name": a.name,
            "speed": a.speed,
            "transition_time": TIGHT + 0.4 * i,
            "idle_weight": 1.0,
            "base": {"mobile": True},
        }
        for i, a in enumerate(airs)
    ]
    alloc = write_patch_allocation(folder, tight)
    got = []
    plan_solution = stage2.plan_solution

    def recorded(*args, **kwargs):
        got.append(plan_solution(*args, **kwargs))
        return got[-1]

    out, printed = folder / "tight.plan.json", io.StringIO()
    with pytest.MonkeyPatch.context() as mp, contextlib.redirect_stdout(printed):
        mp.setattr(stage2, "plan_solution", recorded)
        code = main(["plan", alloc, "--quiet", "-o", str(out)])
    assert code == 0, printed.getvalue()
    return part, got[0], printed.getvalue(), out
