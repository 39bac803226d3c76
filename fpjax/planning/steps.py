"""The compiled kernel of Stage 2, built once per robot and scene and reused by every step: the
waypoints of one tool-path solved one after another from a pinned base (`_solve_waypoints`, a
while-loop over a padded tool-path; each waypoint starts from the last one's solution and measures
joint motion from it; it stops at the first waypoint it cannot solve). Both ways the planner uses it
run the same compiled code:

- `solve_step`: one start of one AIR's step (problem.py): the kernel with a count of one;
- `solve_path`: a whole tool-path in one call: the reachability check of a candidate base, and the plan
  of that tool-path when nothing else moves.
Tool-paths are padded to the instance's most waypoints and the count is an argument, so the kernel
compiles once (the curved panel's tool-paths have 2 to 17 waypoints: 16 compilations with a scan per
length; and one kernel for both uses, not two, halves what a first run compiles: about 12 s here).
Single starts, not vmapped ones: on a CPU a vmapped while-loop runs every lane to the slowest one's
iteration count (measured 5x slower per start), and a warm start rarely needs a second try.
"""

from __future__ import annotations

from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.planning.problem import N_BASE, N_JOINTS, StepParams, StepProblem, jit_with_fields, padded_rows
from fpjax.planning.solver import MAX_ITERATIONS, Solution, SolverConfig, solve

PREDICTOR_ITERATIONS = 3
PREDICTOR_STEP = 0.5  # rad or m: the longest predictor step


def predict(equality, x, lower, upper, params, iterations: int = PREDICTOR_ITERATIONS):
    """A few damped Gauss-Newton steps on h(x) = 0 over the free variables, each projected on the box: a
    warm start a waypoint away lands near the new waypoint's manifold, so the augmented Lagrangian
    starts almost feasible and needs one or two outer iterations instead of a dozen."""
    free = (upper > lower).astype(x.dtype)

    def gauss_newton(x):
        r = equality(x, params)
        J = jax.jacfwd(equality)(x, params) * free
        dx = -J.T @ jnp.linalg.solve(J @ J.T + 1e-10 * jnp.eye(r.shape[0]), r)
        dx = dx * jnp.minimum(1.0, PREDICTOR_STEP / (jnp.max(jnp.abs(dx)) + 1e-30))
        return jnp.clip(x + dx, lower, upper)

    for _ in range(iterations):  # unrolled: a fori_loop compiles 0.6 s faster but rounds differently
        x = gauss_newton(x)
    return x


def _solve_step(problem: StepProblem, config: SolverConfig, x0, lower, upper, params: StepParams):
    x0 = predict(problem.equality, jnp.clip(x0, lower, upper), lower, upper, params)
    return solve(problem.objective, problem.inequality, problem.equality, x0, lower, upper, params, config)


STEP_CONFIG = SolverConfig(outer_iterations=30, inner_iterations=40, gradient_tolerance=1e-9, step_tolerance=1e-8)
FEASIBLE = 1e-6  # largest violation a step may keep (m, or the sine of an angle): far inside every bound
FAR = 1e3  # m: where absent AIRs' spheres sit


class PathSolution(NamedTuple):
    x: jax.Array  # [M, n] each waypoint's solution (after the first failure: that failed solution)
    violation: jax.Array  # [M] each waypoint's largest violation (inf where it was not solved)


def _centers(problem: StepProblem, x, base_z):
    return problem.centers(x, base_z)


def _path_centers(problem: StepProblem, xs, base_z):
    return jax.vmap(lambda x: problem.centers(x, base_z))(xs)


