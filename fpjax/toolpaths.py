"""Tool-paths from any mesh: one layer per ply angle, parallel cutting planes spaced by the tow width.

For ply angle a (degrees, about +z from +x) the laying direction is d = (cos a, sin a, 0) and the
cutting planes are vertical, containing d and +z (normal n = (-sin a, cos a, 0)), one tow
width apart and centred on the part's extent along n. Each plane's intersection with the laying
surface gives one tool-path per connected curve, laid along +d, resampled at the spacing (both ends
kept, spacing at most the one asked), with normals interpolated from the mesh's vertex normals.

The laying surface is the faces whose outward normal is within `max_slope_deg` of +z: a closed solid's
bottom and vertical sides are not laid.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from fpjax.errors import InputError
from fpjax.geometry import resample_polyline
from fpjax.instance import DEFAULT_TOW_WIDTH, Instance, ToolPath, build_instance

DEFAULT_SPACING = 0.08  # m between waypoints
DEFAULT_MAX_SLOPE_DEG = 85.0
# Curves shorter than this are slivers of a plane grazing an edge, not tool-paths.
_MIN_CURVE_LENGTH = 1e-6


def laying_surface(mesh: trimesh.Trimesh, max_slope_deg: float = DEFAULT_MAX_SLOPE_DEG) -> trimesh.Trimesh:
    """The faces of `mesh` that face up (outward normal within max_slope_deg of +z)."""
    keep = np.flatnonzero(mesh.face_normals[:, 2] > np.cos(np.radians(max_slope_deg)))
    if len(keep) == 0:
        return trimesh.Trimesh()
    return mesh.submesh([keep], append=True)


def mesh_normals(surface: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Unit normals at points on (or near) the surface: vertex normals interpolated barycentrically."""
    closest, _, face = trimesh.proximity.closest_point(surface, points)
    corners = surface.triangles[face]  # [P, 3, 3]
    bary = trimesh.triangles.points_to_barycentric(corners, closest)
    normals = np.einsum("pc,pcx->px", bary, surface.vertex_normals[surface.faces[face]])
    length = np.linalg.norm(normals, axis=1, keepdims=True)
    # Where vertex normals cancel (a sharp crease), fall back on the face's own normal.
    fallback = surface.face_normals[face]
    return np.where(length > 1e-9, normals / np.maximum(length, 1e-12), fallback)


def plane_offsets(surface: trimesh.Trimesh, plane_normal: np.ndarray, tow_width: float) -> np.ndarray:
    """Offsets of the cutting planes: the fewest tows that cover the extent, centred on it."""
    proj = surface.vertices @ plane_normal
    extent = proj.max() - proj.min()
    count = max(1, int(np.ceil(extent / tow_width - 1e-9)))
    centre = (proj.max() + proj.min()) / 2.0
    return centre + (np.arange(count) - (count - 1) / 2.0) * tow_width


def section_curves(surface: trimesh.Trimesh, angle_deg: float, tow_width: float) -> list[np.ndarray]:
    """The curves of one ply angle, ordered by plane offset, then along the laying direction."""
    a = np.radians(angle_deg)
    direction = np.array([np.cos(a), np.sin(a), 0.0])
    plane_normal = np.array([-np.sin(a), np.cos(a), 0.0])
    curves = []
    for offset in plane_offsets(surface, plane_normal, tow_width):
        path = surface.section(plane_normal=plane_normal, plane_origin=offset * plane_normal)
        if path is None:
            continue
        found = []
        for entity in path.entities:
            pts = np.asarray(path.vertices[entity.points], dtype=np.float64)
            if len(pts) < 2 or np.linalg.norm(np.diff(pts, axis=0), axis=1).sum() < _MIN_CURVE_LENGTH:
                continue
            if (pts[-1] - pts[0]) @ direction < 0:
                pts = pts[::-1]
            found.append(pts)
        curves += sorted(found, key=lambda p: float(p[0] @ direction))
    return curves


def toolpaths_from_mesh(
    mesh: trimesh.Trimesh,
    angles_deg: list[float],
    tow_width: float = DEFAULT_TOW_WIDTH,
    spacing: float = DEFAULT_SPACING,
    name: str = "part",
    max_slope_deg: float = DEFAULT_MAX_SLOPE_DEG,
    source: str = "mesh",
) -> Instance:
    """An Instance with one layer per ply angle, in the order given (the first is laid first)."""
    for label, value in (("--tow-width", tow_width), ("--spacing", spacing)):
        if not np.isfinite(value) or value <= 0:
            raise InputError(source, label, "must be a positive number", value)
    if not angles_deg:
        raise InputError(source, "--angles", "give at least one ply angle", list(angles_deg))
    surface = laying_surface(mesh, max_slope_deg)
    if len(surface.faces) == 0:
        raise InputError(
            source,
            None,
            f"no face faces up (+z within {max_slope_deg:g} deg): check the mesh's orientation and normals",
        )
    layers = []
    for z, angle in enumerate(angles_deg):
        curves = section_curves(surface, angle, tow_width)
        if not curves:
            raise InputError(source, "--angles", f"ply angle {angle:g} deg gives no tool-path", angle)
        layer = []
        for i, curve in enumerate(curves):
            wp = resample_polyline(curve, spacing)
            layer.append(ToolPath(id=f"L{z + 1}-P{i + 1:02d}", waypoints=wp, normals=mesh_normals(surface, wp)))
        layers.append(layer)
    return build_instance(name, layers, tow_width=tow_width, source=source)


def load_mesh(path: str) -> trimesh.Trimesh:
    """Read a mesh file (STL, OBJ, PLY, ...) as one triangle mesh; errors name the file."""
    if not Path(path).is_file():
        raise InputError(path, None, "no such file")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as err:  # trimesh raises many types for unreadable files
        raise InputError(path, None, f"cannot read mesh: {err}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(path, None, "no triangles in the mesh")
    return mesh
