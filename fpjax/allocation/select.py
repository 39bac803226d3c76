"""Choosing one solution from a front."""

from __future__ import annotations

import numpy as np


def nearest_to_ideal(objectives: np.ndarray) -> int:
    """The solution nearest the ideal point after scaling each (minimised) objective to [0, 1] over the
    front; the default choice."""
    f = np.asarray(objectives, dtype=np.float64)
    lo, hi = f.min(axis=0), f.max(axis=0)
    scaled = (f - lo) / np.where(hi > lo, hi - lo, 1.0)
    return int(np.argmin(np.linalg.norm(scaled, axis=1)))


def best_distance_within(makespan: np.ndarray, min_distance: np.ndarray, percent: float) -> int:
    """The largest min_distance among solutions within `percent` % of the best makespan (ties: the
    shorter makespan)."""
    makespan, min_distance = np.asarray(makespan), np.asarray(min_distance)
    ok = makespan <= makespan.min() * (1.0 + percent / 100.0)
    idx = np.flatnonzero(ok)
    return int(idx[np.lexsort((makespan[idx], -min_distance[idx]))[0]])


def choose(rule: str, names: tuple[str, ...], values: dict[str, np.ndarray], minimised: np.ndarray) -> int:
    """`rule` is "ideal" or "within:X" (X percent; needs makespan and min_distance)."""
    if rule == "ideal":
        return nearest_to_ideal(minimised)
    if rule.startswith("within:"):
        if "makespan" not in names or "min_distance" not in names:
            raise ValueError("the rule within:X needs the objectives makespan and min_distance")
        return best_distance_within(values["makespan"], values["min_distance"], float(rule.split(":", 1)[1]))
    raise ValueError(f"unknown choice rule {rule!r}: use ideal or within:X")
