"""A tiny allocation of the dome (two solutions, no Stage 1 run) and a four-step plan of random joints
within the limits (no Stage 2 run), written as files, for the viewer's tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from fpjax.allocation_file import air_to_json
from fpjax.config import identical_airs
from fpjax.files import write_json_atomic
from fpjax.kinematics.robots import load_robot
from fpjax.plan_file import PlanData, save_plan

PLAN_TIMES = np.array([19.72, 23.0, 30.0, 45.0])
PLANNED = 1  # the plan is of solution #1


def write_tiny_run(folder: Path, instance) -> tuple[Path, Path]:
    """(allocation file, plan file) in `folder`, as `fpjax allocate` and `fpjax plan` would name them."""
    airs = identical_airs(2)
    ids = list(instance.ids)
    # Both solutions keep each AIR's tool-paths in the file's (layer by layer) order.
    alternate = [ids[0::2], ids[1::2]]
    in_threes = [[p for k, p in enumerate(ids) if (k // 3) % 2 == i] for i in range(2)]
    allocation = {
        "format": "fpjax-allocation/1",
        "instance": "dome",
        "airs": [air_to_json(a) for a in airs],
        "objectives": ["makespan", "min_distance"],
        "solutions": [
            {"objectives": {"makespan": 960.0, "min_distance": 0.2}, "sequences": alternate},
            {"objectives": {"makespan": 990.0, "min_distance": 0.3}, "sequences": in_threes},
        ],
        "chosen": 0,
    }
    alloc_file = folder / "dome.alloc.json"
    write_json_atomic(alloc_file, allocation)

    robot = load_robot("fpjax-6dof")
    rng = np.random.default_rng(0)
    T = len(PLAN_TIMES)
    joints = rng.uniform(0.5 * robot.lower, 0.5 * robot.upper, size=(T, 2, robot.chain.dof))
    bases = np.zeros((T, 2, 3))
    bases[:, 0] = [1.1, 0.1, 3.0]
    bases[:, 1] = [-1.1, -0.1, 0.0]
    bases[2:, 0, 2] = -3.0  # from step 1 to 2 the yaw crosses pi: it turns the short way (0.28 rad)
    plan = PlanData(
        instance="dome",
        instance_file=None,
        allocation=f"{alloc_file.name}#{PLANNED}",
        airs=airs,
        sequences=in_threes,
        robot=robot,
        deformation=(0.0, 0.02),
        base_z=np.full(2, 0.3),
        times=PLAN_TIMES,
        bases=bases,
        joints=joints,
        waypoints=[[None, None] for _ in range(T)],
        report=None,
    )
    plan_file = folder / "dome.plan.json"
    save_plan(plan, plan_file)
    return alloc_file, plan_file
