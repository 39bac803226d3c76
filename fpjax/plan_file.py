"""`fpjax-plan/5` files (FORMATS.md): Stage 2's poses per step, the waits it added before tool-paths' starts
and every AIR's motion (its layings' knots and its moves between tool-paths), self-contained, with the
validator's report. Version 4 (no waits) and version 2 files (no waits, no motion) are read too; version
3's motion (the waypoints joined in the joints) is refused."""

from __future__ import annotations

import dataclasses
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fpjax.allocation_file import air_to_json, parse_airs
from fpjax.config import AIRSpec
from fpjax.errors import InputError, key_path
from fpjax.files import check_keys, integer, number, numbers, read_data, read_json, text, write_json_atomic
from fpjax.instance_file import check_format
from fpjax.kinematics.robots import Robot, robot_from_urdf
from fpjax.kinematics.sphere_file import parse_spheres, spheres_to_dict
from fpjax.planning.motion import DEFAULT_MOTION, MOVES, LayingData, MotionLimits, MoveData

FORMAT = "fpjax-plan/5"
READS = ("fpjax-plan/2", "fpjax-plan/4", FORMAT)  # version 4 has no `waits`; version 2 no `motion` either
STALE = {"fpjax-plan/3": "its motion joins the waypoints in the joints, off the tool-path: plan it again"}
TIME_TOLERANCE = 1e-9  # s: a move may start this much before the one before it ends


@dataclass(frozen=True)
class PlanMotion:
    """Every AIR's motion (planning/motion.py): its layings' knots and its moves between tool-paths, with the
    limits they were timed by."""

    limits: MotionLimits
    moves: tuple[tuple[MoveData, ...], ...]  # per AIR, in time order
    layings: tuple[tuple[LayingData, ...], ...]  # per AIR, in the order it lays them


@dataclass
class PlanData:
    """A plan as arrays (what the validator and the viewer read)."""

    instance: str
    instance_file: str | None
    allocation: str
    airs: tuple[AIRSpec, ...]
    sequences: list[list[str]]  # per AIR, the tool-path ids it lays in order (the allocation's solution)
    robot: Robot
    deformation: tuple[float, float]
    base_z: np.ndarray  # [n]
    times: np.ndarray  # [T]
    bases: np.ndarray  # [T, n, 3]
    joints: np.ndarray  # [T, n, 6]
    waypoints: list[list[str | None]]  # [T][n] "ID/m" of active AIRs
    report: dict | None
    motion: PlanMotion | None = None
    waits: dict[str, float] = field(default_factory=dict)  # tool-path id -> s added before its start (Stage 2)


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
    out.update({"allocation": plan.allocation, "airs": [air_to_json(a) for a in plan.airs]})
    out["sequences"] = [list(seq) for seq in plan.sequences]
    if plan.waits:
        out["waits"] = {pid: float(s) for pid, s in plan.waits.items()}
    out["robots"] = robots
    out["steps"] = steps
    if plan.motion is not None:
        out["motion"] = {
            "limits": plan.motion.limits.to_json(),
            "moves": [
                [{"kind": m.kind, "t0": m.t0, "t1": m.t1, "from": list(m.a), "to": list(m.b)} for m in moves]
                for moves in plan.motion.moves
            ],
            "layings": [
                [{"path": lay.path, "times": list(lay.times), "joints": [list(q) for q in lay.joints]} for lay in air]
                for air in plan.motion.layings
            ],
        }
    if plan.report is not None:
        out["report"] = plan.report
    return out


def save_plan(plan: PlanData, path: str | os.PathLike) -> None:
    write_json_atomic(path, plan_to_json(plan))