class StepSolver:
    def __init__(self, problem: StepProblem, reach_count: int, config: SolverConfig = STEP_CONFIG):
        self.problem = problem
        self.reach_count = reach_count  # rows of StepParams.reach_targets: the instance's most waypoints
        self.config = config
        self._solve = jit_with_fields(problem, partial(_solve_waypoints, config=config))
        self.centers = jit_with_fields(problem, _centers)
        self._path_centers = jit_with_fields(problem, _path_centers)

    def _padded(self, arrays, m: int):
        rows = padded_rows(m, self.reach_count)
        return (jnp.asarray(np.asarray(a, np.float64).reshape(-1, 3)[rows]) for a in arrays)

    def path_centers(self, xs, base_z) -> np.ndarray:
        """[M, S, 3] m: the spheres' centres at each of M poses xs [M, 10] (padded to the instance's most
        waypoints, so one compilation serves every tool-path)."""
        xs = np.asarray(xs, np.float64)
        padded = jnp.asarray(xs[padded_rows(len(xs), self.reach_count)])
        return np.asarray(self._path_centers(padded, base_z))[: len(xs)]

    def solve_step(self, x0, lower, upper, params) -> Solution:
        """One start x0 at `params`' waypoint, joint motion measured from `params.q_prev`."""
        w, n, d = self._padded((params.waypoint, params.normal, params.direction), 1)
        return self._solve(x0, lower, upper, params, w, n, d, jnp.int32(1))[0]

    def solve_path(self, x0, lower, upper, params, waypoints, normals, directions) -> PathSolution:
        """Every waypoint of a tool-path (waypoints, normals, directions [M, 3]) from x0, the first one's
        joint motion measured from x0 (the first waypoint's own solution: it stays there)."""
        m = len(waypoints)
        w, n, d = self._padded((waypoints, normals, directions), m)
        x0 = jnp.asarray(x0)
        params = params._replace(q_prev=x0[N_BASE : N_BASE + N_JOINTS])
        _, xs, violation = self._solve(x0, lower, upper, params, w, n, d, jnp.int32(m))
        return PathSolution(xs[:m], violation[:m])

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


def _solve_waypoints(
    problem: StepProblem,
    x0,
    lower,
    upper,
    params: StepParams,
    waypoints,
    normals,
    directions,
    count,
    config: SolverConfig = STEP_CONFIG,
):
    """Waypoints 0 .. count-1 (waypoints, normals, directions [M, 3]) one after another: waypoint 0 from
    x0 with `params.q_prev`, each later one from the last solution and its joints; stops after the first
    waypoint whose violation exceeds FEASIBLE. Returns the last solved waypoint's Solution, and every
    waypoint's x [M, n] and violation [M] (PathSolution's)."""
    M = waypoints.shape[0]
    p0 = params._replace(waypoint=waypoints[0], normal=normals[0], direction=directions[0])
    g0, h0 = problem.inequality(x0, p0), problem.equality(x0, p0)
    inf = jnp.asarray(jnp.inf, x0.dtype)
    none = Solution(x0, problem.objective(x0, p0), g0, h0, inf, jnp.int32(MAX_ITERATIONS), jnp.int32(0), jnp.int32(0))

    def cond(c):
        j, _, failed, _, _, _ = c
        return (j < count) & ~failed

    def body(c):
        j, x, _, _, xs, violation = c
        q_prev = jnp.where(j == 0, params.q_prev, x[N_BASE : N_BASE + N_JOINTS])
        p = params._replace(waypoint=waypoints[j], normal=normals[j], direction=directions[j], q_prev=q_prev)
        sol = _solve_step(problem, config, x, lower, upper, p)
        failed = ~(sol.violation <= FEASIBLE)
        return j + 1, sol.x, failed, sol, xs.at[j].set(sol.x), violation.at[j].set(sol.violation)

    init = (jnp.int32(0), x0, jnp.asarray(False), none, jnp.zeros((M, x0.shape[0]), x0.dtype), jnp.full(M, inf))
    solved, x, _, last, xs, violation = jax.lax.while_loop(cond, body, init)
    xs = jnp.where((jnp.arange(M) < solved)[:, None], xs, x)  # unsolved waypoints keep the failed solution
    return last, xs, violation


def feasible(sol: Solution) -> bool:
    return bool(np.isfinite(float(sol.violation)) and float(sol.violation) <= FEASIBLE)
