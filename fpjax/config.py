"""Frozen, hashable configuration: the AIRs and each stage's settings."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

OBJECTIVES = ("makespan", "min_distance", "consecutive_distance", "reachability")
DEFAULT_SPEED = 0.1  # m/s (paper, Table 1)
DEFAULT_TRANSITION = 19.72  # s (paper, Case 2)


@dataclass(frozen=True)
class AIRSpec:
    """One AIR as Stage 1 sees it: speed v_i, transition time t_i^t, idle weight omega_i and its base."""

    name: str = "air1"
    speed: float = DEFAULT_SPEED
    transition_time: float = DEFAULT_TRANSITION
    idle_weight: float = 1.0
    mobile: bool = True
    position: tuple[float, float, float] | None = None  # fixed base: the centre of the base's top (beta_i)
    yaw: float = 0.0

    def __post_init__(self):
        if not self.mobile and self.position is None:
            raise ValueError(f"AIR {self.name}: a fixed base needs a position")


def facing_yaw(position, centre) -> float:
    """The yaw [rad] of a fixed base given none: turned from `position` (x, y, ...) towards `centre`
    (x, y; the arm's zero pose leans along the base's +x, so joint 1's range is then centred on the
    part); 0 for a mobile base (no position) or without a centre."""
    if position is None or centre is None:
        return 0.0
    return math.atan2(centre[1] - position[1], centre[0] - position[0])


def identical_airs(
    n: int,
    speed: float = DEFAULT_SPEED,
    transition_time: float = DEFAULT_TRANSITION,
    idle_weight: float = 1.0,
    positions=None,
    face=None,
) -> tuple[AIRSpec, ...]:
    """n identical AIRs named air1 .. airn; mobile, or fixed at `positions` (one [x, y, z] each), each
    turned towards `face` (x, y; yaw 0 without it)."""
    if positions is not None and len(positions) != n:
        raise ValueError(f"{len(positions)} base positions for {n} AIRs")
    return tuple(
        AIRSpec(
            name=f"air{i + 1}",
            speed=speed,
            transition_time=transition_time,
            idle_weight=idle_weight,
            mobile=positions is None,
            position=None if positions is None else tuple(float(c) for c in positions[i]),
            yaw=facing_yaw(None if positions is None else positions[i], face),
        )
        for i in range(n)
    )


@dataclass(frozen=True)
class Stage1Config:
    """NSGA-II settings for tool-path allocation. Rates are per child and generation."""

    objectives: tuple[str, ...] = ("makespan", "min_distance", "consecutive_distance")
    population: int = 200
    generations: int = 500
    seed: int = 0
    crossover_rate: float = 0.9  # pairs recombined by TCX (the rest are copied)
    swap_rate: float = 0.5  # a child gets one swap of two genes inside one layer
    count_rate: float = 0.5  # a child moves one tool-path's slot from one AIR to another in one layer
    chunk: int = 25  # generations per jitted lax.scan call (progress is shown between chunks)
    record_fronts: bool = False  # keep every generation's front (for IGD curves)
    record_capacity: int = 64  # the most front members recorded per generation
    precision: str = "float32"  # arithmetic of the search; the final front is re-evaluated in float64
    choose: str = "ideal"  # "ideal" or "within:X" (best min_distance within X % of the best makespan)

    def compiled(self) -> Stage1Config:
        """Only what the compiled functions depend on: runs differing in seed, budget, choice rule or
        what they record share one compilation."""
        return dataclasses.replace(
            self,
            seed=0,
            generations=0,
            choose="ideal",
            record_fronts=False,
            record_capacity=Stage1Config.record_capacity,
        )

    def __post_init__(self):
        unknown = [o for o in self.objectives if o not in OBJECTIVES]
        if unknown or not self.objectives or len(set(self.objectives)) != len(self.objectives):
            raise ValueError(
                f"objectives must be distinct names from {', '.join(OBJECTIVES)}; got {', '.join(self.objectives)}"
            )
        if self.population < 4 or self.population % 2:
            raise ValueError(f"population must be even and at least 4, got {self.population}")
        if self.generations < 0 or self.chunk < 1:
            raise ValueError("generations must be >= 0 and chunk >= 1")
        if self.precision not in ("float32", "float64"):
            raise ValueError(f"precision must be float32 or float64, got {self.precision}")
