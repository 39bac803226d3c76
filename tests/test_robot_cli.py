"""`fpjax robot`: the printed chain, the PNG, and one-line errors."""

import matplotlib.image

from fpjax.cli import main


def test_robot_prints_chain_and_writes_png(tmp_path, capsys):
    png = tmp_path / "arm.png"
    assert main(["robot", "-o", str(png)]) == 0
    out = capsys.readouterr().out
    assert "fpjax-6dof" in out and "6 joints, 9 links from 'base_top' to 'roller'" in out
    assert "joint_3        revolute   link_2 -> link_3         0 0 0.7" in out
    assert "-105 .. +105 deg" in out and "-102 .. +102 deg" in out
    assert "rest pose: roller centre at (0.000, 0.000, 1.740) m from 'base_top', approach [0.0, 0.0, 1.0]" in out
    assert "spheres: 18 (base_top 4, link_1 1, link_2 3, link_3 2, link_4 2, link_5 1, head 2, roller 3)" in out
    assert (
        "reach: a spherical wrist, the roller's centre 0.340 m beyond it; stretch 1.300 m, fold 0.795 m from the "
        "shoulder, 0.000 m off joint 1's axis; inverse kinematics: closed form"
    ) in out
    image = matplotlib.image.imread(png)
    assert image.shape[0] > 400 and image.shape[1] > 800
    assert image[..., :3].std() > 0.05  # not a blank canvas


def test_robot_errors_exit_2(tmp_path, capsys):
    assert main(["robot", "--joints", "0,1,2", "-o", str(tmp_path / "x.png")]) == 2
    assert capsys.readouterr().err.endswith("--joints: expected 6 values (degrees): [0.0, 1.0, 2.0]\n")
    assert main(["robot", str(tmp_path / "none.urdf")]) == 2
    assert capsys.readouterr().err == f"fpjax: {tmp_path / 'none.urdf'}: no such file (built-in robots: fpjax-6dof)\n"
    assert main(["robot", "--joints", "a,b"]) == 2
    assert "expected comma-separated degrees" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()
