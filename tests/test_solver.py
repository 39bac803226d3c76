"""The augmented-Lagrangian solver against scipy's SLSQP on small problems; infeasibility reported."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.optimize import minimize

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.planning import solver as al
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
    # The violation stops falling after the first outer iteration; the stall exit ends the start
    # `stall_iterations` (4) iterations later instead of spending the whole budget of 12.
    assert int(sol.outer_iterations) == 5


def test_init_and_step_run_by_hand_are_the_solver():
    # The outer loop as pure functions over a named state: init, then step while running, run one jitted
    # outer iteration at a time from Python, ends where `solve` ends, bit for bit; each step's state holds
    # the multipliers and penalty of the update rules (lam_g >= 0, mu grown by 10 while the violation
    # falls by less than 75 %).
    f, g, h, x0, lo, hi = PROBLEMS["disc and a line"]
    problem = al.Problem(lambda x, _: f(x), lambda x, _: g(x), lambda x, _: h(x))
    x0, lower, upper = (jnp.broadcast_to(jnp.asarray(a, jnp.float64), (3,)) for a in (x0, lo, hi))
    whole = jax.jit(lambda x: solve(*problem, x, lower, upper))(x0)
    step = jax.jit(lambda state: al.step(state, problem, lower, upper))
    state = al.init(problem, x0, lower, upper)
    assert isinstance(state, al.ALState) and int(state.iteration) == 0 and float(state.step) == np.inf
    mus = [float(state.mu)]
    while bool(al.running(state)):
        before = state
        state = step(state)
        grown = float(state.violation) > 0.25 * float(before.violation)
        assert float(state.mu) == (min(10 * float(before.mu), 1e12) if grown else float(before.mu))
        assert np.all(np.asarray(state.lam_g) >= 0.0)
        mus.append(float(state.mu))
    by_hand = al.solution(state, problem)
    assert int(by_hand.outer_iterations) == int(whole.outer_iterations) == len(mus) - 1 > 1
    for a, b in zip(by_hand, whole):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert int(by_hand.status) == CONVERGED


def test_ik_to_fk_targets_succeeds_99_percent_with_multistart():
    """Full roller pose (P^COM, approach, roller axis) of FK of 200 random configurations of the built-in
    arm; starts: zero, then up to 15 random ones, in turn until one converges (what the planner does)."""
    from fpjax.kinematics.fk import roller_frame
    from fpjax.kinematics.robots import load_robot

    robot = load_robot()
    chain = robot.chain

    def pose_error(q, T):
        R = roller_frame(chain, q)
        return jnp.concatenate([R[:3, 3] - T[:3, 3], R[:3, 2] - T[:3, 2], R[:3, 1] - T[:3, 1]])

    config = SolverConfig(outer_iterations=30, inner_iterations=40, gradient_tolerance=1e-10, step_tolerance=1e-9)
    ik = jax.jit(
        lambda q0, T: solve(
            lambda q, _: 0.0 * q[0], lambda q, _: jnp.zeros(0), pose_error, q0, robot.lower, robot.upper, T, config
        )
    )
    rng = np.random.default_rng(0)
    targets = np.asarray(jax.vmap(lambda q: roller_frame(chain, q))(rng.uniform(robot.lower, robot.upper, (200, 6))))
    solved = 0
    for i, T in enumerate(targets):
        starts = np.random.default_rng(1000 + i)
        for s in range(16):
            q0 = np.zeros(6) if s == 0 else starts.uniform(robot.lower, robot.upper)
            sol = ik(q0, T)
            if float(sol.violation) <= 1e-8:
                R = np.asarray(roller_frame(chain, sol.x))
                assert np.abs(R[:3, 3] - T[:3, 3]).max() <= 1e-8  # the solution really reaches the target
                solved += 1
                break
    assert solved / len(targets) >= 0.99