def _robot(robots: Any, n: int, file: str) -> tuple[Robot, tuple[float, float], np.ndarray]:
    """The one robot model every AIR uses, its roller's deformation range and each AIR's base height."""
    if not isinstance(robots, list) or len(robots) != n:
        raise InputError(file, "robots", f"expected one entry per AIR ({n})", robots)
    keys = ("air", "name", "urdf", "base_z", "roller", "spheres", "joint_names")
    for r, entry in enumerate(robots):
        at = key_path("robots", r)
        check_keys(entry, file, at, keys, ("self_collision_ignore",))
        integer(entry["air"], file, f"{at}.air", r, r)
        text(entry["name"], file, f"{at}.name")
        text(entry["urdf"], file, f"{at}.urdf")
        number(entry["base_z"], file, f"{at}.base_z")
        for key in ("urdf", "roller", "spheres", "self_collision_ignore", "joint_names"):
            if entry.get(key) != robots[0].get(key):
                raise InputError(file, f"{at}.{key}", "every AIR must use the same robot model (for now)")
    first = robots[0]
    table = {"collision_spheres": first["spheres"], "self_collision_ignore": first.get("self_collision_ignore", {})}
    try:
        model = parse_spheres(table, file)
    except InputError as err:  # name the plan's own keys
        key = (err.key or "").replace("collision_spheres", "robots[0].spheres", 1)
        raise err.renamed(key.replace("self_collision_ignore", "robots[0].self_collision_ignore", 1)) from None
    robot = robot_from_urdf(first["urdf"], model, f"{file}: robots[0].urdf", f"{file}: robots[0].spheres")
    if first["joint_names"] != list(robot.joint_names):
        raise InputError(
            file, "robots[0].joint_names", f"expected the URDF's {list(robot.joint_names)}", first["joint_names"]
        )
    roller = check_keys(first["roller"], file, "robots[0].roller", ("radius", "deformation"))
    if number(roller["radius"], file, "robots[0].roller.radius") != robot.roller_radius:
        raise InputError(
            file,
            "robots[0].roller.radius",
            f"differs from the URDF's roller ({robot.roller_radius:g})",
            roller["radius"],
        )
    lo, hi = numbers(roller["deformation"], 2, file, "robots[0].roller.deformation")
    if not 0 <= lo <= hi < robot.roller_radius:
        raise InputError(
            file,
            "robots[0].roller.deformation",
            "expected 0 <= min <= max < the roller's radius",
            roller["deformation"],
        )
    return robot, (lo, hi), np.array([float(e["base_z"]) for e in robots])


