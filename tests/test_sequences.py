"""Sequences of tool-path ids to chromosomes and their objectives (fpjax.allocation.sequences)."""

import math

import numpy as np
import pytest

import fpjax.allocation  # noqa: F401  (turns on float64)
from fpjax.allocation.sequences import chromosome_of, objectives_of
from fpjax.config import identical_airs
from tests.instances import flat_panel, hand_airs, hand_instance, reference_objectives

ALL = ("makespan", "min_distance", "consecutive_distance")


def test_hand_worked_sequences():
    # The hand case of test_allocation_objectives: AIR 0 lays A then C, AIR 1 lays B; the second solution
    # gives everything to AIR 0 (A, B, then C: 1 + 1, 1 + 4, 1 + 1, no idling; one AIR: the bbox diagonal).
    inst = hand_instance()
    got = objectives_of(inst, hand_airs(), [[["A", "C"], ["B"]], [["B", "A", "C"], []]], ALL + ("reachability",))
    assert got[0]["makespan"] == 6.0
    assert got[0]["min_distance"] == pytest.approx(1.0, abs=1e-12)
    assert got[0]["consecutive_distance"] == pytest.approx(2.0, abs=1e-12)
    assert got[0]["reachability"] == pytest.approx(15.0 + math.sqrt(5), abs=1e-12)
    assert got[1]["makespan"] == 9.0
    assert got[1]["min_distance"] == pytest.approx(math.dist((0, -2, 0), (3, 2, 0)))


def test_chromosome_of_orders_each_layer_by_air():
    chrom = chromosome_of(hand_instance(), [["B", "C"], ["A"]])
    assert np.asarray(chrom.perm).tolist() == [1, 0, 2]  # layer 1: AIR 0's B, AIR 1's A; layer 2: C
    assert np.asarray(chrom.counts).tolist() == [[1, 1], [1, 0]]


def test_panel_sequences_match_the_reference():
    inst = flat_panel()
    airs = identical_airs(3, transition_time=5.0)
    rng = np.random.default_rng(0)
    solutions, indices = [], []
    for _ in range(3):
        seqs = [[] for _ in airs]
        for layer in inst.layers():
            for tp in rng.permutation([t.id for t in layer]):
                seqs[int(rng.integers(len(airs)))].append(str(tp))
        solutions.append(seqs)
        indices.append([[inst.ids.index(p) for p in s] for s in seqs])
    got = objectives_of(inst, airs, solutions, ALL)
    for g, seqs in zip(got, indices):
        want = reference_objectives(inst, airs, seqs, fixed=False)
        for name in ALL:
            assert g[name] == pytest.approx(want[name], rel=1e-9, abs=1e-9), name
