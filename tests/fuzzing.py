"""A mutation fuzzer for fpjax's file readers and its command line: every mutation makes the input
invalid by construction (by FORMATS.md, the URDF format and the readers' documented rules), so a reader
must refuse each one with the one-line `file: key path: problem: value` error; accepting one, crashing
with another exception, or a message that is not one line naming the file are the failures counted.

JSON mutations: the text truncated; a byte that is not UTF-8; an unknown key; a required key removed; a
value of another JSON type; a number made NaN or infinite; a vector (a list of numbers, always of a fixed
length here) one element shorter or longer; an id that names nothing; an id given twice where each must
be unique; a value outside its domain (per format). What a format leaves free (a run's metadata, the
validator's report, a free-text name) is never mutated. URDF mutations: truncated XML; an element the
chain needs removed; a required attribute removed; a number that is not one (garbage, the wrong count,
NaN, infinite); an unknown joint type; a link or a joint given twice; a link renamed from under its
joints; a non-positive size; a joint's lower limit above its upper one. Argument mutations: a bad value
for each kind of option, an unknown option, a missing required argument, files that do not exist or
are themselves invalid.

Used by tests/test_fuzz.py (a few hundred a reader) and benchmarks/fuzz_readers.py (thousands)."""

from __future__ import annotations

import copy
import functools
import json
import math
import re
import traceback
import xml.etree.ElementTree as ET
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fpjax.errors import InputError

# --- Rules per JSON format -------------------------------------------------------------------------
# Paths are normalised: list indices as [], object keys after dots; in patterns `[]` is any index and `*`
# any one key.


@functools.cache  # a mutation matches every node of its document against the same rules
def _regex(patterns: tuple[str, ...], below: bool = False) -> re.Pattern:
    """A regex matching paths that `patterns` name (and, `below`, everything under them)."""
    parts = [re.escape(p).replace(r"\*", r"[^.\[]+") for p in patterns]
    tail = r"($|[.\[].*)" if below else "$"
    return re.compile("^(" + "|".join(parts) + ")" + tail)


@dataclass(frozen=True)
class Rules:
    """What makes a mutation of one format invalid: `free` subtrees are never touched (anything goes
    there); `optional` keys may be removed (patterns of the key's path); `maps` are objects keyed by
    names whose entries may be removed; `nullable` leaves may be null; `ids` are strings naming a thing
    that must exist; `unique` lists hold each id once; `domain` gives values outside each path's domain."""

    free: tuple[str, ...] = ()
    optional: tuple[str, ...] = ()
    maps: tuple[str, ...] = ()
    nullable: tuple[str, ...] = ()
    ids: tuple[str, ...] = ()
    unique: tuple[str, ...] = ()
    domain: tuple[tuple[str, tuple], ...] = ()

    def matches(self, name: str, path: str) -> bool:
        patterns = getattr(self, name)
        return bool(patterns) and bool(_regex(patterns, below=name == "free").match(path))


AIR_OPTIONAL = ("name", "speed", "transition_time", "idle_weight", "base.yaw")
AIR_DOMAIN = (("speed", (0, -0.1)), ("transition_time", (-1.0,)), ("idle_weight", (-0.5,)))


def _airs(prefix: str) -> tuple[tuple[str, ...], tuple]:
    optional = tuple(f"{prefix}[].{k}" for k in AIR_OPTIONAL)
    domain = tuple((f"{prefix}[].{k}", v) for k, v in AIR_DOMAIN)
    return optional, domain


