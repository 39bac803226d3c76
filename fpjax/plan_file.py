"""`fpjax-plan/1` files (FORMATS.md): Stage 2's poses per step, self-contained, with the validator's report."""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from fpjax.allocation_file import air_to_json, parse_airs
from fpjax.config import AIRSpec
from fpjax.errors import InputError, key_path
from fpjax.files import check_keys, read_json, write_json_atomic
from fpjax.instance_file import check_format
from fpjax.kinematics.robots import Robot, robot_from_urdf
from fpjax.kinematics.sphere_file import parse_spheres, spheres_to_dict

FORMAT = "fpjax-plan/1"


@dataclass
class PlanData:
    """A plan as arrays (what the validator and the viewer read)."""

    instance: str
    instance_file: str | None
    allocation: str
    airs: tuple[AIRSpec, ...]
    robot: Robot
    deformation: tuple[float, float]
    base_z: np.ndarray  # [n]
    times: np.ndarray  # [T]
    bases: np.ndarray  # [T, n, 3]
    joints: np.ndarray  # [T, n, 6]
    waypoints: list[list[str | None]]  # [T][n] "ID/m" of active AIRs
    report: dict | None


def plan_to_json(plan: PlanData) -> dict:
    sphere_dict = spheres_to_dict(plan.robot.sphere_model)
    robots = [
        {
            "air": i,
            "name": plan.robot.name,
            "urdf": plan.robot.urdf,
            "base_z": float(plan.base_z[i]),
            "roller": {"radius": plan.robot.roller_radius, "deformation": list(plan.deformation)},
            "spheres": sphere_dict["collision_spheres"],
            "self_collision_ignore": sphere_dict.get("self_collision_ignore", {}),
            "joint_names": list(plan.robot.joint_names),
        }
        for i in range(len(plan.airs))
    ]
    steps = []
    for t in range(len(plan.times)):
        poses = [
            {
                "base": [float(v) for v in plan.bases[t, i]],
                "joints": [float(v) for v in plan.joints[t, i]],
                "waypoint": plan.waypoints[t][i],
            }
            for i in range(len(plan.airs))
        ]
        active = [i for i in range(len(plan.airs)) if plan.waypoints[t][i] is not None]
        steps.append({"time": float(plan.times[t]), "active": active, "poses": poses})
    out: dict[str, Any] = {"format": FORMAT, "instance": plan.instance}
    if plan.instance_file:
        out["instance_file"] = plan.instance_file
    out.update({"allocation": plan.allocation, "airs": [air_to_json(a) for a in plan.airs], "robots": robots})
    out["steps"] = steps
    if plan.report is not None:
        out["report"] = plan.report
    return out


def save_plan(plan: PlanData, path: str | os.PathLike) -> None:
    write_json_atomic(path, plan_to_json(plan))


def _floats(value: Any, n: int, file: str, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise InputError(file, where, f"expected {n} finite numbers", value)
    return arr


def parse_plan(data: Any, file: str) -> PlanData:
    check_keys(
        data, file, "", ("format", "instance", "allocation", "airs", "robots", "steps"), ("instance_file", "report")
    )
    check_format(data, file, FORMAT)
    airs = parse_airs(data["airs"], file)
    robots = data["robots"]
    if not isinstance(robots, list) or len(robots) != len(airs):
        raise InputError(file, "robots", f"expected one entry per AIR ({len(airs)})", robots)
    keys = ("air", "name", "urdf", "base_z", "roller", "spheres", "joint_names")
    for r, entry in enumerate(robots):
        check_keys(entry, file, key_path("robots", r), keys, ("self_collision_ignore",))
        if entry["urdf"] != robots[0]["urdf"] or entry["spheres"] != robots[0]["spheres"]:
            raise InputError(file, key_path("robots", r), "every AIR must use the same robot model (for now)")
    first = robots[0]
    model = parse_spheres(
        {"collision_spheres": first["spheres"], "self_collision_ignore": first.get("self_collision_ignore", {})},
        file,
    )
    robot = robot_from_urdf(first["urdf"], model, f"{file}: robots[0].urdf", file)
    if list(first["joint_names"]) != list(robot.joint_names):
        raise InputError(file, "robots[0].joint_names", f"expected {list(robot.joint_names)}", first["joint_names"])
    deformation = tuple(_floats(first["roller"].get("deformation"), 2, file, "robots[0].roller.deformation"))
    base_z = np.array([float(e["base_z"]) for e in robots])
    n, dof = len(airs), len(robot.joint_names)
    steps = data["steps"]
    if not isinstance(steps, list):
        raise InputError(file, "steps", "expected a list", steps)
    T = len(steps)
    times, bases, joints = np.zeros(T), np.zeros((T, n, 3)), np.zeros((T, n, dof))
    waypoints: list[list[str | None]] = []
    for t, step in enumerate(steps):
        at = key_path("steps", t)
        check_keys(step, file, at, ("time", "active", "poses"))
        times[t] = float(step["time"])
        if not isinstance(step["poses"], list) or len(step["poses"]) != n:
            raise InputError(file, f"{at}.poses", f"expected {n} poses", step["poses"])
        row = []
        for i, pose in enumerate(step["poses"]):
            where = f"{at}.poses[{i}]"
            check_keys(pose, file, where, ("base", "joints", "waypoint"))
            bases[t, i] = _floats(pose["base"], 3, file, f"{where}.base")
            joints[t, i] = _floats(pose["joints"], dof, file, f"{where}.joints")
            row.append(pose["waypoint"])
        waypoints.append(row)
    return PlanData(
        data["instance"],
        data.get("instance_file"),
        data["allocation"],
        airs,
        robot,
        deformation,
        base_z,
        times,
        bases,
        joints,
        waypoints,
        data.get("report"),
    )


def load_plan(path: str | os.PathLike) -> PlanData:
    return parse_plan(read_json(path), str(path))
