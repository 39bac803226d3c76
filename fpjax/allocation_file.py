"""`fpjax-allocation/1` files (FORMATS.md): Stage 1's front and chosen solution; the AIRs' list."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fpjax import __version__
from fpjax.config import OBJECTIVES, AIRSpec, facing_yaw
from fpjax.errors import InputError, key_path
from fpjax.files import check_keys, integer, number, read_json, text, write_json_atomic
from fpjax.instance import Instance
from fpjax.instance_file import check_format

FORMAT = "fpjax-allocation/1"


def air_to_json(air: AIRSpec) -> dict:
    base = {"mobile": True} if air.mobile else {"mobile": False, "position": list(air.position), "yaw": air.yaw}
    return {
        "name": air.name,
        "speed": air.speed,
        "transition_time": air.transition_time,
        "idle_weight": air.idle_weight,
        "base": base,
    }


def _positive(value: Any, file: str, where: str, allow_zero: bool = False) -> float:
    if (
        isinstance(value, bool)
        or not isinstance(value, (int, float))
        or not np.isfinite(value)
        or value < 0
        or (value == 0 and not allow_zero)
    ):
        raise InputError(file, where, "must be a positive number" if not allow_zero else "must be a number >= 0", value)
    return float(value)


def parse_airs(data: Any, file: str, where: str = "airs", face=None) -> tuple[AIRSpec, ...]:
    """The `airs` list of FORMATS.md (also accepted as a file holding just the list, or {"airs": [...]}).
    A fixed base without `yaw` faces `face` (x, y: the part's centre), or has yaw 0 without it."""
    if isinstance(data, dict) and set(data) == {"airs"}:
        data = data["airs"]
    if not isinstance(data, list) or not data:
        raise InputError(file, where, "expected a non-empty list of AIRs", data)
    airs = []
    for i, item in enumerate(data):
        at = key_path(where, i)
        check_keys(item, file, at, ("base",), ("name", "speed", "transition_time", "idle_weight"))
        base = item["base"]
        check_keys(base, file, f"{at}.base", ("mobile",), ("position", "yaw"))
        if not isinstance(base["mobile"], bool):
            raise InputError(file, f"{at}.base.mobile", "expected true or false", base["mobile"])
        position = None
        if not base["mobile"]:
            pos = base.get("position")
            if not (
                isinstance(pos, list)
                and len(pos) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) and np.isfinite(c) for c in pos)
            ):
                raise InputError(
                    file, f"{at}.base.position", "a fixed base needs [x, y, z] (the centre of the base's top)", pos
                )
            position = tuple(float(c) for c in pos)
        elif "position" in base:
            raise InputError(file, f"{at}.base.position", "a mobile base has no fixed position", base["position"])
        yaw = base.get("yaw", facing_yaw(position, face))
        if isinstance(yaw, bool) or not isinstance(yaw, (int, float)) or not np.isfinite(yaw):
            raise InputError(file, f"{at}.base.yaw", "expected a number (radians)", yaw)
        name = item.get("name", f"air{i + 1}")
        if not isinstance(name, str) or not name:
            raise InputError(file, f"{at}.name", "expected a non-empty string", name)
        airs.append(
            AIRSpec(
                name=name,
                speed=_positive(item.get("speed", 0.1), file, f"{at}.speed"),
                transition_time=_positive(
                    item.get("transition_time", 19.72), file, f"{at}.transition_time", allow_zero=True
                ),
                idle_weight=_positive(item.get("idle_weight", 1.0), file, f"{at}.idle_weight", allow_zero=True),
                mobile=base["mobile"],
                position=position,
                yaw=float(yaw),
            )
        )
    names = [a.name for a in airs]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise InputError(file, f"{key_path(where, i)}.name", "duplicate AIR name", name)
    return tuple(airs)


def allocation_to_json(result, instance_ref: str, instance_file: str | None = None) -> dict:
    """The file's content for an AllocationResult; `instance_ref` is `dome`, `curved` or a part's name."""
    config = result.config
    out: dict[str, Any] = {"format": FORMAT, "instance": instance_ref}
    if instance_file is not None:
        out["instance_file"] = instance_file
    out["airs"] = [air_to_json(a) for a in result.airs]
    out["objectives"] = list(config.objectives)
    out["lower_bound"] = dict(result.lower_bound)
    out["solutions"] = [
        {"objectives": s.objectives, "sequences": s.sequences, "schedule": s.schedule} for s in result.solutions
    ]
    out["chosen"] = result.chosen
    # Deterministic metadata only (no timings): the same seed writes the same file.
    out["run"] = {
        "seed": config.seed,
        "population": config.population,
        "generations": config.generations,
        "crossover_rate": config.crossover_rate,
        "swap_rate": config.swap_rate,
        "count_rate": config.count_rate,
        "precision": config.precision,
        "choose": config.choose,
        "version": __version__,
    }
    if "reach" in result.extra:  # fixed bases: the tool-paths held out of each AIR's reach
        out["run"]["reach"] = result.extra["reach"]
    return out


def save_allocation(result, path: str | os.PathLike, instance_ref: str, instance_file: str | None = None) -> None:
    write_json_atomic(path, allocation_to_json(result, instance_ref, instance_file))


