import json

import numpy as np
import pytest

from fpjax.instance import ToolPath, build_instance
from fpjax.instance_file import instance_to_json, load_instance, save_instance


def small_instance(**kw):
    layers = [
        [
            ToolPath("a", np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]])),
            ToolPath("b", np.array([[0.0, 0.5, 0], [0.3, 0.5, 0]])),
        ],
        [ToolPath("c", np.array([[0.1, -0.1, 0.01], [0.1, 0.1, 0.01]]), tow_width=0.05)],
    ]
    return build_instance("small", layers, **kw)


def test_padded_arrays_masks_and_static_sizes():
    inst = small_instance()
    assert (inst.n_paths, inst.max_waypoints, inst.layer_sizes, inst.n_layers) == (3, 3, (2, 1), 2)
    assert all(type(x) is int for x in (inst.n_paths, inst.max_waypoints, *inst.layer_sizes, *inst.layer_offsets))
    assert inst.waypoints.shape == (3, 3, 3) and inst.waypoint_mask.shape == (3, 3)
    assert inst.waypoint_mask.tolist() == [[True, True, True], [True, True, False], [True, True, False]]
    # Padding repeats the last waypoint, so it adds no length.
    np.testing.assert_array_equal(inst.waypoints[1, 2], [0.3, 0.5, 0.0])
    np.testing.assert_allclose(inst.lengths, [0.2, 0.3, 0.2])
    assert inst.layer.tolist() == [0, 0, 1]
    np.testing.assert_array_equal(inst.tow_widths, [0.0762, 0.0762, 0.05])
    assert inst.prerequisites.shape == (3, 3) and inst.prerequisites.dtype == bool
    assert inst.prerequisites[2].tolist() == [True, False, False]
    assert inst.normals is None
    assert inst.single_air_time(0.1, 10.0) == pytest.approx(2.0 + 3.0 + 2.0 + 30.0)


def test_arrays_are_read_only():
    inst = small_instance()
    with pytest.raises(ValueError):
        inst.waypoints[0, 0, 0] = 1.0


@pytest.mark.parametrize("part", ["dome_part", "curved_part"])
def test_round_trip_is_exact(part, request, tmp_path):
    inst, _ = request.getfixturevalue(part)
    path = tmp_path / "part.json"
    save_instance(inst, path)
    assert load_instance(path) == inst
    # Computed prerequisites are left out of the file, so that an edited part gets them recomputed.
    assert all(
        "prerequisites" not in tp for layer in json.loads(path.read_text())["layers"] for tp in layer["toolpaths"]
    )


def test_round_trip_with_explicit_prerequisites_and_options(tmp_path):
    layers = [
        [ToolPath("a", np.array([[0.0, 0, 0], [1.0, 0, 0]]), normals=np.array([[0, 0, 1.0], [0, 0.6, 0.8]]))],
        [
            ToolPath(
                "b", np.array([[5.0, 0, 0], [6.0, 0, 0]]), normals=np.array([[0, 0, 1.0]] * 2), prerequisites=("a",)
            ),
            ToolPath("c", np.array([[0.0, 0, 0], [0.0, 1, 0]]), normals=np.array([[0, 0, 1.0]] * 2), tow_width=0.1),
        ],
    ]
    inst = build_instance("x", layers, tow_width=0.05, environment=np.array([[1.0, 2, 3]]), time_step=0.5)
    # Given explicitly: b rests on a although they are 4 m apart; c, which touches a, has none.
    assert inst.prerequisites_given and inst.prerequisites[1, 0] and not inst.prerequisites[2, 0]
    path = tmp_path / "x.json"
    save_instance(inst, path)
    back = load_instance(path)
    assert back == inst
    assert back.time_step == 0.5 and back.environment.tolist() == [[1.0, 2.0, 3.0]]
    data = instance_to_json(back)
    assert (
        data["layers"][1]["toolpaths"][1]["prerequisites"] == []
        and "tow_width" not in data["layers"][0]["toolpaths"][0]
    )


def test_write_prerequisites_freezes_computed_ones(tmp_path):
    inst = small_instance()
    path = tmp_path / "s.json"
    save_instance(inst, path, write_prerequisites=True)
    back = load_instance(path)
    assert back.prerequisites_given and np.array_equal(back.prerequisites, inst.prerequisites)


def test_nearly_unit_normals_are_renormalised(tmp_path):
    # FORMATS.md's example normal [0.1, 0, 0.99] has length 0.995: accepted, stored as a unit vector.
    data = {
        "format": "fpjax-instance/1",
        "layers": [
            {"toolpaths": [{"id": "p", "waypoints": [[0, 0, 0], [1, 0, 0]], "normals": [[0, 0, 1], [0.1, 0.0, 0.99]]}]}
        ],
    }
    path = tmp_path / "n.json"
    path.write_text(json.dumps(data))
    inst = load_instance(path)
    np.testing.assert_allclose(np.linalg.norm(inst.normals, axis=-1), 1.0, atol=1e-15)
    assert inst.name == "n"  # no name in the file: its stem


def test_normals_from_a_mesh_when_the_file_has_none(tmp_path, dome_part):
    inst, mesh = dome_part
    data = instance_to_json(inst)
    for layer in data["layers"]:
        for tp in layer["toolpaths"]:
            del tp["normals"]
    path = tmp_path / "bare.json"
    path.write_text(json.dumps(data))
    assert load_instance(path).normals is None
    filled = load_instance(path, mesh=mesh)
    # Interpolated vertex normals of the 24 x 96 mesh are close to the exact radial ones: within 0.1 deg
    # inside, within 2 deg on the rim, whose vertices average only the faces above (half a 2.7 deg facet).
    angle = np.degrees(np.arccos(np.clip(np.sum(filled.normals * inst.normals, axis=-1), -1, 1)))
    rim = np.arange(inst.max_waypoints)[None, :] >= inst.n_waypoints[:, None] - 1  # the last one and its padding
    assert angle[~rim].max() < 0.1 and angle[rim].max() < 2.0


def test_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "keep.json"
    path.write_text("old")
    inst = small_instance()
    bad = instance_to_json(inst)
    bad["layers"][0]["toolpaths"][0]["waypoints"][0][0] = float("nan")  # cannot be written as JSON
    from fpjax.files import write_json_atomic

    with pytest.raises(ValueError):
        write_json_atomic(path, bad)
    assert path.read_text() == "old"
    assert [p.name for p in tmp_path.iterdir()] == ["keep.json"]  # no temporary file left behind
