import numpy as np
import trimesh

from fpjax.cli import main
from fpjax.instance_file import load_instance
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


def test_toolpaths_command(tmp_path, capsys):
    stl = tmp_path / "plate.stl"
    trimesh.creation.box(extents=(0.6, 1.0, 0.1)).export(stl)
    out = tmp_path / "plate.json"
    assert main(["toolpaths", str(stl), "--angles", "0,90,45,-45", "--spacing", "0.08", "-o", str(out)]) == 0
    inst = load_instance(out)
    assert inst.layer_sizes == (14, 8, 15, 15) and inst.name == "plate"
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
