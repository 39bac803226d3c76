"""The paper's two parts, built analytically: a curved panel (Case 1) and a dome (Case 2).

World frame: z up, the floor (the bottom of the AIRs' bases) at z = 0, each part centred on the z axis.
Dimensions are ours (the paper gives them only in figures); docs/parts.md explains the choices.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from fpjax.geometry import resample_polyline
from fpjax.instance import DEFAULT_TOW_WIDTH, Instance, ToolPath, build_instance

# --- Case 1: a cylindrical panel --------------------------------------------------------------
# The arc across x is a 3-4-5 triangle: radius 0.8 m, chord 0.96 m, sagitta 0.16 m (73.7 deg of arc).
PANEL_RADIUS = 0.8  # m
PANEL_CHORD = 0.96  # m, projected width across the curve (x)
PANEL_LENGTH = 1.93  # m, along the straight direction (y)
PANEL_BOTTOM_Z = 0.06  # m: the panel's edges stand 0.06 m above the floor (paper, Case 1)
PANEL_ANGLES_DEG = (0.0, 45.0)  # layer 1 across the curve, layer 2 diagonal
PANEL_SPACING = 0.09  # m between waypoints (paper, Case 1)

# --- Case 2: a dome with a polar opening --------------------------------------------------------
DOME_RADIUS = 0.5  # m, sphere radius
DOME_OPENING_DEG = 27.5  # polar angle where the tool-paths start (the polar boss is not laid)
DOME_BOTTOM_Z = 0.8  # m: the rim stands 0.8 m above the floor (paper, Case 2)
DOME_SPACING = 0.08  # m between waypoints (paper, Case 2)
DOME_LAYER_SIZES = (29, 25, 26)  # paper, Case 2
DOME_LAYER_WAYPOINTS = (5, 6, 6)  # paper, Case 2
# Layer 1 runs along meridians (5 waypoints, 0.32 m); layers 2 and 3 are rhumb lines crossing the
# meridians at +-acos(0.8) = +-36.87 deg over the same band, which makes them exactly 0.32 / 0.8 =
# 0.40 m long: 6 waypoints at 0.08 m.
DOME_CROSS_COS = 0.8


@dataclass(frozen=True)
class PaperPart:
    """A built-in part and the paper's numbers for it."""

    name: str
    build: Callable[[], tuple[Instance, trimesh.Trimesh]]
    transition_time: float  # s, t^t of the paper's case study
    paper_single_air_time: float  # s, the paper's one-AIR time
    paper_case: str


def _panel_axis_z() -> float:
    """Height of the cylinder's axis: the panel's edges stand at PANEL_BOTTOM_Z."""
    return PANEL_BOTTOM_Z - np.sqrt(PANEL_RADIUS**2 - (PANEL_CHORD / 2) ** 2)


def _panel_height(x: np.ndarray) -> np.ndarray:
    return _panel_axis_z() + np.sqrt(PANEL_RADIUS**2 - x**2)


def _panel_normal(points: np.ndarray) -> np.ndarray:
    radial = np.column_stack([points[:, 0], np.zeros(len(points)), points[:, 2] - _panel_axis_z()])
    return radial / np.linalg.norm(radial, axis=1, keepdims=True)


def _clip_line_to_panel(offset: float, direction: np.ndarray, normal: np.ndarray) -> tuple[float, float] | None:
    """Parameter interval of the line offset*normal + t*direction inside the panel's footprint."""
    lo, hi = -np.inf, np.inf
    for axis, half in ((0, PANEL_CHORD / 2), (1, PANEL_LENGTH / 2)):
        origin = offset * normal[axis]
        if abs(direction[axis]) < 1e-12:
            if abs(origin) > half:
                return None
            continue
        t1, t2 = sorted(((-half - origin) / direction[axis], (half - origin) / direction[axis]))
        lo, hi = max(lo, t1), min(hi, t2)
    return (lo, hi) if hi - lo > 1e-9 else None


def curved_surface() -> tuple[Instance, trimesh.Trimesh]:
    """Case 1: a cylindrical panel, axis along y, 0.96 m (chord) x 1.93 m, sagitta 0.16 m.

    Two layers of vertical plane sections spaced one tow width apart and centred on the footprint:
    26 tool-paths across the curve (0 deg) and 27 diagonal ones (45 deg), waypoints at most 0.09 m
    apart along each curve (both ends kept). One AIR alone needs 1561.7 s (paper: 1562 s).
    """
    layers = []
    for z, angle in enumerate(np.radians(PANEL_ANGLES_DEG)):
        direction = np.array([np.cos(angle), np.sin(angle)])
        normal = np.array([-np.sin(angle), np.cos(angle)])
        corners = np.array([[sx * PANEL_CHORD / 2, sy * PANEL_LENGTH / 2] for sx in (-1, 1) for sy in (-1, 1)])
        proj = corners @ normal
        count = int(np.ceil((proj.max() - proj.min()) / DEFAULT_TOW_WIDTH - 1e-9))
        offsets = (proj.max() + proj.min()) / 2 + (np.arange(count) - (count - 1) / 2) * DEFAULT_TOW_WIDTH
        layer = []
        for offset in offsets:
            span = _clip_line_to_panel(offset, direction, normal)
            if span is None:
                continue
            t = np.linspace(span[0], span[1], 4001)
            xy = offset * normal + t[:, None] * direction
            dense = np.column_stack([xy, _panel_height(xy[:, 0])])
            wp = resample_polyline(dense, PANEL_SPACING)
            wp[:, 2] = _panel_height(wp[:, 0])  # back onto the surface exactly
            layer.append(ToolPath(id=f"L{z + 1}-P{len(layer) + 1:02d}", waypoints=wp, normals=_panel_normal(wp)))
        layers.append(layer)
    instance = build_instance("curved", layers, tow_width=DEFAULT_TOW_WIDTH, source="curved")
    return instance, panel_mesh()


