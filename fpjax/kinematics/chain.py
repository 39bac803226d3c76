"""A serial kinematic chain as arrays: joint types, origins, axes and limits, with a static topology.

Conventions are URDF's: joint j joins link j (its parent) to link j + 1 (its child); at joint value q
the child's frame is `T_parent @ origin[j] @ motion(q)`, with motion a rotation by q about `axis[j]`
(revolute) or a translation by q along it (prismatic); a fixed joint has no value. Links joined by
fixed joints form one rigid body.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import jax
import numpy as np

from fpjax.kinematics.transforms import rot_x, rot_z, trans

JOINT_TYPES = ("revolute", "prismatic", "fixed")


@dataclass(frozen=True)
class Chain:
    """Static: names and types (Python tuples); arrays: origins [J, 4, 4], axes [J, 3], limits [J]
    (fixed joints: 0). One compiled function serves every chain of the same topology."""

    # static
    link_names: tuple[str, ...]  # J + 1: link 0 is the root
    joint_names: tuple[str, ...]  # J
    joint_types: tuple[str, ...]  # J, each in JOINT_TYPES
    # arrays
    origins: np.ndarray  # [J, 4, 4] parent link -> joint frame at zero
    axes: np.ndarray  # [J, 3] unit, in the joint frame
    lower: np.ndarray  # [J] rad or m
    upper: np.ndarray  # [J]

    def __post_init__(self):
        n_joints = len(self.joint_names)
        if len(self.link_names) != n_joints + 1 or len(self.joint_types) != n_joints:
            raise ValueError("a chain of J joints has J + 1 links and J joint types")
        bad = [t for t in self.joint_types if t not in JOINT_TYPES]
        if bad:
            raise ValueError(f"unknown joint type {bad[0]!r} (known: {', '.join(JOINT_TYPES)})")

    @property
    def movable(self) -> tuple[int, ...]:
        """Indices of the revolute and prismatic joints: the order of a configuration vector."""
        return tuple(j for j, t in enumerate(self.joint_types) if t != "fixed")

    @property
    def dof(self) -> int:
        return len(self.movable)

    @property
    def dof_names(self) -> tuple[str, ...]:
        return tuple(self.joint_names[j] for j in self.movable)

    @property
    def dof_lower(self) -> np.ndarray:
        return np.asarray(self.lower)[list(self.movable)]

    @property
    def dof_upper(self) -> np.ndarray:
        return np.asarray(self.upper)[list(self.movable)]

    def link_index(self, name: str) -> int:
        try:
            return self.link_names.index(name)
        except ValueError:
            raise KeyError(f"no link named {name!r} (links: {', '.join(self.link_names)})") from None

    @property
    def bodies(self) -> tuple[int, ...]:
        """body[l]: the rigid body of link l, numbered 0.. along the chain (fixed joints merge links)."""
        body, out = 0, [0]
        for t in self.joint_types:
            body += t != "fixed"
            out.append(body)
        return tuple(out)

    @property
    def flange(self) -> int:
        """The link after the last movable joint (where a tool mounts)."""
        return self.movable[-1] + 1 if self.movable else 0


jax.tree_util.register_dataclass(
    Chain,
    data_fields=["origins", "axes", "lower", "upper"],
    meta_fields=["link_names", "joint_names", "joint_types"],
)


def make_chain(link_names, joint_names, joint_types, origins, axes, lower, upper) -> Chain:
    """A chain with read-only float64 arrays and unit axes (fixed joints keep a dummy z axis)."""
    axes = np.array(axes, dtype=np.float64).reshape(-1, 3)
    norms = np.linalg.norm(axes, axis=1)
    for j, (t, norm) in enumerate(zip(joint_types, norms)):
        if t != "fixed" and not norm > 0:
            raise ValueError(f"joint {joint_names[j]!r}: zero axis")
    axes = np.where(norms[:, None] > 0, axes / np.where(norms > 0, norms, 1.0)[:, None], [0.0, 0.0, 1.0])
    arrays = [np.array(a, dtype=np.float64) for a in (origins, axes, lower, upper)]
    for a in arrays:
        a.setflags(write=False)
    return Chain(tuple(link_names), tuple(joint_names), tuple(joint_types), *arrays)


def concatenate(first: Chain, second: Chain) -> Chain:
    """`second` mounted on the last link of `first` (second's root link is first's last link)."""
    if first.link_names[-1] != second.link_names[0]:
        raise ValueError(f"cannot join: {first.link_names[-1]!r} is not {second.link_names[0]!r}")
    return make_chain(
        first.link_names + second.link_names[1:],
        first.joint_names + second.joint_names,
        first.joint_types + second.joint_types,
        np.concatenate([first.origins, second.origins]),
        np.concatenate([first.axes, second.axes]),
        np.concatenate([first.lower, second.lower]),
        np.concatenate([first.upper, second.upper]),
    )


def with_mobile_base(arm: Chain, base_z: float, x_range=(-10.0, 10.0), y_range=(-10.0, 10.0)) -> Chain:
    """The arm on an omnidirectional base: joints `base_x`, `base_y` (prismatic along world x, y) and
    `base_yaw` (revolute about world z) from a `world` link to the arm's root, which sits at height
    `base_z`. A configuration is then [x, y, yaw, arm joints...]."""
    base = make_chain(
        ("world", "base_x_link", "base_y_link", arm.link_names[0]),
        ("base_x", "base_y", "base_yaw"),
        ("prismatic", "prismatic", "revolute"),
        [np.eye(4), np.eye(4), trans(0.0, 0.0, base_z)],
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        [x_range[0], y_range[0], -np.pi],
        [x_range[1], y_range[1], np.pi],
    )
    return concatenate(base, arm)


def freeze(chain: Chain, values: dict[str, float]) -> Chain:
    """The same chain with the named joints fixed at the given values (a fixed base is a mobile one
    with base_x, base_y and base_yaw frozen): their motion is folded into their origins."""
    from fpjax.kinematics.fk import joint_motion  # fk imports this module

    unknown = set(values) - set(chain.joint_names)
    if unknown:
        raise KeyError(f"no joint named {sorted(unknown)[0]!r}")
    origins = np.array(chain.origins)
    types = list(chain.joint_types)
    for name, value in values.items():
        j = chain.joint_names.index(name)
        if types[j] == "fixed":
            continue
        origins[j] = origins[j] @ np.asarray(joint_motion(types[j], chain.axes[j], np.float64(value)))
        types[j] = "fixed"
    lower = np.where(np.array(types) == "fixed", 0.0, chain.lower)
    upper = np.where(np.array(types) == "fixed", 0.0, chain.upper)
    return make_chain(chain.link_names, chain.joint_names, types, origins, chain.axes, lower, upper)


@dataclass(frozen=True)
class DHRow:
    """One row of a standard (distal) Denavit-Hartenberg table: A = Rz(theta) Tz(d) Tx(a) Rx(alpha),
    with theta = q + theta_offset (revolute) or d = q + d (prismatic)."""

    a: float
    alpha: float
    d: float
    theta_offset: float = 0.0
    joint_type: str = "revolute"
    lower: float = -np.pi
    upper: float = np.pi


def from_dh(
    rows: Sequence[DHRow],
    tool=None,
    joint_names: Sequence[str] | None = None,
    link_names: Sequence[str] | None = None,
    tool_name: str = "tool",
) -> Chain:
    """A chain from a DH table. Joint i turns about z of DH frame i - 1; each row's constant part
    (Rz(offset) Tz(d) Tx(a) Rx(alpha)) becomes the next joint's origin, and the last one, times `tool`
    (a 4x4 flange -> tool transform), a fixed joint to a `tool_name` link. The link frames are DH
    frames turned by the offsets, so the tool frame agrees with the DH product A_1 ... A_n tool."""
    n = len(rows)
    joint_names = list(joint_names or [f"joint_{i + 1}" for i in range(n)])
    link_names = list(link_names or ["base"] + [f"link_{i + 1}" for i in range(n)])
    # Rz(q) and Tz(q) commute with Rz(offset) Tz(d): the joint's motion can come first for both types.
    constant = [rot_z(r.theta_offset) @ trans(r.a, 0.0, r.d) @ rot_x(r.alpha) for r in rows]
    origins = [np.eye(4)] + constant[:-1] + [constant[-1] @ (np.eye(4) if tool is None else np.asarray(tool))]
    return make_chain(
        link_names + [tool_name],
        joint_names + [f"{tool_name}_mount"],
        [r.joint_type for r in rows] + ["fixed"],
        origins,
        [[0.0, 0.0, 1.0]] * (n + 1),
        [r.lower for r in rows] + [0.0],
        [r.upper for r in rows] + [0.0],
    )
