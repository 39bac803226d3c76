"""Every bad input gets one line naming the file, the key path (0-based) and the bad value."""

import copy
import json
import subprocess
import sys

import pytest

from fpjax.errors import InputError
from fpjax.instance_file import load_instance


def valid_document():
    """Two layers of four straight tool-paths, 4 waypoints each, crossing each other."""
    layers = []
    for z in range(2):
        paths = []
        for i in range(4):
            c = 0.1 * i
            wps = [[c, 0.1 * m, 0.0] for m in range(4)] if z == 0 else [[0.1 * m, c, 0.01] for m in range(4)]
            paths.append({"id": f"L{z + 1}-P{i + 1}", "waypoints": wps, "normals": [[0.0, 0.0, 1.0]] * 4})
        layers.append({"toolpaths": paths})
    return {"format": "fpjax-instance/1", "name": "grid", "tow_width": 0.0762, "layers": layers}


def error_of(tmp_path, doc, raw=None):
    path = tmp_path / "part.json"
    path.write_text(raw if raw is not None else json.dumps(doc))
    with pytest.raises(InputError) as info:
        load_instance(path)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{path}: ")
    return message[len(f"{path}: ") :]


def edited(edit):
    doc = copy.deepcopy(valid_document())
    edit(doc)
    return doc


def test_the_valid_document_loads(tmp_path):
    path = tmp_path / "ok.json"
    path.write_text(json.dumps(valid_document()))
    inst = load_instance(path)
    assert inst.layer_sizes == (4, 4) and inst.prerequisites[4:, :4].all()


CASES = {
    "missing top-level key": (
        lambda d: d.pop("layers"),
        "top level: missing key 'layers'",
    ),
    "missing tool-path key": (
        lambda d: d["layers"][1]["toolpaths"][2].pop("waypoints"),
        "layers[1].toolpaths[2]: missing key 'waypoints'",
    ),
    "unknown key": (
        lambda d: d["layers"][0]["toolpaths"][1].update(colour="red"),
        "layers[0].toolpaths[1].colour: unknown key (known: id, normals, prerequisites, tow_width, waypoints)",
    ),
    "unknown top-level key": (
        lambda d: d.update(units="mm"),
        "units: unknown key (known: environment, format, layers, mesh, name, time_step, tow_width)",
    ),
    "unknown format": (
        lambda d: d.update(format="fpjax-plan/1"),
        "format: unknown format (expected 'fpjax-instance/1'): \"fpjax-plan/1\"",
    ),
    "unknown version": (
        lambda d: d.update(format="fpjax-instance/2"),
        "format: unknown version '2' of fpjax-instance (this fpjax reads 'fpjax-instance/1'): \"fpjax-instance/2\"",
    ),
    "non-finite coordinate": (
        lambda d: d["layers"][1]["toolpaths"][3]["waypoints"][2].__setitem__(1, float("nan")),
        "layers[1].toolpaths[3].waypoints[2]: non-finite coordinate: [0.2, NaN, 0.01]",
    ),
    "infinite coordinate": (
        lambda d: d["layers"][0]["toolpaths"][0]["waypoints"][3].__setitem__(2, float("inf")),
        "layers[0].toolpaths[0].waypoints[3]: non-finite coordinate: [0.0, 0.30000000000000004, Infinity]",
    ),
    "fewer than 2 waypoints": (
        lambda d: d["layers"][0]["toolpaths"][2].update(waypoints=[[0.2, 0.0, 0.0]], normals=[[0, 0, 1]]),
        "layers[0].toolpaths[2].waypoints: a tool-path needs at least 2 waypoints, got 1: [[0.2, 0.0, 0.0]]",
    ),
    "zero normal": (
        lambda d: d["layers"][1]["toolpaths"][0]["normals"].__setitem__(1, [0, 0, 0]),
        "layers[1].toolpaths[0].normals[1]: zero normal: [0.0, 0.0, 0.0]",
    ),
    "non-unit normal": (
        lambda d: d["layers"][1]["toolpaths"][0]["normals"].__setitem__(3, [0, 0, 2]),
        "layers[1].toolpaths[0].normals[3]: normal is not a unit vector (length 2): [0.0, 0.0, 2.0]",
    ),
    "normals count": (
        lambda d: d["layers"][0]["toolpaths"][1]["normals"].pop(),
        "layers[0].toolpaths[1].normals: 3 normals for 4 waypoints: 3",
    ),
    "normals on some tool-paths only": (
        lambda d: d["layers"][1]["toolpaths"][1].pop("normals"),
        "layers[1].toolpaths[1]: missing key 'normals' (other tool-paths have them: give all or none)",
    ),
    "duplicate id": (
        lambda d: d["layers"][1]["toolpaths"][3].update(id="L1-P2"),
        'layers[1].toolpaths[3].id: duplicate id (first at layers[0].toolpaths[1]): "L1-P2"',
    ),
    "prerequisite to an unknown id": (
        lambda d: d["layers"][1]["toolpaths"][0].update(prerequisites=["L1-P1", "L1-P9"]),
        'layers[1].toolpaths[0].prerequisites[1]: unknown tool-path id: "L1-P9"',
    ),
    "prerequisite in the same layer": (
        lambda d: d["layers"][1]["toolpaths"][0].update(prerequisites=["L2-P2"]),
        'layers[1].toolpaths[0].prerequisites[0]: prerequisite is in the same layer (layer 1, must be before 1): "L2-P2"',
    ),
    "prerequisite in a later layer": (
        lambda d: d["layers"][0]["toolpaths"][3].update(prerequisites=["L2-P1"]),
        'layers[0].toolpaths[3].prerequisites[0]: prerequisite is in a later layer (layer 1, must be before 0): "L2-P1"',
    ),
    "waypoint of two numbers": (
        lambda d: d["layers"][0]["toolpaths"][0]["waypoints"].__setitem__(1, [0.0, 0.1]),
        "layers[0].toolpaths[0].waypoints[1]: expected [x, y, z] numbers: [0.0, 0.1]",
    ),
    "negative tow width": (
        lambda d: d["layers"][0]["toolpaths"][0].update(tow_width=-0.01),
        "layers[0].toolpaths[0].tow_width: must be a positive number: -0.01",
    ),
    "empty layer": (
        lambda d: d["layers"][1].update(toolpaths=[]),
        "layers[1].toolpaths: a layer needs at least one tool-path: []",
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_bad_input_message(case, tmp_path):
    edit, message = CASES[case]
    assert error_of(tmp_path, edited(edit)) == message


def test_invalid_json(tmp_path):
    assert error_of(tmp_path, None, raw='{"format": "fpjax-instance/1",\n "layers": [}') == (
        "invalid JSON at line 2 column 13: Expecting value"
    )


def test_missing_file(tmp_path):
    with pytest.raises(InputError, match=r"nope\.json: no such file"):
        load_instance(tmp_path / "nope.json")


def test_cli_prints_one_line_and_exits_2(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(edited(CASES["non-finite coordinate"][0])))
    done = subprocess.run([sys.executable, "-m", "fpjax.cli", "info", str(path)], capture_output=True, text=True)
    assert done.returncode == 2
    assert done.stdout == ""
    assert (
        done.stderr == f"fpjax: {path}: layers[1].toolpaths[3].waypoints[2]: non-finite coordinate: [0.2, NaN, 0.01]\n"
    )
