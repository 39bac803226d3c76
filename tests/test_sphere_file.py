"""Sphere files (cuRobo style, JSON or YAML): round trips, and errors that name file, key and value."""

import json

import pytest

from fpjax.errors import InputError
from fpjax.kinematics.robots import ROBOTS_DIR, load_robot
from fpjax.kinematics.sphere_file import load_spheres, save_spheres


@pytest.mark.parametrize("suffix", [".json", ".yml"])
def test_round_trip(tmp_path, suffix):
    model = load_spheres(ROBOTS_DIR / "fpjax-6dof.spheres.yml")
    path = tmp_path / f"arm.spheres{suffix}"
    save_spheres(model, path, robot="fpjax-6dof")
    again = load_spheres(path)
    assert again == model
    assert again.count == 18


def test_user_robot_finds_spheres_beside_its_urdf(tmp_path):
    urdf = tmp_path / "arm.urdf"
    urdf.write_text((ROBOTS_DIR / "fpjax-6dof.urdf").read_text())
    save_spheres(load_spheres(ROBOTS_DIR / "fpjax-6dof.spheres.yml"), tmp_path / "arm.spheres.json")
    robot = load_robot(str(urdf))
    assert robot.spheres.centers.shape == (18, 3)
    assert robot.source == str(urdf)


def write(tmp_path, obj, name="bad.json"):
    path = tmp_path / name
    path.write_text(json.dumps(obj))
    return path


@pytest.mark.parametrize(
    "obj, message",
    [
        ({}, "missing key 'collision_spheres'"),
        ({"collision_spheres": {}, "extra": 1}, "extra: unknown key"),
        (
            {"collision_spheres": {"link_1": [{"center": [0, 0], "radius": 0.1}]}},
            "collision_spheres.link_1[0].center: expected 3 finite numbers: [0, 0]",
        ),
        (
            {"collision_spheres": {"link_1": [{"center": [0, 0, 0], "radius": -1}]}},
            "collision_spheres.link_1[0].radius: expected a positive finite number: -1",
        ),
        (
            {"collision_spheres": {"link_1": [{"center": [0, 0, 0]}]}},
            "collision_spheres.link_1[0]: missing key 'radius'",
        ),
        (
            {"collision_spheres": {"link_1": {"center": [0, 0, 0]}}},
            "collision_spheres.link_1: expected a list of spheres",
        ),
        (
            {"collision_spheres": {"link_1": []}, "self_collision_ignore": {"link_1": "link_2"}},
            "self_collision_ignore.link_1: expected a list of link names",
        ),
    ],
)
def test_errors(tmp_path, obj, message):
    path = write(tmp_path, obj)
    with pytest.raises(InputError) as err:
        load_spheres(path)
    assert str(err.value).startswith(f"{path}: ")
    assert message in str(err.value)


def test_unknown_link_is_named(tmp_path):
    path = write(tmp_path, {"collision_spheres": {"link_9": [{"center": [0, 0, 0], "radius": 0.1}]}})
    with pytest.raises(InputError) as err:
        load_robot("fpjax-6dof", spheres=str(path))
    assert str(err.value).startswith(f"{path}: collision_spheres.link_9: no such link in the chain (base_top, link_1")


def test_bad_yaml(tmp_path):
    path = tmp_path / "bad.yml"
    path.write_text("collision_spheres: [unclosed\n")
    with pytest.raises(InputError) as err:
        load_spheres(path)
    assert str(err.value).startswith(f"{path}: invalid YAML")
