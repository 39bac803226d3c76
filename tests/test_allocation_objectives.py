"""Schedule and objectives against the independent plain-Python reference (tests/reference_allocation)."""

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import fpjax.allocation  # noqa: F401  (turns on float64)
from fpjax.allocation.chromosome import Chromosome, random_chromosome
from fpjax.allocation.objectives import end_effector_positions, objective_values
from fpjax.allocation.problem import build_problem
from fpjax.allocation.schedule import schedule
from fpjax.config import AIRSpec, identical_airs
from fpjax.instance import ToolPath, build_instance
from tests import reference_allocation as ref
from tests.instances import flat_panel, hand_airs, hand_instance, reference_objectives

ALL = ("makespan", "min_distance", "consecutive_distance")
ALL_FIXED = ALL + ("reachability",)


# Jitted, as Stage 1 computes them: one program per problem's shapes, where calling them op by op
# compiled over a hundred small ones.
jitted_values = jax.jit(objective_values, static_argnames="names")


def values(problem, perm, counts, names):
    chrom = Chromosome(jnp.asarray(perm, jnp.int32), jnp.asarray(counts, jnp.int32))
    return {k: float(v) for k, v in jitted_values(problem, chrom, tuple(names)).items()}


def test_hand_worked_two_airs_three_toolpaths():
    # AIR 0 lays A then C, AIR 1 lays B. A: start 1 (one transition), finish 2. B: 1 to 5. C is ready at
    # 3 but must wait for B: start 5 (idle 2), finish 6. Makespan 6 = (1 + 1) + (1 + 1) + 2 idle.
    problem = build_problem(hand_instance(), hand_airs(), dtype=jnp.float64)
    chrom = Chromosome(jnp.array([0, 1, 2], jnp.int32), jnp.array([[1, 1], [1, 0]], jnp.int32))
    sched = jax.jit(schedule)(problem, chrom)  # one program (as the search runs it), not each operation
    assert sched.start.tolist() == [1.0, 1.0, 5.0]
    assert sched.finish.tolist() == [2.0, 5.0, 6.0]
    assert sched.idle.tolist() == [0.0, 0.0, 2.0]
    assert sched.completion.tolist() == [6.0, 5.0]
    got = values(problem, [0, 1, 2], [[1, 1], [1, 0]], ALL_FIXED)
    # Positions at tau = 0..6: AIR 0 (0,0) (0,0) (1,0) (2,0) (2,0) (2,0) (2,1); AIR 1 (3,2) (3,2) (3,1)
    # (3,0) (3,-1) (3,-2), then retreated. Closest at tau = 3: 1 m. Hausdorff(A, C) = 2 (from (0,0,0)).
    assert got["makespan"] == 6.0
    assert got["min_distance"] == pytest.approx(1.0, abs=1e-12)
    assert got["consecutive_distance"] == pytest.approx(2.0, abs=1e-12)
    # Reachability: AIR 0 to (0,0,0): 0+0+1+2+2+2+sqrt(5); AIR 1 to (3,0,0): 2+2+1+0+1+2.
    assert got["reachability"] == pytest.approx(7.0 + math.sqrt(5) + 8.0, abs=1e-12)
    pos, active = jax.jit(end_effector_positions)(problem, chrom, sched)
    np.testing.assert_allclose(pos[0, :7, :2], [[0, 0], [0, 0], [1, 0], [2, 0], [2, 0], [2, 0], [2, 1]], atol=1e-12)
    assert active[1, :7].tolist() == [True] * 6 + [False]


def test_idle_weight_counts_idling():
    problem = build_problem(hand_instance(), hand_airs(weight0=2.0), dtype=jnp.float64)
    assert values(problem, [0, 1, 2], [[1, 1], [1, 0]], ("makespan",))["makespan"] == 8.0  # 4 + 2 * 2


def test_one_air_doing_everything_gets_the_bbox_diagonal():
    problem = build_problem(hand_instance(), hand_airs(), dtype=jnp.float64)
    got = values(problem, [0, 1, 2], [[2, 1], [0, 0]], ALL)
    assert got["min_distance"] == pytest.approx(math.dist((0, -2, 0), (3, 2, 0)))


CASES = [("dome", 2), ("dome", 3), ("panel", 2), ("panel", 4), ("panel", 6)]


@pytest.fixture(scope="module")
def instances(dome_part):
    return {"dome": dome_part[0], "panel": flat_panel()}


@pytest.mark.parametrize("name, n_airs", CASES)
def test_random_chromosomes_match_reference(instances, name, n_airs):
    inst = instances[name]
    fixed = n_airs == 2 and name == "panel"
    if fixed:
        airs = identical_airs(n_airs, transition_time=7.0, positions=[(-1.0, 0.0, 0.0), (1.0, 0.5, 0.0)])
    else:
        airs = tuple(
            AIRSpec(f"a{i}", speed=0.1 + 0.02 * i, transition_time=15.0 + 3 * i, idle_weight=1.0 + 0.5 * i)
            for i in range(n_airs)
        )
    names = ALL_FIXED if fixed else ALL
    problem = build_problem(inst, airs, dtype=jnp.float64)
    keys = jax.random.split(jax.random.key(n_airs), 6)
    evaluate = jax.jit(jax.vmap(lambda c: objective_values(problem, c, names)))
    pop = jax.vmap(lambda k, b: random_chromosome(k, inst.layer_sizes, n_airs, b))(keys, jnp.arange(6) % 2 == 0)
    got = jax.device_get(evaluate(pop))
    for p in range(6):
        seqs = ref.decode(np.asarray(pop.perm[p]).tolist(), np.asarray(pop.counts[p]).tolist(), inst.layer_sizes)
        want = reference_objectives(inst, airs, seqs, fixed)
        for k in names:
            assert got[k][p] == pytest.approx(want[k], rel=1e-9, abs=1e-9), (k, p)


def test_min_distance_at_the_second_last_finish():
    # a0 (1 m/s) lays P from (0,0,0) to (4,0,0) during t in [1, 5]; a1 (0.1 m/s) lays Q from (6,0,0)
    # towards (6,2,0) during [1, 21]. Their distance^2 (7 - t)^2 + 0.01 (t - 1)^2 falls until a0 finishes
    # at t = 5 (the second-last finish; a0 then retreats): f_d = sqrt(4 + 0.16). The walk stops at the
    # second-last finish; with chunks of one block (2 samples) an end one chunk short would miss t = 5.
    p = ToolPath("P", np.array([[0.0, 0, 0], [2.0, 0, 0], [4.0, 0, 0]]), prerequisites=())
    q = ToolPath("Q", np.array([[6.0, 0, 0], [6.0, 1, 0], [6.0, 2, 0]]), prerequisites=())
    inst = build_instance("approach", [[p, q]], time_step=1.0)
    airs = (AIRSpec("a0", speed=1.0, transition_time=1.0), AIRSpec("a1", speed=0.1, transition_time=1.0))
    problem = build_problem(inst, airs, dtype=jnp.float64)
    assert problem.block == 2  # t^t + the shortest laying over the fastest speed: 1 + 2 / 1 = 3 s
    for prob in (problem, dataclasses.replace(problem, chunk_blocks=1)):
        got = values(prob, [0, 1], [[1], [1]], ALL)
        assert got["min_distance"] == pytest.approx(math.sqrt(4.16), abs=1e-12)
        assert got["makespan"] == pytest.approx(21.0)
    want = reference_objectives(inst, airs, [[0], [1]], False)
    assert want["min_distance"] == pytest.approx(math.sqrt(4.16), abs=1e-12)