def check_sequences(sequences: Any, instance: Instance, n_airs: int, file: str, where: str) -> list[list[str]]:
    """Per AIR, known ids, every tool-path exactly once, and each AIR's sequence layer by layer."""
    if not isinstance(sequences, list) or len(sequences) != n_airs:
        raise InputError(file, where, f"expected one list of tool-path ids per AIR ({n_airs})", sequences)
    seen: dict[str, str] = {}
    for i, seq in enumerate(sequences):
        if not isinstance(seq, list):
            raise InputError(file, key_path(where, i), "expected a list of tool-path ids", seq)
        last_layer = -1
        for r, pid in enumerate(seq):
            at = f"{key_path(where, i)}[{r}]"
            if not isinstance(pid, str) or pid not in instance.index:
                raise InputError(file, at, "unknown tool-path id", pid)
            if pid in seen:
                raise InputError(file, at, f"tool-path given twice (also at {seen[pid]})", pid)
            seen[pid] = at
            layer = int(instance.layer[instance.index[pid]])
            if layer < last_layer:
                raise InputError(file, at, f"breaks layer order: layer {layer} after layer {last_layer}", pid)
            last_layer = layer
    missing = [pid for pid in instance.ids if pid not in seen]
    if missing:
        raise InputError(file, where, f"{len(missing)} tool-paths allocated to no AIR, first", missing[0])
    return sequences


def parse_allocation(data: Any, file: str, instance: Instance) -> dict:
    """Check an allocation file against its instance; returns the parsed content (airs as AIRSpec)."""
    check_keys(
        data,
        file,
        "",
        ("format", "instance", "airs", "objectives", "solutions", "chosen"),
        ("instance_file", "lower_bound", "run"),
    )
    check_format(data, file, FORMAT)
    for key in ("instance", "instance_file"):
        if key in data:
            text(data[key], file, key)
    airs = parse_airs(data["airs"], file)
    objectives = data["objectives"]
    if (
        not isinstance(objectives, list)
        or not objectives
        or not all(isinstance(o, str) and o in OBJECTIVES for o in objectives)
        or len(set(objectives)) != len(objectives)
    ):
        raise InputError(file, "objectives", f"expected distinct names from {', '.join(OBJECTIVES)}", objectives)
    if "lower_bound" in data:
        check_keys(data["lower_bound"], file, "lower_bound", LOWER_BOUND_KEYS)
        for key, value in data["lower_bound"].items():
            number(value, file, f"lower_bound.{key}")
    if "run" in data and not isinstance(data["run"], dict):
        raise InputError(file, "run", "expected an object (the run's settings)", data["run"])
    if not isinstance(data["solutions"], list) or not data["solutions"]:
        raise InputError(file, "solutions", "expected a non-empty list", data["solutions"])
    for s, sol in enumerate(data["solutions"]):
        at = key_path("solutions", s)
        check_keys(sol, file, at, ("objectives", "sequences"), ("schedule",))
        check_keys(sol["objectives"], file, f"{at}.objectives", objectives)
        for name in objectives:
            number(sol["objectives"][name], file, f"{at}.objectives.{name}")
        check_sequences(sol["sequences"], instance, len(airs), file, f"{at}.sequences")
        if "schedule" in sol:
            _check_schedule(sol["schedule"], sol["sequences"], instance, file, f"{at}.schedule")
    chosen = data["chosen"]
    if isinstance(chosen, bool) or not isinstance(chosen, int) or not 0 <= chosen < len(data["solutions"]):
        raise InputError(
            file, "chosen", f"expected an index into solutions (0 .. {len(data['solutions']) - 1})", chosen
        )
    return {**data, "airs": airs}


LOWER_BOUND_KEYS = ("makespan", "work", "chain")


def _check_schedule(rows: Any, sequences: list[list[str]], instance: Instance, file: str, where: str) -> None:
    """One row per tool-path (toolpath, air, start, finish, idle), each with the AIR whose sequence holds
    it and times that can be: 0 <= start <= finish, idle >= 0. (The numbers are Stage 1's; the reader
    does not recompute them: fpjax.allocation.sequences.objectives_of does.)"""
    if not isinstance(rows, list) or len(rows) != instance.n_paths:
        raise InputError(file, where, f"expected one row per tool-path ({instance.n_paths})", rows)
    air_of = {pid: i for i, seq in enumerate(sequences) for pid in seq}
    seen = set()
    for r, row in enumerate(rows):
        at = key_path(where, r)
        check_keys(row, file, at, ("toolpath", "air", "start", "finish", "idle"))
        pid = row["toolpath"]
        if not isinstance(pid, str) or pid not in air_of:
            raise InputError(file, f"{at}.toolpath", "unknown tool-path id", pid)
        if pid in seen:
            raise InputError(file, f"{at}.toolpath", "tool-path given twice", pid)
        seen.add(pid)
        if integer(row["air"], file, f"{at}.air", 0, len(sequences) - 1) != air_of[pid]:
            raise InputError(file, f"{at}.air", f"the sequences give {pid} to AIR {air_of[pid]}", row["air"])
        start = number(row["start"], file, f"{at}.start", minimum=0.0)
        number(row["finish"], file, f"{at}.finish", minimum=start)
        number(row["idle"], file, f"{at}.idle", minimum=0.0)


def load_allocation(path: str | os.PathLike, instance: Instance) -> dict:
    return parse_allocation(read_json(path), str(path), instance)


def read_airs_file(path: str | os.PathLike, face=None) -> tuple[AIRSpec, ...]:
    """The AIRs of an airs file; fixed bases without a yaw face `face` (x, y)."""
    return parse_airs(read_json(path), str(Path(path)), face=face)
