"""The Instance: every tool-path of a part as padded arrays with masks, plus its prerequisites.

Sizes that jitted code specialises on (number of tool-paths N, the longest path's waypoint count M,
the layer sizes) are Python ints, so one compiled function serves a whole run. Arrays are numpy;
the stages turn what they need into device arrays themselves.

Padding: rows past a tool-path's last waypoint repeat that waypoint (and its normal), so a padded
segment has zero length and no minimum or maximum over segments changes; `waypoint_mask` says which
rows are real.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from fpjax.errors import InputError, key_path
from fpjax.geometry import polyline_length
from fpjax.prerequisites import geometric_prerequisites

DEFAULT_TOW_WIDTH = 0.0762  # m: 6 tows of 12.7 mm
UNIT_TOLERANCE = 1e-2  # a normal may be off unit length by 1 % (two rounded decimals), then it is renormalised


@dataclass(frozen=True)
class ToolPath:
    """One tool-path as given (ragged): waypoints [K, 3], optional normals [K, 3]."""

    id: str
    waypoints: np.ndarray
    normals: np.ndarray | None = None
    tow_width: float | None = None  # None: the instance's tow width
    prerequisites: tuple[str, ...] | None = None  # None: not given in the input


@dataclass(frozen=True, eq=False)
class Instance:
    """All tool-paths of a part, padded to [N, M]. Build one with `build_instance`."""

    name: str
    ids: tuple[str, ...]
    layer_sizes: tuple[int, ...]
    waypoints: np.ndarray  # [N, M, 3] float64, padded by repetition
    normals: np.ndarray | None  # [N, M, 3] unit, outward; None when the input gives none
    waypoint_mask: np.ndarray  # [N, M] bool
    tow_widths: np.ndarray  # [N] m
    tow_width_overridden: np.ndarray  # [N] bool: the tool-path sets its own tow width
    prerequisites: np.ndarray  # [N, N] bool: [k, j] True when j must be laid before k
    prerequisites_given: bool  # True: taken from the input; False: computed from geometry
    tow_width: float = DEFAULT_TOW_WIDTH  # the instance's default
    environment: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))  # [E, 3] points to avoid
    time_step: float | None = None  # s: the time grid of f_d and f_r; None: MODEL.md's default

    def __post_init__(self):
        # Shared by everything built from it (and cached for the built-in parts): keep it immutable.
        for value in vars(self).values():
            if isinstance(value, np.ndarray):
                value.flags.writeable = False

    # Static sizes (Python ints).
    @property
    def n_paths(self) -> int:
        return len(self.ids)

    @property
    def max_waypoints(self) -> int:
        return int(self.waypoints.shape[1])

    @property
    def n_layers(self) -> int:
        return len(self.layer_sizes)

    @property
    def layer_offsets(self) -> tuple[int, ...]:
        """Index of each layer's first tool-path (tool-paths are stored layer by layer)."""
        return tuple(int(x) for x in np.concatenate([[0], np.cumsum(self.layer_sizes)[:-1]]))

    # Derived arrays.
    @cached_property
    def layer(self) -> np.ndarray:
        """[N] int: the 0-based layer of each tool-path."""
        return np.repeat(np.arange(self.n_layers), self.layer_sizes)

    @cached_property
    def n_waypoints(self) -> np.ndarray:
        """[N] int: real waypoints per tool-path."""
        return self.waypoint_mask.sum(axis=1)

    @cached_property
    def segment_lengths(self) -> np.ndarray:
        """[N, M - 1] m: each segment's length (padded segments are 0)."""
        return np.linalg.norm(np.diff(self.waypoints, axis=1), axis=-1)

    @cached_property
    def lengths(self) -> np.ndarray:
        """[N] m: the sum of each polyline's segment lengths (padding adds nothing)."""
        return self.segment_lengths.sum(axis=1)

    @cached_property
    def median_spacing(self) -> float:
        """m: the median waypoint spacing over every real segment of every tool-path."""
        return float(np.median(self.segment_lengths[self.waypoint_mask[:, 1:]]))

    @cached_property
    def centre_xy(self) -> tuple[float, float]:
        """The mean of every waypoint, in x and y (where fixed bases given no yaw turn to)."""
        c = self.waypoints[self.waypoint_mask].mean(axis=0)
        return round(float(c[0]), 9) + 0.0, round(float(c[1]), 9) + 0.0  # + 0.0: no -0.0

    @cached_property
    def index(self) -> dict[str, int]:
        """Tool-path id -> row."""
        return {pid: k for k, pid in enumerate(self.ids)}

    @cached_property
    def path_waypoints(self) -> list[np.ndarray]:
        """Per tool-path, its waypoints [M_k, 3] without padding (views)."""
        return [self.waypoints[k, : self.n_waypoints[k]] for k in range(self.n_paths)]

    @cached_property
    def path_normals(self) -> list[np.ndarray] | None:
        """Per tool-path, its normals [M_k, 3] without padding (views); None when the input gives none."""
        if self.normals is None:
            return None
        return [self.normals[k, : self.n_waypoints[k]] for k in range(self.n_paths)]

    def toolpath(self, k: int) -> ToolPath:
        """Tool-path k without padding."""
        m = int(self.n_waypoints[k])
        prereq = tuple(self.ids[j] for j in np.flatnonzero(self.prerequisites[k])) if self.prerequisites_given else None
        return ToolPath(
            id=self.ids[k],
            waypoints=self.waypoints[k, :m].copy(),
            normals=None if self.normals is None else self.normals[k, :m].copy(),
            tow_width=float(self.tow_widths[k]) if self.tow_width_overridden[k] else None,
            prerequisites=prereq,
        )

    def layers(self) -> list[list[ToolPath]]:
        """The tool-paths, layer by layer, without padding."""
        offsets = self.layer_offsets
        return [[self.toolpath(k) for k in range(o, o + s)] for o, s in zip(offsets, self.layer_sizes)]

    def single_air_time(self, speed: float, transition_time: float) -> float:
        """Time one AIR needs for everything with no idling: sum_k (l_k / v + t^t)."""
        return float(np.sum(self.lengths / speed + transition_time))

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Instance):
            return NotImplemented
        same_normals = (self.normals is None and other.normals is None) or (
            self.normals is not None and other.normals is not None and np.array_equal(self.normals, other.normals)
        )
        return (
            self.name == other.name
            and self.ids == other.ids
            and self.layer_sizes == other.layer_sizes
            and np.array_equal(self.waypoints, other.waypoints)
            and same_normals
            and np.array_equal(self.waypoint_mask, other.waypoint_mask)
            and np.array_equal(self.tow_widths, other.tow_widths)
            and np.array_equal(self.tow_width_overridden, other.tow_width_overridden)
            and np.array_equal(self.prerequisites, other.prerequisites)
            and self.prerequisites_given == other.prerequisites_given
            and self.tow_width == other.tow_width
            and np.array_equal(self.environment, other.environment)
            and self.time_step == other.time_step
        )

    __hash__ = None  # mutable arrays inside: not hashable


