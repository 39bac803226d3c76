"""The issue's bar on the paper's parts: with 2 AIRs, 5 seeds out of 5 reach work / n within 0.5 %, and
the front spans the trade-off. Five runs per part, default settings (on a CPU one after another, each with
the program a single run compiles: the quick case studies' searches read it back)."""

import numpy as np
import pytest

import fpjax.allocation  # noqa: F401
from fpjax.allocation.bounds import makespan_lower_bound
from fpjax.allocation.problem import build_problem
from fpjax.allocation.run import run_nsga2
from fpjax.config import Stage1Config, identical_airs
from fpjax.surfaces import PAPER_PARTS


# Each on the worker of the quick case study that reads its compiled search back (run at the same time on
# two workers, both would compile it).
@pytest.mark.parametrize(
    "name",
    [
        pytest.param("dome", marks=pytest.mark.xdist_group("patch_plan")),
        pytest.param("curved", marks=pytest.mark.xdist_group("curved_search")),
    ],
)
def test_five_seeds_reach_the_bound(name):
    paper = PAPER_PARTS[name]
    instance, _ = paper.build()
    airs = identical_airs(2, transition_time=paper.transition_time)
    config = Stage1Config()  # population 200, 500 generations
    state, _, _ = run_nsga2(build_problem(instance, airs), config, seeds=(0, 1, 2, 3, 4))
    bound = makespan_lower_bound(instance, airs)["makespan"]
    assert bound == pytest.approx(instance.single_air_time(0.1, paper.transition_time) / 2)
    objectives, rank = np.asarray(state.objectives, dtype=np.float64), np.asarray(state.rank)
    for run in range(5):
        front = objectives[run][rank[run] == 0]  # minimised: makespan, -min_distance, consecutive
        best_t = front[:, 0].min()
        assert best_t <= bound * 1.005, (name, run, best_t, bound)
        tight = front[np.lexsort((front[:, 2], front[:, 1], front[:, 0]))[0]]  # best makespan, widest, closest
        closest = front[np.argmin(front[:, 2])]
        # Table 2's shape: no solution is best in every objective (the best consecutive distance is
        # another solution, bought with a longer makespan), and the front reaches well past the best
        # makespan. (The best makespan may come with the best min distance: the boustrophedon seeds
        # often do, and dominate the long-makespan end of the dome's front, which spans 5 % of it.)
        assert closest[2] < tight[2] and closest[0] > best_t, (name, run, closest, tight)
        assert front[:, 0].max() > 1.03 * best_t, (name, run)