def parse_plan(data: Any, file: str) -> PlanData:
    """A PlanData from parsed JSON; every bad value raises one InputError naming the file and key. The
    waypoint labels and sequences are checked against the part by the validator (it has the part)."""
    check_keys(
        data,
        file,
        "",
        ("format", "instance", "allocation", "airs", "sequences", "robots", "steps"),
        ("instance_file", "report", "motion", "waits"),
    )
    if data.get("format") in STALE:
        raise InputError(
            file, "format", f"a {data['format']} plan is no longer read ({STALE[data['format']]})", data["format"]
        )
    if data.get("format") in READS[:-1]:
        newer = ("waits",) + (("motion",) if data["format"] == READS[0] else ())
        for key in newer:
            if key in data:
                raise InputError(file, key, f"a {data['format']} plan has none (it came with {FORMAT})")
    else:
        check_format(data, file, FORMAT)
    for key in ("instance", "allocation") + (("instance_file",) if "instance_file" in data else ()):
        text(data[key], file, key)
    airs = parse_airs(data["airs"], file)
    n = len(airs)
    sequences = data["sequences"]
    if not isinstance(sequences, list) or len(sequences) != n:
        raise InputError(file, "sequences", f"expected one list of tool-path ids per AIR ({n})", sequences)
    for i, seq in enumerate(sequences):
        if not isinstance(seq, list) or not all(isinstance(pid, str) for pid in seq):
            raise InputError(file, key_path("sequences", i), "expected a list of tool-path ids", seq)
    waits = _waits(data.get("waits", {}), sequences, file)
    robot, deformation, base_z = _robot(data["robots"], n, file)
    dof = len(robot.joint_names)
    steps = data["steps"]
    if not isinstance(steps, list):
        raise InputError(file, "steps", "expected a list", steps)
    T = len(steps)
    times, bases, joints = np.zeros(T), np.zeros((T, n, 3)), np.zeros((T, n, dof))
    waypoints: list[list[str | None]] = []
    for t, step in enumerate(steps):
        at = key_path("steps", t)
        check_keys(step, file, at, ("time", "active", "poses"))
        times[t] = number(step["time"], file, f"{at}.time")
        if not isinstance(step["poses"], list) or len(step["poses"]) != n:
            raise InputError(file, f"{at}.poses", f"expected {n} poses", step["poses"])
        row = []
        for i, pose in enumerate(step["poses"]):
            where = f"{at}.poses[{i}]"
            check_keys(pose, file, where, ("base", "joints", "waypoint"))
            bases[t, i] = numbers(pose["base"], 3, file, f"{where}.base")
            joints[t, i] = numbers(pose["joints"], dof, file, f"{where}.joints")
            label = pose["waypoint"]
            if label is not None and not (isinstance(label, str) and "/" in label):
                raise InputError(file, f"{where}.waypoint", "expected null or a waypoint 'ID/m'", label)
            row.append(label)
        if step["active"] != [i for i in range(n) if row[i] is not None]:
            raise InputError(file, f"{at}.active", "expected the AIRs whose pose names a waypoint", step["active"])
        waypoints.append(row)
    return PlanData(
        data["instance"],
        data.get("instance_file"),
        data["allocation"],
        airs,
        [list(seq) for seq in sequences],
        robot,
        deformation,
        base_z,
        times,
        bases,
        joints,
        waypoints,
        data.get("report"),
        _motion(data["motion"], n, dof, file) if "motion" in data else None,
        waits,
    )


def _waits(data: Any, sequences: list[list[str]], file: str) -> dict[str, float]:
    """`waits`: {tool-path id of some AIR's sequence: seconds > 0}."""
    if not isinstance(data, dict):
        raise InputError(file, "waits", "expected an object of tool-path id: seconds", data)
    laid = {pid for seq in sequences for pid in seq}
    out = {}
    for pid, seconds in data.items():
        if pid not in laid:
            raise InputError(file, f"waits.{pid}", "not a tool-path of the plan's sequences", pid)
        out[pid] = number(seconds, file, f"waits.{pid}", positive=True)
    return out


def _motion(data: Any, n: int, dof: int, file: str) -> PlanMotion:
    """The `motion` object: its limits (every MotionLimits field, numbers; `carry` null or one per joint) and
    per AIR its moves (a known kind, 0 <= t0 <= t1, configurations of 3 + dof numbers), in time order."""
    check_keys(data, file, "motion", ("limits", "moves", "layings"))
    limits = motion_limits(data["limits"], file, "motion.limits", dof)
    out = []
    for at, air in _per_air(data["moves"], n, file, "moves"):
        rows, last = [], -np.inf
        for j, move in enumerate(air):
            where = key_path(at, j)
            check_keys(move, file, where, ("kind", "t0", "t1", "from", "to"))
            if move["kind"] not in MOVES:
                raise InputError(file, f"{where}.kind", f"unknown (known: {', '.join(MOVES)})", move["kind"])
            t0, t1 = number(move["t0"], file, f"{where}.t0"), number(move["t1"], file, f"{where}.t1")
            if not 0 <= t0 <= t1 or t0 < last - TIME_TOLERANCE:  # sums of durations round
                raise InputError(file, f"{where}.t0", "expected 0 <= t0 <= t1, after the AIR's move before", [t0, t1])
            a = numbers(move["from"], 3 + dof, file, f"{where}.from")
            b = numbers(move["to"], 3 + dof, file, f"{where}.to")
            rows.append(MoveData(move["kind"], t0, t1, tuple(a), tuple(b)))
            last = t1
        out.append(tuple(rows))
    return PlanMotion(limits, tuple(out), _layings(data["layings"], n, dof, file))


