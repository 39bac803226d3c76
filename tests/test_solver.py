"""The augmented-Lagrangian solver against scipy's SLSQP on small problems; infeasibility reported."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.planning.solver import CONVERGED, MAX_ITERATIONS, SolverConfig, solve

PROBLEMS = {
    # name: (objective, inequality g <= 0, equality h = 0, x0, lower, upper)
    "disc and a line": (
        lambda x: (x[0] - 1) ** 2 + (x[1] - 2) ** 2 + 0.5 * x[2] ** 2,
        lambda x: jnp.array([x[0] ** 2 + x[1] ** 2 - 1.0]),
        lambda x: jnp.array([x[0] - x[2] - 0.1]),
        [0.0, 0.0, 0.0],
        -5.0,
        5.0,
    ),
    "active bound": (
        lambda x: (x[0] - 3) ** 2 + (x[1] + 1) ** 2 + x[0] * x[1],
        lambda x: jnp.array([x[0] + x[1] - 1.5, -x[0] * x[1] - 2.0]),
        lambda x: jnp.zeros(0),
        [0.5, 0.5],
        [-2.0, 0.0],
        [2.0, 2.0],
    ),
    "rosenbrock on a circle": (
        lambda x: 100 * (x[1] - x[0] ** 2) ** 2 + (1 - x[0]) ** 2,
        lambda x: jnp.zeros(0),
        lambda x: jnp.array([x[0] ** 2 + x[1] ** 2 - 1.5]),
        [0.8, 0.8],
        -2.0,
        2.0,
    ),
}


@pytest.mark.parametrize("name", sorted(PROBLEMS))
def test_same_optimum_as_slsqp(name):
    f, g, h, x0, lo, hi = PROBLEMS[name]
    x0 = np.array(x0)
    sol = jax.jit(lambda x: solve(lambda x, _: f(x), lambda x, _: g(x), lambda x, _: h(x), x, lo, hi))(x0)
    constraints = [{"type": "ineq", "fun": lambda x: -np.asarray(g(x))}]
    if np.asarray(h(x0)).size:
        constraints.append({"type": "eq", "fun": lambda x: np.asarray(h(x))})
    bounds = list(zip(np.broadcast_to(lo, x0.shape), np.broadcast_to(hi, x0.shape)))
    ref = minimize(lambda x: float(f(x)), x0, method="SLSQP", constraints=constraints, bounds=bounds, tol=1e-12)
    assert ref.success
    assert int(sol.status) == CONVERGED
    assert float(sol.violation) < 1e-8
    assert np.abs(np.asarray(sol.x) - ref.x).max() < 1e-5
    assert float(sol.objective) == pytest.approx(ref.fun, abs=1e-8)


def test_infeasible_problem_is_reported_not_hidden():
    sol = solve(
        lambda x, _: jnp.sum(x**2),
        lambda x, _: jnp.array([1.0 - x[0], x[0] - 0.5]),  # x >= 1 and x <= 0.5
        lambda x, _: jnp.zeros(0),
        jnp.array([0.0]),
        -3.0,
        3.0,
        config=SolverConfig(outer_iterations=12),
    )
    assert int(sol.status) == MAX_ITERATIONS
    assert float(sol.violation) == pytest.approx(0.25, abs=1e-3)  # the best compromise: x = 0.75
    assert int(sol.outer_iterations) == 12
