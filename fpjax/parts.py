"""A part as the command line names it: a built-in (`dome`, `curved`) or an instance file."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import trimesh

from fpjax.instance import Instance
from fpjax.instance_file import load_instance_and_mesh
from fpjax.surfaces import PAPER_PARTS, PaperPart


@dataclass(frozen=True)
class Part:
    instance: Instance
    mesh: trimesh.Trimesh | None  # the built-ins have one; an instance file has the one it names, if any
    paper: PaperPart | None  # the paper's numbers for a built-in part

    @property
    def default_transition_time(self) -> float:
        """The paper's t^t for a built-in part; for a file, Case 2's 19.72 s."""
        return self.paper.transition_time if self.paper else PAPER_PARTS["dome"].transition_time


@cache
def _builtin(name: str) -> Part:
    instance, mesh = PAPER_PARTS[name].build()
    return Part(instance, mesh, PAPER_PARTS[name])


def open_part(spec: str) -> Part:
    """`dome` or `curved` for a built-in part, anything else is the path of an instance file (with the
    mesh it names, if it names one)."""
    if spec in PAPER_PARTS:
        return _builtin(spec)
    instance, mesh = load_instance_and_mesh(spec)
    return Part(instance, mesh, None)