_opt, _dom = _airs("airs")
ALLOCATION = Rules(
    free=("run",),
    optional=("instance_file", "lower_bound", "run", "solutions[].schedule", *_opt),
    maps=(),
    ids=("solutions[].sequences[][]", "solutions[].schedule[].toolpath"),
    unique=("solutions[].sequences[]",),
    domain=(
        *_dom,
        ("chosen", (-1, 99)),
        ("solutions[].schedule[].air", (-1, 7)),
        ("solutions[].schedule[].start", (-5.0,)),
        ("solutions[].schedule[].idle", (-1.0,)),
    ),
)
PLAN = Rules(
    free=("report", "allocation", "robots[].name"),
    optional=("instance_file", "report", "robots[].self_collision_ignore", "motion", "waits", *_opt),
    maps=("robots[].self_collision_ignore", "waits"),
    nullable=("steps[].poses[].waypoint", "motion.limits.carry"),
    ids=(
        "sequences[][]",
        "robots[].joint_names[]",
        "robots[].self_collision_ignore.*[]",
        "steps[].poses[].waypoint",
        "motion.layings[][].path",
    ),
    unique=("sequences[]", "robots[].joint_names"),
    domain=(
        *_dom,
        ("robots[].air", (-1, 5)),
        ("robots[].roller.radius", (0.07, 0.0, -0.05)),
        ("robots[].roller.deformation", ([0.02, 0.0], [-0.01, 0.02], [0.0, 0.06])),
        ("robots[].spheres.*[].radius", (0.0, -0.1)),
        ("waits.*", (0.0, -1.0)),
        ("motion.limits.joint_velocity", (0.0, -1.0)),
        ("motion.limits.knot_spacing", (0.0,)),
        ("motion.limits.lift", (-0.1,)),
        ("motion.moves[][].kind", ("fly", "laying")),
        ("motion.moves[][].t0", (-1.0,)),
        ("motion.layings[][].times", ([1.0, 0.5],)),
    ),
)
_opt, _dom = _airs("")
AIRS = Rules(
    optional=tuple(p.lstrip(".") for p in _opt),
    domain=tuple((p.lstrip("."), v) for p, v in _dom),
)
SPHERES = Rules(
    optional=("self_collision_ignore", "robot", "comment"),
    maps=("collision_spheres", "self_collision_ignore"),
    ids=("self_collision_ignore.*[]",),
    domain=(("collision_spheres.*[].radius", (0.0, -0.1)),),
)
INSTANCE = Rules(
    optional=("name", "tow_width", "time_step", "environment", "layers[].toolpaths[].prerequisites"),
    ids=("layers[].toolpaths[].prerequisites[]",),
    domain=(
        ("tow_width", (0.0, -0.07)),
        ("layers[].toolpaths[].normals[]", ([0.0, 0.0, 0.0], [0.0, 0.0, 2.0])),
    ),
)


# --- JSON mutations ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Mutation:
    kind: str
    where: str  # the mutated path (or byte offset)
    data: bytes  # the mutated file


def _walk(node, path=(), norm=""):
    """(path as keys, normalised path, value) of every node below the root."""
    if isinstance(node, dict):
        for k, v in node.items():
            sub = f"{norm}.{k}" if norm else str(k)
            yield (*path, k), sub, v
            yield from _walk(v, (*path, k), sub)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*path, i), f"{norm}[]", v
            yield from _walk(v, (*path, i), f"{norm}[]")


def _get(doc, path):
    for p in path:
        doc = doc[p]
    return doc


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _other_types(value, nullable: bool) -> list:
    """Values of every JSON type but `value`'s (null only where null is not allowed)."""
    out = []
    if not _is_number(value):
        out.append(1.5)
    if not isinstance(value, str):
        out.append("text")
    if not isinstance(value, bool):
        out.append(True)
    if value is not None and not nullable:
        out.append(None)
    if not isinstance(value, list):
        out.append([1, 2])
    if not isinstance(value, dict):
        out.append({"a": 1})
    return out


def _dump(doc) -> bytes:
    return json.dumps(doc, allow_nan=True).encode("utf-8")


def json_mutation(doc, rules: Rules, rng: np.random.Generator, text: bytes | None = None) -> Mutation:
    """One mutation of a JSON document `doc` (its file's bytes `text`, else its dump)."""
    text = _dump(doc) if text is None else text
    doc = json.loads(text)  # a tree: no object shared by two places (a mutation changes one place)
    nodes = [(p, n, v) for p, n, v in _walk(doc) if not rules.matches("free", n)]
    kinds = ["truncate", "utf-8", "unknown key", "missing key", "type", "non-finite", "vector", "id", "unique"]
    kinds += ["domain"] * (2 if rules.domain else 0)
    for _ in range(100):
        kind = kinds[rng.integers(len(kinds))]
        got = _try(kind, doc, nodes, rules, rng, text)
        if got is not None:
            return got
    raise AssertionError("no mutation applies")


def _pick(rng, items):
    return items[rng.integers(len(items))] if items else None


