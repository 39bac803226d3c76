"""Sphere models as JSON or YAML, in the style cuRobo users know:

    collision_spheres:
      link_2:
        - center: [0.0, 0.0, 0.14]
          radius: 0.1
    self_collision_ignore:          # optional: link -> links not checked against it
      link_1: [link_3]

The file's suffix picks the syntax (.json, or .yml / .yaml). Errors name the file, key and value.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from fpjax.errors import InputError, key_path
from fpjax.files import check_keys, read_data, write_bytes_atomic
from fpjax.kinematics.spheres import SphereModel

KEYS = ("collision_spheres",)
OPTIONAL = ("self_collision_ignore", "robot", "comment")


def _is_yaml(path: str | Path) -> bool:
    return Path(path).suffix.lower() in (".yml", ".yaml")


def parse_spheres(obj, file: str = "<spheres>") -> SphereModel:
    check_keys(obj, file, "", KEYS, OPTIONAL)
    for key in ("robot", "comment"):
        if key in obj and not isinstance(obj[key], str):
            raise InputError(file, key, "expected a string", obj[key])
    table = obj["collision_spheres"]
    if not isinstance(table, dict) or not table:
        raise InputError(file, "collision_spheres", "expected a non-empty mapping of link names to sphere lists", table)
    spheres = {}
    for link, items in table.items():
        if not isinstance(items, list):
            raise InputError(file, key_path("collision_spheres", str(link)), "expected a list of spheres", items)
        out = []
        for i, item in enumerate(items):
            where = key_path("collision_spheres", str(link), i)
            check_keys(item, file, where, ("center", "radius"))
            center, radius = item["center"], item["radius"]
            if not (
                isinstance(center, list)
                and len(center) == 3
                and all(isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in center)
            ):
                raise InputError(file, f"{where}.center", "expected 3 finite numbers", center)
            if isinstance(radius, bool) or not isinstance(radius, (int, float)) or not radius > 0 or radius == math.inf:
                raise InputError(file, f"{where}.radius", "expected a positive finite number", radius)
            out.append((tuple(float(c) for c in center), float(radius)))
        spheres[str(link)] = out
    ignore = set()
    table = obj.get("self_collision_ignore", {})
    if not isinstance(table, dict):
        raise InputError(file, "self_collision_ignore", "expected a mapping of link names to link lists", table)
    for link, others in table.items():
        if not isinstance(others, list) or not all(isinstance(o, str) for o in others):
            raise InputError(
                file, key_path("self_collision_ignore", str(link)), "expected a list of link names", others
            )
        ignore.update(frozenset((str(link), o)) for o in others)
    return SphereModel(spheres, frozenset(ignore))


def spheres_to_dict(model: SphereModel, robot: str | None = None, comment: str | None = None) -> dict:
    ignore: dict[str, list[str]] = {}
    for pair in sorted(tuple(sorted(p)) for p in model.ignore):
        a, b = pair if len(pair) == 2 else (pair[0], pair[0])
        ignore.setdefault(a, []).append(b)
    out = {} if robot is None else {"robot": robot}
    if comment:
        out["comment"] = comment
    out["collision_spheres"] = {
        link: [{"center": list(center), "radius": radius} for center, radius in items]
        for link, items in model.spheres.items()
    }
    if ignore:
        out["self_collision_ignore"] = ignore
    return out


def load_spheres(path) -> SphereModel:
    return parse_spheres(read_data(path), str(path))


def save_spheres(model: SphereModel, path, robot: str | None = None, comment: str | None = None) -> None:
    obj = spheres_to_dict(model, robot, comment)
    if _is_yaml(path):
        import yaml

        text = yaml.safe_dump(obj, sort_keys=False, default_flow_style=None)
    else:
        text = json.dumps(obj, indent=2) + "\n"
    write_bytes_atomic(path, text.encode("utf-8"))
