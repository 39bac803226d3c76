import json

import numpy as np
import trimesh

from fpjax.cli import main
from fpjax.instance_file import load_instance
from fpjax.parts import open_part
from fpjax.surfaces import dome


def test_info_dome_prints_layers(capsys):
    assert main(["info", "dome"]) == 0
    out = capsys.readouterr().out
    assert "dome: 80 tool-paths in 3 layers" in out
    for z, (n, wp) in enumerate([(29, 5), (25, 6), (26, 6)]):
        assert f"layer {z + 1}: {n} tool-paths, {wp} waypoints," in out
    assert "single-AIR time 1874.0 s at 0.1 m/s with transition 19.72 s (paper: 1964 s)" in out
    assert "prerequisites per tool-path (from geometry): mean 6.03, max 14" in out


def test_info_uses_the_given_speed_and_transition(capsys):
    assert main(["info", "curved", "--speed", "0.2", "--transition", "10"]) == 0
    out = capsys.readouterr().out
    assert "at 0.2 m/s with transition 10 s\n" in out
    total = float(out.split("total length ")[1].split(" m")[0])
    shown = float(out.split("single-AIR time ")[1].split(" s")[0])
    assert abs(shown - (total / 0.2 + 53 * 10)) < 0.1


def test_export_round_trip_and_mesh(tmp_path, capsys):
    part, stl = tmp_path / "dome.json", tmp_path / "dome.stl"
    assert main(["export", "dome", "-o", str(part), "--mesh", str(stl)]) == 0
    inst, mesh = dome()
    assert load_instance(part) == inst
    back = trimesh.load(stl, force="mesh")
    assert len(back.faces) == len(mesh.faces)
    # Fed back, the exported part gives the same summary as the built-in one (but for its origin).
    capsys.readouterr()
    main(["info", str(part)])
    from_file = capsys.readouterr().out.splitlines()
    main(["info", "dome"])
    built_in = capsys.readouterr().out.splitlines()
    assert from_file[1:5] == built_in[1:5]


def test_an_exported_part_names_its_mesh_and_brings_it_back(tmp_path, capsys):
    # Written beside the file by default, named relative to it: the folder can move.
    folder = tmp_path / "cell"
    folder.mkdir()
    assert main(["export", "dome", "-o", str(folder / "dome.json")]) == 0
    assert json.loads((folder / "dome.json").read_text())["mesh"] == "dome.stl"
    moved = tmp_path / "elsewhere"
    folder.rename(moved)
    part = open_part(str(moved / "dome.json"))
    assert part.mesh is not None and len(part.mesh.faces) == len(dome()[1].faces)
    np.testing.assert_allclose(part.mesh.vertices, dome()[1].vertices, atol=1e-6)  # STL stores float32
    assert main(["export", "dome", "-o", str(tmp_path / "bare.json"), "--no-mesh"]) == 0
    assert "mesh" not in json.loads((tmp_path / "bare.json").read_text())
    assert open_part(str(tmp_path / "bare.json")).mesh is None
    assert not (tmp_path / "bare.stl").exists()


def test_a_missing_or_bad_mesh_is_named_with_the_instance_file(tmp_path, capsys):
    assert main(["export", "dome", "-o", str(tmp_path / "dome.json")]) == 0
    (tmp_path / "dome.stl").unlink()
    assert main(["info", str(tmp_path / "dome.json")]) == 2
    err = capsys.readouterr().err
    assert err == f'fpjax: {tmp_path / "dome.json"}: mesh: no such file ({tmp_path / "dome.stl"}): "dome.stl"\n'
    doc = json.loads((tmp_path / "dome.json").read_text())
    doc["mesh"] = 3
    (tmp_path / "dome.json").write_text(json.dumps(doc))
    assert main(["info", str(tmp_path / "dome.json")]) == 2
    assert capsys.readouterr().err == (
        f"fpjax: {tmp_path / 'dome.json'}: mesh: expected the path of a mesh file (relative to this file): 3\n"
    )


def test_toolpaths_command(tmp_path, capsys):
    stl = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(0.6, 1.0, 0.1)).export(stl)
    out = tmp_path / "plate.json"
    assert main(["toolpaths", str(stl), "--angles", "0,90,45,-45", "--spacing", "0.08", "-o", str(out)]) == 0
    inst = load_instance(out)
    assert inst.layer_sizes == (14, 8, 15, 15) and inst.name == "plate"
    assert json.loads(out.read_text())["mesh"] == "plate.stl"  # the part's mesh travels with it
    assert len(open_part(str(out)).mesh.faces) == 12
    assert np.allclose(inst.normals[inst.waypoint_mask], [0, 0, 1])
    assert "plate: 52 tool-paths in 4 layers (instance file)" in capsys.readouterr().out


def test_errors_exit_2_and_keep_existing_files(tmp_path, capsys):
    out = tmp_path / "keep.json"
    out.write_text("precious")
    assert main(["toolpaths", str(tmp_path / "missing.stl"), "-o", str(out)]) == 2
    assert capsys.readouterr().err == f"fpjax: {tmp_path / 'missing.stl'}: no such file\n"
    garbage = tmp_path / "garbage.stl"
    garbage.write_text("solid nothing here\nendsolid\n")
    assert main(["toolpaths", str(garbage), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"fpjax: {garbage}: ") and err.count("\n") == 1
    assert out.read_text() == "precious"
