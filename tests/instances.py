"""Small instances shared by the tests."""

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


# `fpjax allocate PANEL.json` arguments of a small search of flat_panel(): tests/test_allocate.py's command
# and tests/test_kill.py's killed runs use them, and so share one compiled search (Stage1Config(population=16,
# generations=6) with identical_airs(2, transition_time=10.0) in Python).
PANEL_SEARCH_ARGS = ["--airs", "2", "--population", "16", "--generations", "6", "--transition", "10"]


def reference_objectives(instance, airs, seqs, fixed):
    """tests/reference_allocation's objectives for tool-path indices `seqs` (one list per AIR), with
    dt as MODEL.md defines it (the instance's time_step, else the median chord over the fastest speed)."""
    from tests import reference_allocation as ref

    waypoints = [instance.toolpath(k).waypoints.tolist() for k in range(instance.n_paths)]
    prereqs = [set(np.flatnonzero(instance.prerequisites[k]).tolist()) for k in range(instance.n_paths)]
    chords = [float(np.linalg.norm(np.subtract(b, a))) for w in waypoints for a, b in zip(w, w[1:])]
    dt = instance.time_step or float(np.median(chords)) / max(a.speed for a in airs)
    return ref.objectives(
        seqs,
        waypoints,
        prereqs,
        [a.speed for a in airs],
        [a.transition_time for a in airs],
        [a.idle_weight for a in airs],
        dt,
        bases=[a.position for a in airs] if fixed else None,
    )


PATCH = ("L1-P01", "L1-P02", "L1-P08", "L1-P15", "L1-P16", "L2-P01", "L2-P13")
# AIR 0 goes a quarter of the way round the dome for L1-P08 and back: its base must move twice.
PATCH_SEQUENCES = [["L1-P01", "L1-P02", "L1-P08", "L2-P01"], ["L1-P15", "L1-P16", "L2-P13"]]


def patch_instance(dome_part, lift=None):
    """Seven tool-paths of the dome, two layers; `lift` = (id, dz) moves one tool-path up by dz."""
    inst, _ = dome_part
    layers = [[], []]
    for pid in PATCH:
        k = inst.ids.index(pid)
        m = int(inst.waypoint_mask[k].sum())
        w = inst.waypoints[k, :m].copy()
        if lift and lift[0] == pid:
            w[:, 2] += lift[1]
        layers[int(pid[1]) - 1].append(ToolPath(pid, w, inst.normals[k, :m].copy()))
    return build_instance("dome-patch", layers)


def validate_chain(part, planner, base, joints, k):
    """The validator's report of one AIR laying tool-path k from `base` with joints [M, 6]."""
    from fpjax.planning.validate import PartModel, validate

    inst = part.instance
    m = len(joints)
    waypoints = [inst.waypoints[j, : int(inst.waypoint_mask[j].sum())] for j in range(inst.n_paths)]
    normals = [inst.normals[j, : int(inst.waypoint_mask[j].sum())] for j in range(inst.n_paths)]
    return validate(
        planner.robot,
        np.array([planner.robot.base_size[2]]),
        np.broadcast_to(base, (m, 1, 3)).copy(),
        np.asarray(joints)[:, None, :],
        [[(k, j)] for j in range(m)],
        waypoints,
        normals,
        [None],
        PartModel.of(part),
    )


def save_patch(folder, instance, mesh) -> None:
    """`folder`/patch.json: an instance file of `instance` naming the mesh it writes beside it (dome.stl)."""
    from fpjax.instance_file import save_instance

    mesh.export(folder / "dome.stl")
    save_instance(instance, folder / "patch.json", mesh=folder / "dome.stl")
