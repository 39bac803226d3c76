"""Stage 1's search proven on instances small enough to enumerate: every chromosome's objectives by the
plain-Python reference (tests/reference_allocation.py), the true Pareto front from them, and the search's
front must be exactly that front (every point found, none off it)."""

import itertools

import numpy as np
import pytest

import fpjax.allocation  # noqa: F401  (float64 for the reported numbers)
from fpjax.allocation.indicators import nondominated
from fpjax.allocation.run import allocate
from fpjax.config import Stage1Config, identical_airs
from fpjax.instance import ToolPath, build_instance
from tests import reference_allocation as ref
from tests.instances import reference_objectives

OBJECTIVES = ("makespan", "min_distance", "consecutive_distance")


def tiny_instance():
    """Two layers over a 0.6 x 0.4 m patch: three parallel tool-paths of different lengths, then two
    across them (each resting on those it crosses); a time step of 0.5 s."""
    layer1 = [
        ToolPath(f"L1-P{i + 1}", np.array([[0.2 * i, 0.0, 0.0], [0.2 * i, 0.1 + 0.1 * i, 0.0], [0.2 * i, 0.4, 0.0]]))
        for i in range(3)
    ]
    layer2 = [
        ToolPath(f"L2-P{j + 1}", np.array([[-0.05, 0.1 + 0.2 * j, 0.01], [0.45, 0.1 + 0.2 * j, 0.01]]))
        for j in range(2)
    ]
    return build_instance("tiny", [layer1, layer2], time_step=0.5)


def chromosomes(layer_sizes, n_airs):
    """Every (perm, counts) of the two-part encoding: per layer a permutation and a split into n_airs."""
    offsets = np.cumsum([0, *layer_sizes])
    perms = [list(itertools.permutations(range(offsets[z], offsets[z + 1]))) for z in range(len(layer_sizes))]
    splits = [[c for c in itertools.product(range(size + 1), repeat=n_airs) if sum(c) == size] for size in layer_sizes]
    for perm in itertools.product(*perms):
        for split in itertools.product(*splits):
            yield [k for p in perm for k in p], [[split[z][i] for z in range(len(layer_sizes))] for i in range(n_airs)]


def true_front(instance, airs):
    """The distinct objective vectors (minimised: makespan, -min distance, consecutive) on the front of
    every chromosome, by the reference."""
    values = set()
    for perm, counts in chromosomes(instance.layer_sizes, len(airs)):
        v = reference_objectives(instance, airs, ref.decode(perm, counts, instance.layer_sizes), fixed=False)
        values.add((round(v["makespan"], 9), round(-v["min_distance"], 9), round(v["consecutive_distance"], 9)))
    points = np.array(sorted(values))
    return points[nondominated(points)]


@pytest.mark.parametrize("n_airs, count", [(2, 144), (3, 720)])
def test_the_search_finds_the_whole_front(n_airs, count):
    instance = tiny_instance()
    assert instance.prerequisites[3:, :3].any() and not instance.prerequisites[:3].any()
    assert sum(1 for _ in chromosomes(instance.layer_sizes, n_airs)) == count
    airs = identical_airs(n_airs, speed=0.1, transition_time=2.0)
    front = true_front(instance, airs)
    assert 2 <= len(front) <= 40  # a trade-off, not a single best
    result = allocate(instance, airs, Stage1Config(objectives=OBJECTIVES, population=60, generations=40, seed=0))
    found = np.array(
        sorted({tuple(round(v, 9) for v in (o["makespan"], -o["min_distance"], o["consecutive_distance"]))
                for o in (s.objectives for s in result.solutions)})
    )  # fmt: skip
    assert found.shape == front.shape, (found, front)
    np.testing.assert_allclose(found, front, rtol=1e-9, atol=1e-9)