def _check_toolpath(tp: ToolPath, where: str, source: str) -> tuple[np.ndarray, np.ndarray | None]:
    """Value checks of one tool-path; returns its waypoints and unit normals as float64 arrays."""
    try:
        wp = np.asarray(tp.waypoints, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(source, f"{where}.waypoints", "expected a list of [x, y, z] points", tp.waypoints) from None
    if wp.ndim != 2 or wp.shape[1] != 3:
        raise InputError(source, f"{where}.waypoints", "expected a list of [x, y, z] points", tp.waypoints)
    if len(wp) < 2:
        raise InputError(
            source, f"{where}.waypoints", f"a tool-path needs at least 2 waypoints, got {len(wp)}", wp.tolist()
        )
    bad = np.flatnonzero(~np.isfinite(wp).all(axis=1))
    if len(bad):
        raise InputError(source, f"{where}.waypoints[{bad[0]}]", "non-finite coordinate", wp[bad[0]].tolist())
    if polyline_length(wp) <= 0.0:
        raise InputError(source, f"{where}.waypoints", "all waypoints coincide (zero length)", wp[0].tolist())
    if tp.normals is None:
        return wp, None
    try:
        nr = np.asarray(tp.normals, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(source, f"{where}.normals", "expected a list of [x, y, z] vectors", tp.normals) from None
    if nr.ndim != 2 or nr.shape[1] != 3:
        raise InputError(source, f"{where}.normals", "expected a list of [x, y, z] vectors", tp.normals)
    if len(nr) != len(wp):
        raise InputError(source, f"{where}.normals", f"{len(nr)} normals for {len(wp)} waypoints", len(nr))
    bad = np.flatnonzero(~np.isfinite(nr).all(axis=1))
    if len(bad):
        raise InputError(source, f"{where}.normals[{bad[0]}]", "non-finite coordinate", nr[bad[0]].tolist())
    norms = np.linalg.norm(nr, axis=1)
    bad = np.flatnonzero(np.abs(norms - 1.0) > UNIT_TOLERANCE)
    if len(bad):
        i = bad[0]
        problem = "zero normal" if norms[i] == 0.0 else f"normal is not a unit vector (length {norms[i]:.6g})"
        raise InputError(source, f"{where}.normals[{i}]", problem, nr[i].tolist())
    # Renormalise only what is off by more than rounding, so that reading a written file is exact.
    scale = np.where(np.abs(norms - 1.0) > 1e-12, norms, 1.0)
    return wp, nr / scale[:, None]


def _positive(value: float, source: str, where: str) -> float:
    value = float(value)
    if not np.isfinite(value) or value <= 0.0:
        raise InputError(source, where, "must be a positive number", value)
    return value


def build_instance(
    name: str,
    layers: list[list[ToolPath]],
    tow_width: float = DEFAULT_TOW_WIDTH,
    environment: np.ndarray | None = None,
    time_step: float | None = None,
    source: str = "instance",
) -> Instance:
    """Check, pad and index tool-paths given layer by layer; prerequisites from the input or from geometry.

    Prerequisites given on any tool-path are taken as given everywhere (a tool-path without them has
    none); given nowhere, they are computed from geometry. Every problem raises an InputError naming
    `source` (the file) and the key path, e.g. `layers[1].toolpaths[3].waypoints[2]`.
    """
    tow_width = _positive(tow_width, source, "tow_width")
    if time_step is not None:
        time_step = _positive(time_step, source, "time_step")
    if not layers:
        raise InputError(source, "layers", "an instance needs at least one layer", [])
    flat: list[tuple[str, ToolPath]] = []
    for z, layer in enumerate(layers):
        if not layer:
            raise InputError(source, key_path("layers", z, "toolpaths"), "a layer needs at least one tool-path", [])
        flat += [(key_path("layers", z, "toolpaths", i), tp) for i, tp in enumerate(layer)]

    seen: dict[str, str] = {}
    checked = []
    for where, tp in flat:
        if not isinstance(tp.id, str) or not tp.id:
            raise InputError(source, f"{where}.id", "must be a non-empty string", tp.id)
        if tp.id in seen:
            raise InputError(source, f"{where}.id", f"duplicate id (first at {seen[tp.id]})", tp.id)
        seen[tp.id] = where
        checked.append(_check_toolpath(tp, where, source))

    has_normals = [nr is not None for _, nr in checked]
    if any(has_normals) and not all(has_normals):
        where = flat[has_normals.index(False)][0]
        raise InputError(source, where, "missing key 'normals' (other tool-paths have them: give all or none)")

    n = len(flat)
    m = max(len(wp) for wp, _ in checked)
    waypoints = np.empty((n, m, 3))
    normals = np.empty((n, m, 3)) if all(has_normals) else None
    mask = np.zeros((n, m), dtype=bool)
    for k, (wp, nr) in enumerate(checked):
        waypoints[k] = np.concatenate([wp, np.repeat(wp[-1:], m - len(wp), axis=0)])
        if normals is not None:
            normals[k] = np.concatenate([nr, np.repeat(nr[-1:], m - len(nr), axis=0)])
        mask[k, : len(wp)] = True

    overridden = np.array([tp.tow_width is not None for _, tp in flat])
    tow_widths = np.array(
        [tow_width if tp.tow_width is None else _positive(tp.tow_width, source, f"{w}.tow_width") for w, tp in flat]
    )
    layer_sizes = tuple(len(layer) for layer in layers)
    layer_of = np.repeat(np.arange(len(layers)), layer_sizes)
    ids = tuple(tp.id for _, tp in flat)

    given = any(tp.prerequisites is not None for _, tp in flat)
    if given:
        prerequisites = _explicit_prerequisites(flat, layer_of, source)
    else:
        prerequisites = geometric_prerequisites(waypoints, layer_of, tow_widths)

    env = np.zeros((0, 3)) if environment is None else np.asarray(environment, dtype=np.float64).reshape(-1, 3)
    bad = np.flatnonzero(~np.isfinite(env).all(axis=1))
    if len(bad):
        raise InputError(source, f"environment.points[{bad[0]}]", "non-finite coordinate", env[bad[0]].tolist())

    return Instance(
        name=name,
        ids=ids,
        layer_sizes=layer_sizes,
        waypoints=waypoints,
        normals=normals,
        waypoint_mask=mask,
        tow_widths=tow_widths,
        tow_width_overridden=overridden,
        prerequisites=prerequisites,
        prerequisites_given=given,
        tow_width=tow_width,
        environment=env,
        time_step=time_step,
    )


def _explicit_prerequisites(flat: list[tuple[str, ToolPath]], layer_of: np.ndarray, source: str) -> np.ndarray:
    """The prerequisite matrix from the ids each tool-path lists; each must be in an earlier layer."""
    row = {tp.id: k for k, (_, tp) in enumerate(flat)}
    result = np.zeros((len(flat), len(flat)), dtype=bool)
    for k, (where, tp) in enumerate(flat):
        for i, pid in enumerate(tp.prerequisites or ()):
            at = f"{where}.prerequisites[{i}]"
            if pid not in row:
                raise InputError(source, at, "unknown tool-path id", pid)
            j = row[pid]
            if layer_of[j] >= layer_of[k]:
                rel = "the same" if layer_of[j] == layer_of[k] else "a later"
                raise InputError(
                    source,
                    at,
                    f"prerequisite is in {rel} layer (layer {layer_of[j]}, must be before {layer_of[k]})",
                    pid,
                )
            result[k, j] = True
    return result