def _try(kind, doc, nodes, rules, rng, text):
    if kind == "truncate":
        body = text.rstrip()
        cut = int(rng.integers(1, len(body)))
        return Mutation(kind, f"byte {cut}", body[:cut])
    if kind == "utf-8":
        at = int(rng.integers(0, len(text)))
        return Mutation(kind, f"byte {at}", text[:at] + b"\xff\xfe" + text[at:])
    out = copy.deepcopy(doc)
    if kind == "unknown key":
        objects = [(p, n) for p, n, v in nodes if isinstance(v, dict)] + ([((), "")] if isinstance(doc, dict) else [])
        path, norm = _pick(rng, objects)
        _get(out, path)["unexpected_key"] = 1
        return Mutation(kind, norm or "top level", _dump(out))
    if kind == "missing key":
        keys = [
            (p, n)
            for p, n, _ in nodes
            if isinstance(p[-1], str)
            and not rules.matches("optional", n)
            and not rules.matches("maps", n.rpartition(".")[0])
        ]
        picked = _pick(rng, keys)
        if picked is None:
            return None
        path, norm = picked
        del _get(out, path[:-1])[path[-1]]
        return Mutation(kind, norm, _dump(out))
    if kind == "type":
        path, norm, value = _pick(rng, nodes)
        _get(out, path[:-1])[path[-1]] = _pick(rng, _other_types(value, rules.matches("nullable", norm)))
        return Mutation(kind, norm, _dump(out))
    if kind == "non-finite":
        numbers = [(p, n) for p, n, v in nodes if _is_number(v)]
        picked = _pick(rng, numbers)
        if picked is None:
            return None
        path, norm = picked
        _get(out, path[:-1])[path[-1]] = _pick(rng, [math.nan, math.inf, -math.inf])
        return Mutation(kind, norm, _dump(out))
    if kind == "vector":
        vectors = [(p, n, v) for p, n, v in nodes if isinstance(v, list) and v and all(_is_number(x) for x in v)]
        picked = _pick(rng, vectors)
        if picked is None:
            return None
        path, norm, value = picked
        _get(out, path[:-1])[path[-1]] = value[:-1] if rng.random() < 0.5 else [*value, 0.5]
        return Mutation(kind, norm, _dump(out))
    if kind == "id":
        ids = [(p, n, v) for p, n, v in nodes if isinstance(v, str) and rules.matches("ids", n)]
        picked = _pick(rng, ids)
        if picked is None:
            return None
        path, norm, value = picked
        _get(out, path[:-1])[path[-1]] = "no-such/0" if "/" in value else "no-such-id"
        return Mutation(kind, norm, _dump(out))
    if kind == "unique":
        lists = [(p, n, v) for p, n, v in nodes if isinstance(v, list) and v and rules.matches("unique", n)]
        picked = _pick(rng, lists)
        if picked is None:
            return None
        path, norm, value = picked
        i = int(rng.integers(len(value)))
        _get(out, path)[:] = value[: i + 1] + [value[i]] + value[i + 1 :]
        return Mutation(kind, norm, _dump(out))
    if kind == "domain":
        targets = [(p, n, bad) for p, n, _ in nodes for pattern, bad in rules.domain if _regex((pattern,)).match(n)]
        picked = _pick(rng, targets)
        if picked is None:
            return None
        path, norm, bad = picked
        _get(out, path[:-1])[path[-1]] = copy.deepcopy(_pick(rng, list(bad)))
        return Mutation(kind, norm, _dump(out))
    raise ValueError(kind)


# --- URDF mutations ----------------------------------------------------------------------------------

_NUMERIC = {
    "origin": ("xyz", "rpy"),
    "axis": ("xyz",),
    "limit": ("lower", "upper", "velocity", "effort"),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}
_REQUIRED = {
    "link": ("name",),
    "joint": ("name", "type"),
    "parent": ("link",),
    "child": ("link",),
    "box": ("size",),
    "cylinder": ("radius", "length"),
    "sphere": ("radius",),
}


def _counts(tag: str, attr: str) -> int:
    return 3 if attr in ("xyz", "rpy", "size") else 1


