"""Lower bounds on the makespan (MODEL.md), printed beside every result."""

from __future__ import annotations

import numpy as np

from fpjax.config import AIRSpec
from fpjax.instance import Instance


def work_bound(instance: Instance, airs: tuple[AIRSpec, ...]) -> float:
    """The work shared perfectly, ignoring prerequisites: sum_k (l_k / v + t^t) / n for identical AIRs
    (the paper's ideal makespan). For AIRs that differ, the optimum of the fractional assignment (each
    tool-path split among AIRs, AIR i needing l_k / v_i + t_i^t for all of it): no schedule beats it."""
    cost = (
        instance.lengths[None, :] / np.array([a.speed for a in airs])[:, None]
        + np.array([a.transition_time for a in airs])[:, None]
    )  # [n, N]
    if np.allclose(cost, cost[:1]):
        return float(cost[0].sum() / len(airs))
    from scipy.optimize import linprog  # jax depends on scipy

    n, m = cost.shape
    # Variables: x[i, k] (fraction of k on i), then T. Minimise T.
    c = np.zeros(n * m + 1)
    c[-1] = 1.0
    a_ub = np.zeros((n, n * m + 1))
    for i in range(n):
        a_ub[i, i * m : (i + 1) * m] = cost[i]
        a_ub[i, -1] = -1.0
    a_eq = np.zeros((m, n * m + 1))
    for k in range(m):
        a_eq[k, k : n * m : m] = 1.0
    res = linprog(c, A_ub=a_ub, b_ub=np.zeros(n), A_eq=a_eq, b_eq=np.ones(m), bounds=[(0, None)] * (n * m + 1))
    if not res.success:
        raise RuntimeError(f"work bound LP failed: {res.message}")
    return float(res.x[-1])


def chain_bound(instance: Instance, airs: tuple[AIRSpec, ...]) -> float:
    """min_i t_i^t + the longest prerequisite chain of l_k / v_max: a tool-path starts after its
    prerequisites finish, and only the first transition cannot overlap waiting."""
    v_max = max(a.speed for a in airs)
    chain = np.zeros(instance.n_paths)
    for k in range(instance.n_paths):  # prerequisites point to earlier layers, stored earlier
        before = instance.prerequisites[k]
        chain[k] = instance.lengths[k] / v_max + (chain[before].max() if before.any() else 0.0)
    return float(min(a.transition_time for a in airs) + chain.max())


def makespan_lower_bound(instance: Instance, airs: tuple[AIRSpec, ...]) -> dict[str, float]:
    work, chain = work_bound(instance, airs), chain_bound(instance, airs)
    return {"makespan": max(work, chain), "work": work, "chain": chain}