PER_JOINT = ("joint_acceleration", "joint_jerk")  # MotionLimits fields that take one number or one per joint


def motion_limits(raw: Any, file: str, where: str, dof: int, base: MotionLimits | None = None) -> MotionLimits:
    """A MotionLimits from an object of its fields (docs/model.md, "Executable motion"): every field when
    `base` is None (a plan's), else any of them, the others `base`'s (a `--motion-limits` file). Numbers
    above 0 (`lift` at least 0); `joint_acceleration` and `joint_jerk` one or one per joint (dof); `carry`
    null or dof numbers. Every bad value is an InputError naming `where`.key."""
    fields = tuple(f.name for f in dataclasses.fields(MotionLimits))
    raw = check_keys(raw, file, where, fields if base is None else (), () if base is None else fields)
    values = {}
    for key, value in raw.items():
        at = f"{where}.{key}" if where else key
        if key == "carry":
            values[key] = None if value is None else tuple(numbers(value, dof, file, at))
        elif key in PER_JOINT and isinstance(value, list):
            got = numbers(value, dof, file, at)
            if min(got) <= 0:
                raise InputError(file, at, "must be positive numbers", value)
            values[key] = tuple(got)
        else:
            lift = key == "lift"  # 0: no rise; every other limit or length above 0
            values[key] = number(value, file, at, minimum=0.0 if lift else None, positive=not lift)
    return MotionLimits(**values) if base is None else dataclasses.replace(base, **values)


def _per_air(data: Any, n: int, file: str, what: str):
    """(key, list) of `motion.<what>`'s one list per AIR, each checked to be a list."""
    if not isinstance(data, list) or len(data) != n:
        raise InputError(file, f"motion.{what}", f"expected one list of {what} per AIR ({n})", data)
    for i, air in enumerate(data):
        at = key_path(f"motion.{what}", i)
        if not isinstance(air, list):
            raise InputError(file, at, f"expected a list of {what}", air)
        yield at, air


def _layings(data: Any, n: int, dof: int, file: str) -> tuple[tuple[LayingData, ...], ...]:
    """`motion.layings`: per AIR its layings, each a tool-path id, knot times increasing and one joint
    vector of dof numbers per time (checked against the steps by the validator, which has the part)."""
    out = []
    for at, air in _per_air(data, n, file, "layings"):
        rows = []
        for j, lay in enumerate(air):
            where = key_path(at, j)
            check_keys(lay, file, where, ("path", "times", "joints"))
            text(lay["path"], file, f"{where}.path")
            times = lay["times"]
            if not isinstance(times, list) or not times:
                raise InputError(file, f"{where}.times", "expected a list of times", times)
            t = numbers(times, len(times), file, f"{where}.times")
            if np.any(np.diff(t) <= 0):
                raise InputError(file, f"{where}.times", "expected increasing times", times)
            joints = lay["joints"]
            if not isinstance(joints, list) or len(joints) != len(t):
                raise InputError(file, f"{where}.joints", f"expected one joint vector per time ({len(t)})", joints)
            q = [tuple(numbers(row, dof, file, key_path(f"{where}.joints", r))) for r, row in enumerate(joints)]
            rows.append(LayingData(lay["path"], tuple(float(x) for x in t), tuple(q)))
        out.append(tuple(rows))
    return tuple(out)


def read_motion_limits(path: str | os.PathLike, dof: int) -> MotionLimits:
    """A `--motion-limits` file (JSON, or YAML by its suffix): any of MotionLimits' fields, the others the
    defaults (`motion_limits`)."""
    return motion_limits(read_data(path), str(path), "", dof, DEFAULT_MOTION)


def load_plan(path: str | os.PathLike) -> PlanData:
    return parse_plan(read_json(path), str(path))