def urdf_mutation(text: str, rng: np.random.Generator) -> Mutation:
    """One mutation of a URDF whose every link and joint is on the chain fpjax reads (the built-in one)."""
    root = ET.fromstring(text)
    parents = {c: p for p in root.iter() for c in p}
    kinds = ["truncate", "element", "attribute", "number", "joint type", "twice", "rename", "size", "limits"]
    for _ in range(100):
        kind = kinds[rng.integers(len(kinds))]
        tree = copy.deepcopy(root)
        parents = {c: p for p in tree.iter() for c in p}
        elements = [e for e in tree.iter() if e is not tree and not _in_material(e, parents)]
        if kind == "truncate":
            body = text.rstrip()
            cut = int(rng.integers(1, len(body)))
            return Mutation(kind, f"byte {cut}", body[:cut].encode())
        if kind == "element":
            # What the chain needs: a joint, a link, a joint's parent or child, a movable joint's limit,
            # a geometry, the roller's and the base's collision.
            needed = [e for e in elements if e.tag in ("joint", "link", "parent", "child", "geometry")]
            needed += [e for e in elements if e.tag == "limit" and parents[e].get("type") in ("revolute", "prismatic")]
            needed += [e for e in elements if e.tag == "collision" and parents[e].get("name") in ("roller", "base_top")]
            e = _pick(rng, needed)
            parents[e].remove(e)
            return Mutation(kind, e.tag, _xml(tree))
        if kind == "attribute":
            options = [(e, a) for e in elements for a in _REQUIRED.get(e.tag, ()) if a in e.attrib]
            options += [(e, "filename") for e in elements if e.tag == "mesh"]
            e, a = _pick(rng, options)
            del e.attrib[a]
            return Mutation(kind, f"{e.tag}@{a}", _xml(tree))
        if kind == "number":
            options = [(e, a) for e in elements for a in _NUMERIC.get(e.tag, ()) if a in e.attrib]
            e, a = _pick(rng, options)
            n = _counts(e.tag, a)
            e.attrib[a] = _pick(rng, ["abc", " ".join(["1"] * (n + 1)), " ".join(["nan"] * n), " ".join(["inf"] * n)])
            return Mutation(kind, f"{e.tag}@{a}", _xml(tree))
        if kind == "joint type":
            e = _pick(rng, [e for e in elements if e.tag == "joint"])
            e.attrib["type"] = "spinning"
            return Mutation(kind, "joint@type", _xml(tree))
        if kind == "twice":
            e = _pick(rng, [e for e in elements if e.tag in ("link", "joint")])
            parents[e].append(copy.deepcopy(e))
            return Mutation(kind, e.tag, _xml(tree))
        if kind == "rename":
            e = _pick(rng, [e for e in elements if e.tag == "link"])
            e.attrib["name"] = e.attrib["name"] + "_renamed"
            return Mutation(kind, "link@name", _xml(tree))
        if kind == "size":
            options = [(e, a) for e in elements for a in ("radius", "length", "size") if a in e.attrib]
            e, a = _pick(rng, options)
            e.attrib[a] = _pick(rng, ["0", "-0.1"]) if a != "size" else "-0.4 0.4 0.3"
            return Mutation(kind, f"{e.tag}@{a}", _xml(tree))
        if kind == "limits":
            e = _pick(rng, [e for e in elements if e.tag == "limit" and "lower" in e.attrib])
            e.attrib["lower"], e.attrib["upper"] = "1.0", "-1.0"
            return Mutation(kind, "limit", _xml(tree))
    raise AssertionError("no mutation applies")


def _in_material(e, parents) -> bool:
    """Materials are not read (the viewer colours robots itself): nothing there is mutated."""
    while e in parents:
        if e.tag == "material":
            return True
        e = parents[e]
    return False


def _xml(tree) -> bytes:
    return ET.tostring(tree, encoding="unicode").encode("utf-8")


# --- Running readers ---------------------------------------------------------------------------------


