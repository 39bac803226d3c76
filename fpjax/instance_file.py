"""`fpjax-instance/1` files (FORMATS.md): read with a clear error for every bad value, write atomically."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from fpjax.errors import InputError, key_path
from fpjax.files import check_keys, read_json, write_json_atomic
from fpjax.instance import Instance, ToolPath, build_instance

FORMAT = "fpjax-instance/1"
_TOP_KEYS = ("name", "tow_width", "time_step", "environment", "mesh")
_TOOLPATH_KEYS = ("normals", "prerequisites", "tow_width")


def check_format(data: dict, file: str, expected: str) -> None:
    """The `format` key must name `expected` exactly: another version or another format is refused."""
    value = data.get("format")
    kind, _, version = str(value).partition("/")
    want_kind = expected.partition("/")[0]
    if not isinstance(value, str) or kind != want_kind:
        raise InputError(file, "format", f"unknown format (expected '{expected}')", value)
    if value != expected:
        raise InputError(
            file, "format", f"unknown version '{version}' of {kind} (this fpjax reads '{expected}')", value
        )


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number(value: Any, file: str, where: str) -> float:
    if not _is_number(value):
        raise InputError(file, where, "expected a number", value)
    return float(value)


def _points(value: Any, file: str, where: str, what: str) -> np.ndarray:
    """A list of 3-vectors of numbers -> [K, 3] float64 (finiteness is checked by the Instance)."""
    if not isinstance(value, list):
        raise InputError(file, where, f"expected a list of {what}", value)
    for i, point in enumerate(value):
        if not (isinstance(point, list) and len(point) == 3 and all(_is_number(c) for c in point)):
            raise InputError(file, f"{where}[{i}]", "expected [x, y, z] numbers", point)
    return np.array(value, dtype=np.float64).reshape(-1, 3)


def _toolpath(data: Any, file: str, where: str) -> ToolPath:
    check_keys(data, file, where, ("id", "waypoints"), _TOOLPATH_KEYS)
    prerequisites = None
    if "prerequisites" in data:
        prerequisites = data["prerequisites"]
        if not isinstance(prerequisites, list):
            raise InputError(file, f"{where}.prerequisites", "expected a list of tool-path ids", prerequisites)
        for i, pid in enumerate(prerequisites):
            if not isinstance(pid, str):
                raise InputError(file, f"{where}.prerequisites[{i}]", "expected a tool-path id (string)", pid)
        prerequisites = tuple(prerequisites)
    return ToolPath(
        id=data["id"],
        waypoints=_points(data["waypoints"], file, f"{where}.waypoints", "waypoints"),
        normals=_points(data["normals"], file, f"{where}.normals", "normals") if "normals" in data else None,
        tow_width=_number(data["tow_width"], file, f"{where}.tow_width") if "tow_width" in data else None,
        prerequisites=prerequisites,
    )


def parse_instance(data: Any, file: str, mesh=None) -> Instance:
    """An Instance from parsed JSON; `mesh` (a trimesh.Trimesh) supplies normals the file leaves out."""
    check_keys(data, file, "", ("format", "layers"), _TOP_KEYS)
    check_format(data, file, FORMAT)
    if not isinstance(data["layers"], list):
        raise InputError(file, "layers", "expected a list of layers", data["layers"])
    layers = []
    for z, layer in enumerate(data["layers"]):
        where = key_path("layers", z)
        check_keys(layer, file, where, ("toolpaths",))
        if not isinstance(layer["toolpaths"], list):
            raise InputError(file, f"{where}.toolpaths", "expected a list of tool-paths", layer["toolpaths"])
        layers.append(
            [_toolpath(tp, file, key_path("layers", z, "toolpaths", i)) for i, tp in enumerate(layer["toolpaths"])]
        )
    if mesh is not None:
        layers = _fill_normals(layers, mesh)
    environment = None
    if "environment" in data:
        check_keys(data["environment"], file, "environment", ("points",))
        environment = _points(data["environment"]["points"], file, "environment.points", "points")
    name = data.get("name", Path(file).stem)
    if not isinstance(name, str):
        raise InputError(file, "name", "expected a string", name)
    return build_instance(
        name,
        layers,
        tow_width=_number(data.get("tow_width", 0.0762), file, "tow_width"),
        environment=environment,
        time_step=_number(data["time_step"], file, "time_step") if "time_step" in data else None,
        source=file,
    )


def _fill_normals(layers: list[list[ToolPath]], mesh) -> list[list[ToolPath]]:
    from fpjax.toolpaths import laying_surface, mesh_normals  # trimesh only when a mesh is used

    surface = laying_surface(mesh)
    out = []
    for layer in layers:
        out.append(
            [
                tp
                if tp.normals is not None or not np.isfinite(tp.waypoints).all()
                else ToolPath(tp.id, tp.waypoints, mesh_normals(surface, tp.waypoints), tp.tow_width, tp.prerequisites)
                for tp in layer
            ]
        )
    return out


def mesh_path(data: Any, file: str) -> Path | None:
    """The mesh file an instance file names (its `mesh` key, relative to the file's folder), or None."""
    if not isinstance(data, dict) or "mesh" not in data:
        return None
    name = data["mesh"]
    if not isinstance(name, str) or not name.strip():
        raise InputError(file, "mesh", "expected the path of a mesh file (relative to this file)", name)
    path = Path(name)
    return path if path.is_absolute() else Path(file).parent / path


def read_mesh(data: Any, file: str):
    """The trimesh.Trimesh an instance file names, or None; a missing or unreadable one is an InputError
    naming the instance file and its `mesh` key."""
    path = mesh_path(data, file)
    if path is None:
        return None
    from fpjax.toolpaths import load_mesh  # trimesh only when a mesh is used

    if not path.is_file():
        raise InputError(file, "mesh", f"no such file ({path})", data["mesh"])
    try:
        return load_mesh(str(path))
    except InputError as err:
        raise InputError(file, "mesh", f"{path}: {err.problem}", data["mesh"]) from None


def load_instance_and_mesh(path: str | os.PathLike):
    """(Instance, its mesh or None) from an `fpjax-instance/1` file; normals the file leaves out come
    from the mesh."""
    data = read_json(path)
    mesh = read_mesh(data, str(path))
    return parse_instance(data, str(path), mesh=mesh), mesh


def load_instance(path: str | os.PathLike, mesh=None) -> Instance:
    """Read an `fpjax-instance/1` file. Every bad value raises one InputError line naming file and key.
    Normals the file leaves out come from `mesh`, else from the mesh the file names."""
    data = read_json(path)
    if mesh is None:
        mesh = read_mesh(data, str(path))
    return parse_instance(data, str(path), mesh=mesh)


def instance_to_json(instance: Instance, write_prerequisites: bool | None = None, mesh: str | None = None) -> dict:
    """The file's content. Prerequisites are written when they came from the input (or when asked):
    computed ones are left out so that an edited part gets them recomputed. `mesh`: the part's mesh file,
    as the file records it (relative to the file's folder)."""
    if write_prerequisites is None:
        write_prerequisites = instance.prerequisites_given
    layers = []
    for layer in instance.layers():
        rows = []
        for tp in layer:
            row: dict[str, Any] = {"id": tp.id, "waypoints": tp.waypoints.tolist()}
            if tp.normals is not None:
                row["normals"] = tp.normals.tolist()
            if tp.tow_width is not None:
                row["tow_width"] = tp.tow_width
            if write_prerequisites:
                k = instance.index[tp.id]
                row["prerequisites"] = [instance.ids[j] for j in np.flatnonzero(instance.prerequisites[k])]
            rows.append(row)
        layers.append({"toolpaths": rows})
    out: dict[str, Any] = {"format": FORMAT, "name": instance.name, "tow_width": instance.tow_width}
    if mesh is not None:
        out["mesh"] = mesh
    if instance.time_step is not None:
        out["time_step"] = instance.time_step
    out["layers"] = layers
    if len(instance.environment):
        out["environment"] = {"points": instance.environment.tolist()}
    return out


def save_instance(
    instance: Instance, path: str | os.PathLike, write_prerequisites: bool | None = None, mesh=None
) -> None:
    """Write an `fpjax-instance/1` file atomically (a crash leaves the old file or the new one). `mesh`:
    the path of the part's mesh file (as given, or relative to the working folder): the file names it
    relative to its own folder."""
    ref = None if mesh is None else os.path.relpath(Path(mesh).resolve(), Path(path).resolve().parent)
    write_json_atomic(path, instance_to_json(instance, write_prerequisites, ref))
