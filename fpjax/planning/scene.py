"""What the robots must not touch, and where their bases may stand (MODEL.md, Stage 2, [17]).

- The part: its surface sampled every `PART_SAMPLE_SPACING` (the built-ins' meshes; an instance file
  without a mesh: its tool-paths' tow bands), every sphere but the roller's (it presses on the part) and
  the base's (the fixture keeps the whole base box off the part's footprint, which holds the part).
- Obstacles: the instance's `environment` points, every sphere.
- The floor z = 0, every sphere but the base's (it stands on it).
- The fixture: the part stands on a support that fills its footprint down to the floor, so a base's box
  (its URDF collision box, at its pose's yaw) stays outside the footprint's convex hull (in x, y): all four
  corners beyond one of the hull's edges. This is our choice where the paper is silent: it keeps mobile
  bases from parking under the part, and a base may stand with a face against the part's edge.
Mobile bases move in the footprint's bounding box grown by `reach` (no farther: the part is out of reach
beyond it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from scipy.spatial import ConvexHull

from fpjax.instance import Instance
from fpjax.kinematics.environment import DistanceField

PART_SAMPLE_SPACING = 0.02  # m between the part's sampled points
FIELD_SPACING = 0.01  # m: the solver's distance-field nodes
FIELD_CAP_ROOM = 0.1  # m: the fields hold distances up to the largest sphere's radius plus this


@dataclass(frozen=True)
class Scene:
    part_points: np.ndarray  # [P, 3]
    obstacle_points: np.ndarray  # [E, 3] (may be empty)
    part_field: DistanceField
    obstacle_field: DistanceField | None
    footprint: np.ndarray  # [F, 3] half-planes (a, b, c) of the hull: inside where a x + b y <= c for all
    workspace: np.ndarray  # [2, 2] [[x_min, x_max], [y_min, y_max]] of base positions
    floor_z: float = 0.0


def base_corners(base_size) -> np.ndarray:
    """[4, 2]: the corners of the base's box (x, y) in its own frame, centred on `base_top`."""
    hx, hy = 0.5 * float(base_size[0]), 0.5 * float(base_size[1])
    return np.array([[hx, hy], [hx, -hy], [-hx, hy], [-hx, -hy]])


def sample_mesh(mesh: trimesh.Trimesh, spacing: float = PART_SAMPLE_SPACING) -> np.ndarray:
    """[P, 3]: the mesh's vertices after splitting every edge longer than `spacing` (deterministic)."""
    vertices, _ = trimesh.remesh.subdivide_to_size(mesh.vertices, mesh.faces, max_edge=spacing)
    return np.unique(np.round(np.asarray(vertices, dtype=np.float64), 9), axis=0)


def sample_bands(instance: Instance, spacing: float = PART_SAMPLE_SPACING) -> np.ndarray:
    """[P, 3]: points along every tool-path's polyline and across its tow band (needs normals)."""
    out = []
    for k in range(instance.n_paths):
        m = int(instance.waypoint_mask[k].sum())
        w, n = instance.waypoints[k, :m], instance.normals[k, :m]
        half = 0.5 * instance.tow_widths[k]
        for a in range(m - 1):
            seg = w[a + 1] - w[a]
            steps = max(1, int(np.ceil(np.linalg.norm(seg) / spacing)))
            side = np.cross(n[a], seg)
            side /= np.linalg.norm(side)  # across the band, in the surface: the tow's full width
            for s in np.linspace(0.0, 1.0, steps, endpoint=False):
                base = w[a] + s * seg
                for u in np.linspace(-half, half, max(2, int(np.ceil(2 * half / spacing)) + 1)):
                    out.append(base + u * side)
        out.append(w[m - 1])
    return np.array(out)


def band_triangles(instance: Instance) -> np.ndarray:
    """[F, 3, 3]: every tool-path's tow band as triangles, two per segment (the quad across the segment,
    one tow width wide, that `sample_bands` samples): the part as far as its tool-paths tell (needs normals)."""
    out = []
    for k in range(instance.n_paths):
        m = int(instance.waypoint_mask[k].sum())
        w, n = instance.waypoints[k, :m], instance.normals[k, :m]
        half = 0.5 * instance.tow_widths[k]
        for a in range(m - 1):
            seg = w[a + 1] - w[a]
            side = np.cross(n[a], seg)
            side *= half / np.linalg.norm(side)
            p, q, r, s = w[a] - side, w[a] + side, w[a + 1] + side, w[a + 1] - side
            out += [[p, q, r], [p, r, s]]
    return np.array(out, dtype=np.float64).reshape(-1, 3, 3)


def footprint_halfplanes(points: np.ndarray) -> np.ndarray:
    """[F, 3]: (a, b, c) with (a, b) the unit outward normal of a hull edge and c its offset."""
    hull = ConvexHull(np.asarray(points)[:, :2])
    eq = hull.equations  # a x + b y + d <= 0 inside, (a, b) unit
    return np.column_stack([eq[:, 0], eq[:, 1], -eq[:, 2]])


def build_scene(instance: Instance, mesh: trimesh.Trimesh | None, reach: float, sphere_radius: float) -> Scene:
    """`sphere_radius`: the robot's largest collision sphere. The distance fields stop at it plus
    FIELD_CAP_ROOM (far beyond every clearance margin the solver keeps): a sphere farther than that is
    clear whatever the exact distance."""
    if mesh is not None:
        part = sample_mesh(mesh)
    else:
        if instance.normals is None:
            raise ValueError(f"{instance.name}: Stage 2 needs surface normals (the file has none, and no mesh)")
        part = sample_bands(instance)
    lo, hi = part[:, :2].min(axis=0), part[:, :2].max(axis=0)
    workspace = np.array([[lo[0] - reach, hi[0] + reach], [lo[1] - reach, hi[1] + reach]])
    obstacles = np.asarray(instance.environment, dtype=np.float64).reshape(-1, 3)
    cap = sphere_radius + FIELD_CAP_ROOM
    return Scene(
        part_points=part,
        obstacle_points=obstacles,
        part_field=DistanceField.build(part, spacing=FIELD_SPACING, cap=cap),
        obstacle_field=DistanceField.build(obstacles, spacing=FIELD_SPACING, cap=cap) if len(obstacles) else None,
        footprint=footprint_halfplanes(part),
        workspace=workspace,
    )