@dataclass
class Tally:
    """What a reader did with its mutations: refused as it should, or one of the failures."""

    refused: int = 0
    accepted: list = field(default_factory=list)  # (mutation, nothing raised)
    crashed: list = field(default_factory=list)  # (mutation, traceback)
    bad_message: list = field(default_factory=list)  # (mutation, message)
    kinds: Counter = field(default_factory=Counter)
    places: Counter = field(default_factory=Counter)  # mutations by the top-level key they changed

    @property
    def failures(self) -> int:
        return len(self.accepted) + len(self.crashed) + len(self.bad_message)

    def summary(self, limit: int = 3) -> str:
        lines = [
            f"{self.refused} refused, {len(self.accepted)} accepted, {len(self.crashed)} crashed, "
            f"{len(self.bad_message)} bad messages"
        ]
        for name, rows in (("accepted", self.accepted), ("crashed", self.crashed), ("bad message", self.bad_message)):
            for m, detail in rows[:limit]:
                lines.append(f"  {name}: {m.kind} at {m.where}: {str(detail)[-400:]}")
        return "\n".join(lines)


def check(read: Callable[[Path], object], path: Path, mutation: Mutation, tally: Tally) -> None:
    """Write the mutation to `path`, read it, and count what happened."""
    path.write_bytes(mutation.data)
    tally.kinds[mutation.kind] += 1
    tally.places[re.split(r"[.\[]", mutation.where, maxsplit=1)[0]] += 1
    try:
        read(path)
    except InputError as err:
        message = str(err)
        if "\n" in message or not message.startswith(f"{path}"):
            tally.bad_message.append((mutation, message))
        else:
            tally.refused += 1
        return
    except Exception:  # noqa: BLE001  (anything but an InputError is a crash)
        tally.crashed.append((mutation, traceback.format_exc()))
        return
    tally.accepted.append((mutation, "accepted"))


def fuzz(read, path: Path, mutate: Callable[[np.random.Generator], Mutation], count: int, seed: int) -> Tally:
    rng = np.random.default_rng(seed)
    tally = Tally()
    for _ in range(count):
        check(read, path, mutate(rng), tally)
    return tally


# --- Command-line arguments ---------------------------------------------------------------------------

BAD_VALUES = {
    "positive": ("abc", "nan", "inf", "-1", "0", ""),
    "nonnegative": ("abc", "nan", "-inf", "-1"),
    "whole0": ("x", "2.5", "-1", ""),
    "whole1": ("0", "x", "-2", "1.5"),
    "population": ("3", "5", "2", "x"),
    "objectives": ("makespan,foo", ",", "makespan,makespan", "speed"),
    "choose": ("banana", "within:x", "within:-1", "within"),
    "bases": ("1,2", "a,b,c", "1,2,nan", ";"),
    "angles": ("a,b", ",", "nan", "1,,x"),
    "joints": ("a", "1,2", "1,2,3,4,5,6,7", "nan,0,0,0,0,0"),
    "port": ("-1", "x", "65536"),
    "formats": ("csv,foo", ",", "", "json"),
}


