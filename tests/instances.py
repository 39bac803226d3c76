"""Small instances shared by the Stage 1 tests."""

import numpy as np
import trimesh

from fpjax.config import AIRSpec
from fpjax.instance import ToolPath, build_instance
from fpjax.toolpaths import toolpaths_from_mesh


def hand_instance():
    """Layer 1: A (1 m) and B (4 m); layer 2: C (1 m), which rests on B (given explicitly)."""
    a = ToolPath("A", np.array([[0.0, 0, 0], [1.0, 0, 0]]), prerequisites=())
    b = ToolPath("B", np.array([[3.0, 2, 0], [3.0, 0, 0], [3.0, -2, 0]]), prerequisites=())
    c = ToolPath("C", np.array([[2.0, 0, 0], [2.0, 1, 0]]), prerequisites=("B",))
    return build_instance("hand", [[a, b], [c]], time_step=1.0)


def hand_airs(weight0=1.0):
    return (
        AIRSpec("a0", speed=1.0, transition_time=1.0, idle_weight=weight0, mobile=False, position=(0.0, 0.0, 0.0)),
        AIRSpec("a1", speed=1.0, transition_time=1.0, mobile=False, position=(3.0, 0.0, 0.0)),
    )


def flat_panel():
    """A 0.8 x 0.5 m plate at four ply angles, prerequisites then replaced by explicit, sparser ones."""
    inst = toolpaths_from_mesh(trimesh.creation.box(extents=(0.8, 0.5, 0.05)), [0, 90, 45, -45], spacing=0.1)
    layers = inst.layers()
    rng = np.random.default_rng(3)
    earlier = []
    out = []
    for layer in layers:
        row = []
        for tp in layer:
            pre = tuple(rng.choice(earlier, size=min(3, len(earlier)), replace=False)) if earlier else ()
            row.append(ToolPath(tp.id, tp.waypoints, tp.normals, prerequisites=tuple(str(p) for p in pre)))
        earlier += [tp.id for tp in layer]
        out.append(row)
    return build_instance("panel", out)
