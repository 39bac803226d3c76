import math

import numpy as np
import pytest

from fpjax.allocation.indicators import hypervolume, igd, nondominated, normalised_hypervolume
from fpjax.allocation.select import best_distance_within, choose, nearest_to_ideal


def test_igd_eq25_hand_worked():
    # PF* = {(0, 1), (1, 0)} (so no scaling), PF = {(0, 1)}: distances 0 and sqrt(2);
    # IGD = sqrt(0 + 2) / 2 (the square root over the sum, as Eq. 25 writes it).
    assert igd(np.array([[0.0, 1.0]]), np.array([[0.0, 1.0], [1.0, 0.0]])) == pytest.approx(math.sqrt(2) / 2)
    assert igd(np.array([[0.0, 1.0], [1.0, 0.0]]), np.array([[0.0, 1.0], [1.0, 0.0]])) == 0.0


def test_igd_normalises_by_the_reference_range():
    ref = np.array([[0.0, 10.0], [100.0, 0.0]])
    front = np.array([[50.0, 5.0]])
    # Scaled: PF* = (0, 1), (1, 0); PF = (0.5, 0.5): both at squared distance 0.5.
    assert igd(front, ref) == pytest.approx(math.sqrt(1.0) / 2)


def test_hypervolume_known_values():
    assert hypervolume(np.array([[1.0, 2.0], [2.0, 1.0]]), np.array([3.0, 3.0])) == pytest.approx(3.0)
    # 3-D: one box 2 x 3 x 4, then a second point adds 1 x 1 x 4 - overlap.
    assert hypervolume(np.array([[0.0, 0.0, 0.0]]), np.array([2.0, 3.0, 4.0])) == pytest.approx(24.0)
    two = np.array([[1.0, 1.0, 1.0], [0.0, 2.0, 2.0]])
    # Union of [1,3]x[1,3]x[1,3] (8) and [0,3]x[2,3]x[2,3] (3), overlap [1,3]x[2,3]x[2,3] (2): 9.
    assert hypervolume(two, np.array([3.0, 3.0, 3.0])) == pytest.approx(9.0)
    assert hypervolume(np.array([[4.0, 0.0]]), np.array([3.0, 3.0])) == 0.0  # beyond the reference point


def test_normalised_hypervolume():
    front = np.array([[10.0, 0.0], [0.0, 10.0]])
    # Scaled to (1, 0), (0, 1) with the reference point (1.1, 1.1): 2 * 0.1 * 1.1 - 0.1 * 0.1 = 0.21.
    assert normalised_hypervolume(front, np.zeros(2), np.full(2, 10.0)) == pytest.approx(0.21)


def test_nondominated():
    pts = np.array([[1.0, 1.0], [0.0, 2.0], [2.0, 2.0], [1.0, 1.0]])
    assert nondominated(pts).tolist() == [True, True, False, True]


def test_choosing():
    # Minimised (makespan, -min_distance): scaled, (0, 1), (0.5, 0.2), (1, 0): the middle one is nearest.
    f = np.array([[100.0, -0.1], [110.0, -0.42], [120.0, -0.5]])
    assert nearest_to_ideal(f) == 1
    assert best_distance_within(f[:, 0], -f[:, 1], 10.0) == 1
    assert best_distance_within(f[:, 0], -f[:, 1], 25.0) == 2
    assert best_distance_within(f[:, 0], -f[:, 1], 0.0) == 0
    names = ("makespan", "min_distance")
    assert choose("within:10", names, {"makespan": f[:, 0], "min_distance": -f[:, 1]}, f) == 1
    with pytest.raises(ValueError, match="unknown choice rule"):
        choose("best", names, {}, f)
