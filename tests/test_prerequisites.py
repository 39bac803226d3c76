import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fpjax.instance import ToolPath, build_instance
from tests import reference


def _line(a, b, n=3):
    return np.linspace(a, b, n)


def test_crossing_layers_hand_worked():
    # Layer 1: three parallel lines along x at y = 0, 0.1, 0.3. Layer 2: one line along y from y=-0.5
    # to y=0.05, 0.01 above: it crosses the first line, passes 0.05 from the second (below the tow
    # width 0.0762), and stays 0.25 away from the third.
    l1 = [_line([0, y, 0], [1, y, 0]) for y in (0.0, 0.1, 0.3)]
    l2 = [_line([0.5, -0.5, 0.01], [0.5, 0.05, 0.01])]
    inst = build_instance(
        "t", [[ToolPath(f"a{i}", w) for i, w in enumerate(l1)], [ToolPath("b0", l2[0])]], tow_width=0.0762
    )
    assert inst.prerequisites[3].tolist() == [True, True, False, False]
    assert not inst.prerequisites[:3].any()  # layer 1 has none, and nothing points at a later layer
    assert not inst.prerequisites_given


def test_tow_widths_of_both_paths_count():
    # 0.06 apart: below (0.0762 + 0.0762)/2 but not below (0.02 + 0.0762)/2 = 0.0481.
    a = ToolPath("a", _line([0, 0, 0], [1, 0, 0]))
    b_wide = ToolPath("b", _line([0, 0.06, 0], [1, 0.06, 0]))
    b_narrow = ToolPath("b", _line([0, 0.06, 0], [1, 0.06, 0]), tow_width=0.02)
    assert build_instance("t", [[a], [b_wide]]).prerequisites[1, 0]
    assert not build_instance("t", [[a], [b_narrow]]).prerequisites[1, 0]


layer_paths = st.lists(
    st.lists(st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 3), min_size=2, max_size=5), min_size=1, max_size=4
)


@settings(max_examples=40, deadline=None)
@given(st.lists(layer_paths, min_size=1, max_size=3), st.floats(0.05, 0.8))
def test_matches_brute_force(layers, width):
    arrays = [[np.array(p, dtype=float) for p in layer] for layer in layers]
    tps = [[ToolPath(f"L{z}-{i}", wp) for i, wp in enumerate(layer)] for z, layer in enumerate(arrays)]
    try:
        inst = build_instance("t", tps, tow_width=width)
    except ValueError:  # random points that all coincide make a zero-length path: not a case here
        return
    want = reference.prerequisites(arrays, [width] * inst.n_paths)
    got = {tuple(p) for p in np.argwhere(inst.prerequisites)}
    assert got == want


def test_large_instance_is_chunked_and_exact():
    # Enough pairs to cross the chunk size; compare with the brute force on a sample of pairs.
    rng = np.random.default_rng(1)
    layers = [[ToolPath(f"L{z}-{i}", rng.uniform(-1, 1, size=(6, 3))) for i in range(60)] for z in range(3)]
    inst = build_instance("t", layers, tow_width=0.3)
    flat = [tp.waypoints for layer in layers for tp in layer]
    for k, j in rng.integers(0, inst.n_paths, size=(200, 2)):
        want = inst.layer[j] < inst.layer[k] and reference.polyline_distance(flat[k], flat[j]) < 0.3
        assert inst.prerequisites[k, j] == want


@pytest.mark.parametrize("part", ["dome_part", "curved_part"])
def test_built_in_parts_match_brute_force(part, request):
    inst, _ = request.getfixturevalue(part)
    layers = [
        [inst.toolpath(k).waypoints for k in range(o, o + s)] for o, s in zip(inst.layer_offsets, inst.layer_sizes)
    ]
    assert {tuple(p) for p in np.argwhere(inst.prerequisites)} == reference.prerequisites(layers, inst.tow_widths)
