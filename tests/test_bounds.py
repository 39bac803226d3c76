import numpy as np
import pytest

from fpjax.allocation.bounds import chain_bound, makespan_lower_bound, work_bound
from fpjax.config import AIRSpec, identical_airs
from fpjax.instance import ToolPath, build_instance
from tests.instances import hand_instance


def test_work_bound_identical_airs(dome_part):
    inst, _ = dome_part
    airs = identical_airs(2, transition_time=19.72)
    assert work_bound(inst, airs) == pytest.approx(inst.single_air_time(0.1, 19.72) / 2)


def test_work_bound_for_different_airs_is_the_fractional_optimum():
    # Two 1 m tool-paths, no transitions, one AIR twice as fast: 2 m at 1 + 2 m/s takes 2/3 s.
    paths = [ToolPath(f"p{i}", np.array([[0.0, i, 0], [1.0, i, 0]])) for i in range(2)]
    inst = build_instance("two", [paths])
    airs = (AIRSpec("slow", speed=1.0, transition_time=0.0), AIRSpec("fast", speed=2.0, transition_time=0.0))
    assert work_bound(inst, airs) == pytest.approx(2.0 / 3.0)


def test_chain_bound_hand_worked():
    # C (1 m) rests on B (4 m): chain 5 m at 1 m/s, plus one transition of 1 s.
    inst = hand_instance()
    airs = (AIRSpec("a", speed=1.0, transition_time=1.0), AIRSpec("b", speed=1.0, transition_time=1.0))
    assert chain_bound(inst, airs) == pytest.approx(6.0)
    lb = makespan_lower_bound(inst, airs)
    assert lb == {"makespan": pytest.approx(6.0), "work": pytest.approx(4.5), "chain": pytest.approx(6.0)}
