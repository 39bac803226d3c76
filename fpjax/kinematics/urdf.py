"""URDF (the ROS robot description) to a serial Chain, with the standard library's XML parser.

Reads links, revolute / continuous / prismatic / fixed joints (origin xyz and rpy, axis, limits) and
the box, cylinder and sphere shapes of each link's <visual> and <collision> (for drawing and for the
roller's and base's sizes; meshes are kept as names only). The chain is the path from `root` to `tip`;
other branches are ignored, and so are materials, inertials and transmissions.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from fpjax.errors import InputError
from fpjax.files import read_text
from fpjax.kinematics.chain import Chain, make_chain
from fpjax.kinematics.transforms import rpy_matrix, transform


@dataclass(frozen=True)
class Shape:
    """A link's primitive: `kind` box (size [3]), cylinder (radius, length along its z), sphere
    (radius) or mesh (filename); `origin` [4, 4] in the link frame."""

    kind: str
    origin: np.ndarray
    size: tuple[float, ...] = ()
    radius: float = 0.0
    length: float = 0.0
    filename: str = ""


@dataclass(frozen=True)
class UrdfModel:
    name: str
    chain: Chain
    visuals: dict[str, list[Shape]] = field(default_factory=dict)
    collisions: dict[str, list[Shape]] = field(default_factory=dict)
    velocity: tuple[float | None, ...] = ()  # per movable joint, its <limit velocity> (rad/s or m/s), None if absent


def _velocity(file: str, key: str, limit) -> float | None:
    """A joint's <limit velocity> (None when there is no limit element, no velocity, or 0: unknown)."""
    value = None if limit is None else limit.get("velocity")
    speed = _floats(file, f"{key}.limit.velocity", value, 1, (0.0,))[0]
    if speed < 0:
        raise InputError(file, f"{key}.limit.velocity", "expected a number >= 0", value)
    return speed if speed > 0 else None


def _floats(file: str, key: str, text: str | None, count: int, default: tuple[float, ...]) -> tuple[float, ...]:
    if text is None:
        return default
    try:
        values = tuple(float(v) for v in text.split())
    except ValueError:
        raise InputError(file, key, "expected numbers", text) from None
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise InputError(file, key, f"expected {count} finite numbers", text)
    return values


def _origin(file: str, key: str, element: ET.Element | None) -> np.ndarray:
    if element is None:
        return np.eye(4)
    xyz = _floats(file, f"{key}.origin.xyz", element.get("xyz"), 3, (0.0, 0.0, 0.0))
    rpy = _floats(file, f"{key}.origin.rpy", element.get("rpy"), 3, (0.0, 0.0, 0.0))
    return transform(rpy_matrix(*rpy), xyz)


def _number(file: str, where: str, element: ET.Element, name: str) -> float:
    value = _floats(file, f"{where}.{element.tag}.{name}", element.get(name), 1, (math.nan,))[0]
    if not value > 0:
        raise InputError(file, f"{where}.{element.tag}.{name}", "expected a positive number", element.get(name))
    return value


def _shapes(file: str, key: str, link: ET.Element, tag: str) -> list[Shape]:
    out = []
    for i, element in enumerate(link.findall(tag)):
        where = f"{key}.{tag}[{i}]"
        origin = _origin(file, where, element.find("origin"))
        geometry = element.find("geometry")
        if geometry is None or len(geometry) == 0:
            raise InputError(file, where, "missing <geometry>")
        g = geometry[0]
        if g.tag == "box":
            size = _floats(file, f"{where}.box.size", g.get("size"), 3, (math.nan,) * 3)
            if not all(v > 0 for v in size):
                raise InputError(file, f"{where}.box.size", "expected 3 positive numbers", g.get("size"))
            out.append(Shape("box", origin, size=size))
        elif g.tag == "cylinder":
            out.append(
                Shape(
                    "cylinder",
                    origin,
                    radius=_number(file, where, g, "radius"),
                    length=_number(file, where, g, "length"),
                )
            )
        elif g.tag == "sphere":
            out.append(Shape("sphere", origin, radius=_number(file, where, g, "radius")))
        elif g.tag == "mesh":
            if not g.get("filename"):
                raise InputError(file, f"{where}.mesh", "missing attribute 'filename'")
            out.append(Shape("mesh", origin, filename=g.get("filename")))
        else:
            raise InputError(file, where, "unknown geometry (known: box, cylinder, sphere, mesh)", g.tag)
    return out


