"""Stage 2's settings in one frozen configuration (`PlannerConfig`): the bounds of MODEL.md, the step
solver's budgets, the batched whole-tool-path check's sampling and how bases are placed. Every field has
the default fpjax plans with; `Planner(..., config=PlannerConfig(...))` changes any of them."""

from __future__ import annotations

from dataclasses import dataclass, field

from fpjax.planning.candidates import PathCheckConfig
from fpjax.planning.problem import DEFAULT_LIMITS, Limits
from fpjax.planning.solver import SolverConfig
from fpjax.planning.steps import STEP_CONFIG


@dataclass(frozen=True)
class PlacementConfig:
    """Where a base stands for a tool-path (planning/base.py says how each setting is used)."""

    # Guesses
    stand_off: float = 0.9  # m: base centre to waypoint, in x y, of the guess straight out from the part
    reach_guess: tuple[float, ...] = (0.0, 0.2, 1.5, 0.0, 0.1, 0.0)  # rad: the arm bent over, roller down
    lean_deg: float = 40.0  # the second family of reaching guesses leans the roller this far from -n to -z
    ik_pitches: int = 19  # pitches sampled for the closed-form guesses of the serial search
    ik_guesses: int = 3  # closed-form guesses tried per base
    ik_margin_deg: float = 1.0  # the closed-form guesses keep this far inside the joint limits
    # The batched candidates (planning/candidates.py)
    local_steps: tuple[float, ...] = (0.1, 0.2, 0.35, 0.5)  # m: `local_bases` moves the base this far
    local_bearings_deg: tuple[float, ...] = (0.0, 60.0, -60.0, 120.0, -120.0, 180.0)  # from towards the path
    local_turn: float = 0.3  # rad: `local_bases` also turns the base this much towards the tool-path
    nearest_first: int = 8  # the batched candidates are checked this many at a time (ties together), least base
    # motion first, the next ones only when none of them lays the tool-path
    shorter: tuple[float, ...] = (0.2, 0.35, 0.5, 0.65, 0.8, 0.9)  # fractions of the chosen move tried first
    shifts: tuple[float, ...] = (0.1, -0.1, 0.2, -0.2)  # m: a base moved away from (+) the waypoint it fails
    far_scales: tuple[float, ...] = (1.3, 1.5)  # the ring again farther out (times the stand-off), when the
    far_bearings_deg: tuple[float, ...] = (0.0, 30.0, -30.0)  # nearer candidates lay no tool-path: 6 bases
    check_population: int = 64  # the CMA-ES over the base pose scored by the batched check
    check_generations: int = 6
    check_std: float = 0.15  # of the workspace's extent
    lead_penalty: float = 10.0  # fitness: base motion + this x the share of the waypoints not laid
    # The serial search (arms without the closed form, and the last resort)
    search_population: int = 48  # CMA-ES over base pose and joints at the first waypoint
    search_generations: int = 40
    search_std: float = 0.3  # of the box's extent
    penalty: float = 1e3  # on the squared constraint violations
    candidates: int = 3  # best distinct candidates polished per search run
    paths_per_base: int = 4  # first-waypoint solutions of one base whose whole tool-path is tried


DEFAULT_PLACEMENT = PlacementConfig()


@dataclass(frozen=True)
class PlannerConfig:
    """limits: MODEL.md's bounds; solver: the step solver's budgets and tolerances (planning/solver.py);
    check: the batched whole-tool-path check's sampling; placement: how bases are placed."""

    limits: Limits = DEFAULT_LIMITS
    solver: SolverConfig = STEP_CONFIG
    check: PathCheckConfig = field(default_factory=PathCheckConfig)
    placement: PlacementConfig = DEFAULT_PLACEMENT
