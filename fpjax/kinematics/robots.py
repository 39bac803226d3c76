"""Robots: a URDF arm (link `base_top` to link `roller`), its sphere model, roller and base sizes.

The built-in `fpjax-6dof` is read from the URDF and sphere files shipped in `fpjax/robots/`; a user's
robot is any URDF with the same two link names, with a sphere file beside it (`NAME.spheres.yml`)
or named explicitly. Sizes are read from the URDF, never kept twice: the roller is the cylinder of
link `roller`'s <collision>, the base the box of link `base_top`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fpjax.errors import InputError
from fpjax.files import read_text
from fpjax.kinematics.chain import Chain
from fpjax.kinematics.sphere_file import load_spheres
from fpjax.kinematics.spheres import BoundSpheres, SphereModel, bind
from fpjax.kinematics.urdf import Shape, parse_urdf

ROBOTS_DIR = Path(__file__).resolve().parent.parent / "robots"
BUILTIN = ("fpjax-6dof",)
ROOT, TIP = "base_top", "roller"
ARM_DOF = 6


@dataclass(frozen=True)
class Robot:
    name: str
    urdf: str  # the URDF text (plans embed it)
    chain: Chain  # base_top -> roller
    sphere_model: SphereModel
    spheres: BoundSpheres  # bound to `chain`
    roller_radius: float  # m
    roller_length: float  # m
    base_size: tuple[float, float, float]  # m: x, y, height below base_top
    visuals: dict[str, list[Shape]]
    source: str  # where it was read from
    velocity: tuple[float | None, ...] = ()  # rad/s per joint: the URDF's <limit velocity>, None where absent

    def joint_velocity(self, default: float) -> np.ndarray:
        """[dof] rad/s: each joint's velocity limit, `default` where the URDF gives none (or 0)."""
        given = list(self.velocity) + [None] * (self.chain.dof - len(self.velocity))
        return np.array([default if v is None else v for v in given[: self.chain.dof]], dtype=np.float64)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.chain.dof_names

    @property
    def lower(self) -> np.ndarray:
        return self.chain.dof_lower

    @property
    def upper(self) -> np.ndarray:
        return self.chain.dof_upper


def _one_shape(file: str, collisions: dict[str, list[Shape]], link: str, kind: str) -> Shape:
    shapes = [s for s in collisions.get(link, []) if s.kind == kind]
    if len(shapes) != 1:
        raise InputError(file, f"link '{link}'.collision", f"expected exactly one <{kind}> (it gives the size)")
    return shapes[0]


def robot_from_urdf(text: str, sphere_model: SphereModel, source: str = "<urdf>", spheres_file: str = "") -> Robot:
    model = parse_urdf(text, source, ROOT, TIP)
    kinds = [model.chain.joint_types[j] for j in model.chain.movable]
    if kinds != ["revolute"] * ARM_DOF:
        raise InputError(
            source,
            f"joints from '{ROOT}' to '{TIP}'",
            f"fpjax plans arms of {ARM_DOF} revolute joints (a serial 6R arm), got",
            ", ".join(f"{name} ({kind})" for name, kind in zip(model.chain.dof_names, kinds)) or "none",
        )
    roller = _one_shape(source, model.collisions, TIP, "cylinder")
    # The roller's axis (the cylinder's z) must be the roller frame's y: the orientation constraints read y_R.
    axis = roller.origin[:3, 2]
    if abs(abs(axis[1]) - 1.0) > 1e-6:
        raise InputError(
            source, f"link '{TIP}'.collision.cylinder", "its axis must be the link's y axis", axis.tolist()
        )
    base = _one_shape(source, model.collisions, ROOT, "box")
    links = ", ".join(model.chain.link_names)
    for link in sphere_model.spheres:
        if link not in model.chain.link_names:
            raise InputError(
                spheres_file or source, f"collision_spheres.{link}", f"no such link in the chain ({links})"
            )
    for pair in sorted(tuple(sorted(p)) for p in sphere_model.ignore):
        for link in pair:
            if link not in model.chain.link_names:
                raise InputError(
                    spheres_file or source, "self_collision_ignore", f"no such link in the chain ({links})", link
                )
    return Robot(
        name=model.name or Path(source).stem,
        urdf=text,
        chain=model.chain,
        sphere_model=sphere_model,
        spheres=bind(sphere_model, model.chain),
        roller_radius=roller.radius,
        roller_length=roller.length,
        base_size=tuple(float(v) for v in base.size),
        visuals=model.visuals,
        source=source,
        velocity=model.velocity,
    )


def load_robot(name_or_path: str = "fpjax-6dof", spheres: str | None = None) -> Robot:
    """A built-in robot by name, or a URDF file (spheres from `spheres`, else NAME.spheres.yml/.yaml/.json
    beside it)."""
    if name_or_path in BUILTIN:
        urdf_path = ROBOTS_DIR / f"{name_or_path}.urdf"
        default_spheres = ROBOTS_DIR / f"{name_or_path}.spheres.yml"
    else:
        urdf_path = Path(name_or_path)
        if not urdf_path.exists():
            raise InputError(str(urdf_path), None, f"no such file (built-in robots: {', '.join(BUILTIN)})")
        stem = urdf_path.with_suffix("")
        candidates = [Path(f"{stem}.spheres{ext}") for ext in (".yml", ".yaml", ".json")]
        default_spheres = next((c for c in candidates if c.exists()), candidates[0])
    spheres_path = Path(spheres) if spheres else default_spheres
    if not spheres_path.exists():
        raise InputError(str(spheres_path), None, "no such sphere file (give one with --spheres)")
    text = read_text(urdf_path)
    return robot_from_urdf(text, load_spheres(spheres_path), str(urdf_path), str(spheres_path))