def parse_urdf(text: str, file: str = "<urdf>", root: str = "base_top", tip: str = "roller") -> UrdfModel:
    """The chain from link `root` to link `tip` of a URDF document; errors name the file and element."""
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as err:
        raise InputError(file, None, f"invalid XML: {err}") from None
    if robot.tag != "robot":
        raise InputError(file, None, "expected a <robot> element at the top", robot.tag)
    links = {}
    for link in robot.findall("link"):
        name = link.get("name")
        if not name:
            raise InputError(file, "link", "missing attribute 'name'")
        if name in links:
            raise InputError(file, f"link '{name}'", "defined twice")
        links[name] = link
    for name in (root, tip):
        if name not in links:
            raise InputError(file, f"link '{name}'", f"not found (links: {', '.join(links) or 'none'})")

    by_child, joint_names = {}, set()
    for joint in robot.findall("joint"):
        name = joint.get("name")
        if not name:
            raise InputError(file, "joint", "missing attribute 'name'")
        key = f"joint '{name}'"
        if name in joint_names:
            raise InputError(file, key, "defined twice")
        joint_names.add(name)
        parent, child = joint.find("parent"), joint.find("child")
        if parent is None or child is None or not parent.get("link") or not child.get("link"):
            raise InputError(file, key, "needs <parent link=...> and <child link=...>")
        for end in (parent.get("link"), child.get("link")):
            if end not in links:
                raise InputError(file, key, "names an unknown link", end)
        if child.get("link") in by_child:
            raise InputError(file, key, "its child link already has a parent joint", child.get("link"))
        by_child[child.get("link")] = joint

    path = []  # joints from tip back to root
    link = tip
    while link != root:
        if link not in by_child:
            raise InputError(file, f"link '{tip}'", f"is not below link '{root}'")
        joint = by_child[link]
        path.append(joint)
        link = joint.find("parent").get("link")
        if len(path) > len(by_child):
            raise InputError(file, f"link '{tip}'", "the joints form a loop")
    path.reverse()

    link_names, joint_names, types, origins, axes, lower, upper = [root], [], [], [], [], [], []
    velocity: list[float | None] = []
    for joint in path:
        name = joint.get("name")
        key = f"joint '{name}'"
        kind = joint.get("type")
        if kind not in ("revolute", "continuous", "prismatic", "fixed"):
            raise InputError(file, f"{key}.type", "unsupported (known: revolute, continuous, prismatic, fixed)", kind)
        axis_element = joint.find("axis")
        axis_text = None if axis_element is None else axis_element.get("xyz")
        axis = _floats(file, f"{key}.axis.xyz", axis_text, 3, (1.0, 0.0, 0.0))  # URDF's default axis is x
        if kind != "fixed" and not np.linalg.norm(axis) > 0:
            raise InputError(file, f"{key}.axis.xyz", "zero axis", list(axis))
        lo, hi = 0.0, 0.0
        if kind == "continuous":
            lo, hi = -math.inf, math.inf
            velocity.append(_velocity(file, key, joint.find("limit")))
        elif kind in ("revolute", "prismatic"):
            limit = joint.find("limit")
            if limit is None:
                raise InputError(file, key, f"a {kind} joint needs <limit lower=... upper=...>")
            lo = _floats(file, f"{key}.limit.lower", limit.get("lower"), 1, (0.0,))[0]
            hi = _floats(file, f"{key}.limit.upper", limit.get("upper"), 1, (0.0,))[0]
            effort = limit.get("effort")  # not used, but a present one must be a number >= 0
            if _floats(file, f"{key}.limit.effort", effort, 1, (0.0,))[0] < 0:
                raise InputError(file, f"{key}.limit.effort", "expected a number >= 0", effort)
            velocity.append(_velocity(file, key, limit))
            if lo > hi:
                raise InputError(file, f"{key}.limit", "lower above upper", [lo, hi])
        link_names.append(joint.find("child").get("link"))
        joint_names.append(name)
        types.append("fixed" if kind == "fixed" else "revolute" if kind == "continuous" else kind)
        origins.append(_origin(file, key, joint.find("origin")))
        axes.append(axis)
        lower.append(lo)
        upper.append(hi)
    chain = make_chain(link_names, joint_names, types, np.array(origins).reshape(-1, 4, 4), axes, lower, upper)
    visuals = {n: _shapes(file, f"link '{n}'", links[n], "visual") for n in link_names}
    collisions = {n: _shapes(file, f"link '{n}'", links[n], "collision") for n in link_names}
    return UrdfModel(robot.get("name", ""), chain, visuals, collisions, tuple(velocity))


def load_urdf(path, root: str = "base_top", tip: str = "roller") -> UrdfModel:
    return parse_urdf(read_text(path), str(path), root, tip)