def panel_mesh(n_across: int = 48, n_along: int = 64) -> trimesh.Trimesh:
    """The panel as a triangle mesh, faces wound so that normals point away from the cylinder axis."""
    x = np.linspace(-PANEL_CHORD / 2, PANEL_CHORD / 2, n_across + 1)
    y = np.linspace(-PANEL_LENGTH / 2, PANEL_LENGTH / 2, n_along + 1)
    gx, gy = np.meshgrid(x, y, indexing="ij")
    vertices = np.column_stack([gx.ravel(), gy.ravel(), _panel_height(gx.ravel())])
    return trimesh.Trimesh(vertices, _grid_faces(n_across, n_along), process=False)


def _grid_faces(n_u: int, n_v: int) -> np.ndarray:
    """Two triangles per cell of an (n_u + 1) x (n_v + 1) vertex grid, counter-clockwise in (u, v)."""
    i, j = np.meshgrid(np.arange(n_u), np.arange(n_v), indexing="ij")
    a = (i * (n_v + 1) + j).ravel()
    b, c, d = a + (n_v + 1), a + (n_v + 2), a + 1
    return np.concatenate([np.column_stack([a, b, c]), np.column_stack([a, c, d])])


def _dome_rim() -> float:
    """Polar angle of the rim: the meridians of layer 1 end there."""
    return np.radians(DOME_OPENING_DEG) + DOME_SPACING * (DOME_LAYER_WAYPOINTS[0] - 1) / DOME_RADIUS


def _dome_centre_z() -> float:
    return DOME_BOTTOM_Z - DOME_RADIUS * np.cos(_dome_rim())


def _sphere_points(polar: np.ndarray, azimuth: np.ndarray) -> np.ndarray:
    return np.column_stack(
        [
            DOME_RADIUS * np.sin(polar) * np.cos(azimuth),
            DOME_RADIUS * np.sin(polar) * np.sin(azimuth),
            _dome_centre_z() + DOME_RADIUS * np.cos(polar),
        ]
    )


def dome() -> tuple[Instance, trimesh.Trimesh]:
    """Case 2: a spherical dome (radius 0.5 m) with a polar opening, rim 0.8 m above the floor.

    A rosette of three layers over the band between polar angles 27.5 and 64.2 deg (radius from the
    axis 0.23 to 0.45 m): 29 meridians (5 waypoints, 0.32 m), then 25 and 26 rhumb lines at +36.87
    and -36.87 deg to the meridians (6 waypoints, 0.40 m), all laid from the opening towards the rim,
    waypoints exactly 0.08 m apart along the arc. Normals are radial.
    """
    start = np.radians(DOME_OPENING_DEG)
    tan_cross = np.sqrt(1 - DOME_CROSS_COS**2) / DOME_CROSS_COS
    specs = ((1.0, 0.0), (DOME_CROSS_COS, tan_cross), (DOME_CROSS_COS, -tan_cross))  # (cos, tan) of the angle
    centre = np.array([0.0, 0.0, _dome_centre_z()])
    layers = []
    for z, ((cos_a, tan_a), size, n_wp) in enumerate(zip(specs, DOME_LAYER_SIZES, DOME_LAYER_WAYPOINTS)):
        polar = start + np.arange(n_wp) * DOME_SPACING * cos_a / DOME_RADIUS  # equal arc steps
        middle = (polar[0] + polar[-1]) / 2
        # A rhumb line: d(azimuth) = tan(a) d(polar) / sin(polar).
        sweep = tan_a * (np.log(np.tan(polar / 2)) - np.log(np.tan(middle / 2)))
        layer = []
        for k in range(size):
            wp = _sphere_points(polar, 2 * np.pi * k / size + sweep)
            layer.append(ToolPath(id=f"L{z + 1}-P{k + 1:02d}", waypoints=wp, normals=(wp - centre) / DOME_RADIUS))
        layers.append(layer)
    instance = build_instance("dome", layers, tow_width=DEFAULT_TOW_WIDTH, source="dome")
    return instance, dome_mesh()


def dome_mesh(n_polar: int = 24, n_azimuth: int = 96) -> trimesh.Trimesh:
    """The dome from its pole to its rim as a triangle mesh with outward normals."""
    polar = np.linspace(0.0, _dome_rim(), n_polar + 1)[1:]
    azimuth = np.linspace(0.0, 2 * np.pi, n_azimuth, endpoint=False)
    gp, ga = np.meshgrid(polar, azimuth, indexing="ij")
    ring = _sphere_points(gp.ravel(), ga.ravel())
    apex = _sphere_points(np.zeros(1), np.zeros(1))
    vertices = np.concatenate([apex, ring])
    faces = []
    for a in range(n_azimuth):  # the fan around the pole
        faces.append([0, 1 + a, 1 + (a + 1) % n_azimuth])
    for p in range(n_polar - 1):
        for a in range(n_azimuth):
            v00 = 1 + p * n_azimuth + a
            v01 = 1 + p * n_azimuth + (a + 1) % n_azimuth
            v10, v11 = v00 + n_azimuth, v01 + n_azimuth
            faces += [[v00, v10, v11], [v00, v11, v01]]
    return trimesh.Trimesh(vertices, np.array(faces), process=False)


PAPER_PARTS: dict[str, PaperPart] = {
    "curved": PaperPart(
        "curved", curved_surface, transition_time=19.66, paper_single_air_time=1562.0, paper_case="Case 1"
    ),
    "dome": PaperPart("dome", dome, transition_time=19.72, paper_single_air_time=1964.0, paper_case="Case 2"),
}