def argument_cases(folder: Path, docs: dict, tmp: Path, rng: np.random.Generator, count: int):
    """`count` (argv, guard) pairs, each an invalid command line built from a valid one; `guard` is the
    file the command would write (pre-filled by the caller, it must be left as it was). `folder` holds
    valid files (tests/test_fuzz.py `files`), `docs` their JSON documents for mutated copies."""
    out = tmp / "out.json"
    stl = tmp / "plate.stl"
    if not stl.exists():
        import trimesh

        trimesh.creation.box(extents=(0.6, 1.0, 0.1)).export(stl)
    bad_files = _bad_files(folder, docs, tmp, rng)
    commands = {
        "info": (["info", str(folder / "patch.json")], {"--speed": "positive", "--transition": "positive"}, None),
        "export": (["export", "dome", "-o", str(out), "--no-mesh"], {}, out),
        "toolpaths": (
            ["toolpaths", str(stl), "-o", str(out)],
            {"--angles": "angles", "--tow-width": "positive", "--spacing": "positive"},
            out,
        ),
        "allocate": (
            ["allocate", str(folder / "patch.json"), "-o", str(out)],
            {
                "--airs": "whole1",
                "--objectives": "objectives",
                "--speed": "positive",
                "--transition": "nonnegative",
                "--idle-weight": "nonnegative",
                "--fixed-bases": "bases",
                "--population": "population",
                "--generations": "whole0",
                "--seed": "whole0",
                "--choose": "choose",
            },
            out,
        ),
        "plan": (
            ["plan", str(folder / "allocation.json"), "-o", str(out)],
            {"--solution": "whole0", "--seed": "whole0", "--steps": "whole1"},
            out,
        ),
        "validate": (["validate", str(folder / "plan.json")], {}, None),
        "trajectory": (
            ["trajectory", str(folder / "plan.json"), "-o", str(tmp / "trajectory")],
            {"--rate": "positive", "--format": "formats"},
            None,
        ),
        "robot": (["robot", str(folder / "robot.urdf"), "-o", str(tmp / "robot.png")], {"--joints": "joints"}, None),
        "view": (["view", str(folder / "allocation.json"), "--no-view"], {"--port": "port"}, None),
        "experiment": (["experiment", "case_study_2", "--out", str(tmp / "study")], {}, None),
    }
    files_of = {  # (flag or None for the first positional, kind of file)
        "info": [(None, "instance")],
        "allocate": [(None, "instance"), ("--airs-file", "airs"), ("--robot", "urdf"), ("--spheres", "spheres")],
        "plan": [(None, "allocation"), ("--instance", "instance"), ("--robot", "urdf"), ("--spheres", "spheres")],
        "validate": [(None, "plan"), ("--instance", "instance")],
        "trajectory": [(None, "plan"), ("--instance", "instance")],
        "robot": [(None, "urdf"), ("--spheres", "spheres")],
        "view": [(None, "allocation")],
        "toolpaths": [(None, "mesh")],
    }
    cases = []
    names = list(commands)
    while len(cases) < count:
        name = names[rng.integers(len(names))]
        argv, options, output = commands[name]
        argv = list(argv)
        kind = ("value", "unknown", "missing", "file", "exclusive", "extra")[rng.integers(6)]
        if kind == "value" and options:
            flag = list(options)[rng.integers(len(options))]
            argv += [flag, _pick(rng, list(BAD_VALUES[options[flag]]))]
        elif kind == "unknown":
            argv.insert(int(rng.integers(1, len(argv) + 1)), "--frobnicate")
        elif kind == "missing" and name != "robot":  # robot's arguments all have defaults
            if name in ("export", "toolpaths", "allocate", "plan") and rng.random() < 0.5:
                i = argv.index("-o")
                del argv[i : i + 2]
            elif name in ("experiment",):
                argv[1] = "case_study_9"
            else:
                del argv[1]
        elif kind == "file" and name in files_of:
            flag, what = files_of[name][rng.integers(len(files_of[name]))]
            bad = _pick(rng, [str(tmp / "no-such-file.json"), *bad_files.get(what, [])])
            if flag is None:
                argv[1] = bad
            else:
                argv += [flag, bad]
        elif kind == "exclusive" and name in ("export", "experiment"):
            argv += ["--mesh", str(tmp / "m.stl")] if name == "export" else ["--quick", "--full"]
        elif kind == "extra":
            argv += ["--solution", "99"] if name == "plan" else ["surplus"]
            if name in ("view",):  # the viewer takes several files: a third is refused
                argv[1:1] = [str(folder / "allocation.json"), str(folder / "plan.json")]
        else:
            continue
        cases.append((argv, output or tmp / "guard.txt"))
    return cases


def _bad_files(folder: Path, docs: dict, tmp: Path, rng) -> dict[str, list[str]]:
    """A few invalid files of every kind, beside the valid ones (so that references between them hold)."""
    rules = {"allocation": ALLOCATION, "plan": PLAN, "instance": INSTANCE, "airs": AIRS, "spheres": SPHERES}
    out: dict[str, list[str]] = {}
    for name, r in rules.items():
        out[name] = []
        for j in range(3):
            path = folder / f"bad-{name}-{j}.json"
            path.write_bytes(json_mutation(docs[name], r, rng).data)
            out[name].append(str(path))
    text = (folder / "robot.urdf").read_text()
    out["urdf"] = []
    for j in range(3):
        path = folder / f"bad-{j}.urdf"
        path.write_bytes(urdf_mutation(text, rng).data)
        (folder / f"bad-{j}.spheres.yml").write_text((folder / "robot.spheres.yml").read_text())
        out["urdf"].append(str(path))
    garbage = tmp / "garbage.stl"
    garbage.write_text("solid nothing here\nendsolid\n")
    out["mesh"] = [str(garbage)]
    return out
