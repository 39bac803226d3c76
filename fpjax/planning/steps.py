"""The compiled kernels of Stage 2, built once per robot and scene and reused by every step:

- `solve_step`: one start of one AIR's step (problem.py) through the augmented-Lagrangian solver;
- `solve_path`: every waypoint of one tool-path from a pinned base in one call (a lax.scan, each
  waypoint warm-started from the last): the reachability check of a candidate base, and the plan of
  that tool-path when nothing else moves. Tool-paths are padded to the instance's most waypoints, so it
  compiles once (the curved panel's tool-paths have 2 to 17 waypoints: 16 compilations before).
Single starts, not vmapped ones: on a CPU a vmapped while-loop runs every lane to the slowest one's
iteration count (measured 5x slower per start), and a warm start rarely needs a second try.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.planning.problem import N_BASE, N_JOINTS, StepParams, StepProblem
from fpjax.planning.solver import MAX_ITERATIONS, Solution, SolverConfig, solve

PREDICTOR_ITERATIONS = 3
PREDICTOR_STEP = 0.5  # rad or m: the longest predictor step


def predict(equality, x, lower, upper, params, iterations: int = PREDICTOR_ITERATIONS):
    """A few damped Gauss-Newton steps on h(x) = 0 over the free variables, each projected on the box: a
    warm start a waypoint away lands near the new waypoint's manifold, so the augmented Lagrangian
    starts almost feasible and needs one or two outer iterations instead of a dozen."""
    free = (upper > lower).astype(x.dtype)
    for _ in range(iterations):
        r = equality(x, params)
        J = jax.jacfwd(equality)(x, params) * free
        dx = -J.T @ jnp.linalg.solve(J @ J.T + 1e-10 * jnp.eye(r.shape[0]), r)
        dx = dx * jnp.minimum(1.0, PREDICTOR_STEP / (jnp.max(jnp.abs(dx)) + 1e-30))
        x = jnp.clip(x + dx, lower, upper)
    return x


def _solve_step(problem: StepProblem, config: SolverConfig, x0, lower, upper, params: StepParams):
    x0 = predict(problem.equality, jnp.clip(x0, lower, upper), lower, upper, params)
    return solve(problem.objective, problem.inequality, problem.equality, x0, lower, upper, params, config)


STEP_CONFIG = SolverConfig(outer_iterations=30, inner_iterations=40, gradient_tolerance=1e-9, step_tolerance=1e-8)
FEASIBLE = 1e-6  # largest violation a step may keep (m, or the sine of an angle): far inside every bound
FAR = 1e3  # m: where absent AIRs' spheres sit


class StepSolver:
    def __init__(self, problem: StepProblem, reach_count: int, config: SolverConfig = STEP_CONFIG):
        self.problem = problem
        self.reach_count = reach_count  # rows of StepParams.reach_targets: the instance's most waypoints
        self.config = config
        self.solve_step = jax.jit(partial(_solve_step, problem, config))
        self._solve_path = jax.jit(partial(_solve_path, problem, config))
        self.centers = jax.jit(problem.centers)

    def solve_path(self, x0, lower, upper, params, waypoints, normals, directions):
        """`_solve_path` on a tool-path padded to the instance's most waypoints by repeating its last one
        (solved again from its own solution, at once), so that one compilation serves every tool-path."""
        m = len(waypoints)
        pad = np.minimum(np.arange(max(self.reach_count, m)), m - 1)
        w, n, d = (jnp.asarray(np.asarray(a)[pad]) for a in (waypoints, normals, directions))
        return jax.tree.map(lambda a: a[:m], self._solve_path(x0, lower, upper, params, w, n, d))

    def params(
        self, waypoint, normal, direction, q_prev, base_prev, base_z, others, w_joint=1.0, w_base=0.0, reach=None
    ):
        """`reach`: (waypoints, normals, directions) [M, 3] of the tool-path whose base is being placed, or None."""
        radii = self.problem.robot.spheres.radii
        if reach is None:
            # rows switched off; a proper frame (centre 0, n = z, e = x) keeps their gradients finite
            targets, w_reach = np.tile(np.array([[0.0, 0, 0], [0, 0, 1], [1, 0, 0]]), (self.reach_count, 1, 1)), 0.0
        else:
            t = self.problem.reach_targets(*reach)
            targets, w_reach = t[np.minimum(np.arange(self.reach_count), len(t) - 1)], 1.0
        if others is None:
            others = np.full((0, 3), FAR)
        others = np.asarray(others, np.float64).reshape(-1, 3)
        return StepParams(
            jnp.asarray(waypoint, jnp.float64),
            jnp.asarray(normal, jnp.float64),
            jnp.asarray(direction, jnp.float64),
            jnp.asarray(q_prev, jnp.float64),
            jnp.asarray(base_prev, jnp.float64),
            jnp.asarray(base_z, jnp.float64),
            jnp.asarray(others),
            jnp.asarray(np.tile(radii, len(others) // max(len(radii), 1)) if len(others) else np.zeros(0)),
            jnp.asarray(w_joint, jnp.float64),
            jnp.asarray(w_base, jnp.float64),
            jnp.asarray(targets, jnp.float64),
            jnp.asarray(w_reach, jnp.float64),
        )


def _solve_path(
    problem: StepProblem, config: SolverConfig, x0, lower, upper, params: StepParams, waypoints, normals, directions
):
    """Solutions [M] along one tool-path (waypoints, normals, directions [M, 3]) from a pinned base; each
    waypoint starts from the previous one's solution and measures joint motion from it."""

    def step(carry, wnd):
        x, failed = carry
        w, n, d = wnd
        p = params._replace(waypoint=w, normal=n, direction=d, q_prev=x[N_BASE : N_BASE + N_JOINTS])

        def skip(x):  # a waypoint after a failed one: not worth solving, reported as failed too
            g, h = problem.inequality(x, p), problem.equality(x, p)
            zero = jnp.int32(0)
            return Solution(
                x, problem.objective(x, p), g, h, jnp.asarray(jnp.inf, x.dtype), jnp.int32(MAX_ITERATIONS), zero, zero
            )

        sol = jax.lax.cond(failed, skip, lambda x: _solve_step(problem, config, x, lower, upper, p), x)
        return (sol.x, failed | ~(sol.violation <= FEASIBLE)), sol

    _, sols = jax.lax.scan(step, (x0, jnp.asarray(False)), (waypoints, normals, directions))
    return sols


def feasible(sol: Solution) -> bool:
    return bool(np.isfinite(float(sol.violation)) and float(sol.violation) <= FEASIBLE)
