"""Sphere centres and clearances against plain numpy, the point grid against brute force, and the
sampled self-collision ignore list against the one shipped with fpjax-6dof."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.kinematics.environment import DistanceField, PointGrid, brute_clearances
from fpjax.kinematics.fk import link_transforms
from fpjax.kinematics.robots import load_robot
from fpjax.kinematics.self_collision import sampled_ignore_pairs
from fpjax.kinematics.spheres import (
    floor_clearances,
    inter_robot_clearances,
    self_clearances,
    world_centers,
)


@pytest.fixture(scope="module")
def robot():
    return load_robot("fpjax-6dof")


def numpy_centers(robot, q):
    """Sphere centres by hand: each link's transform (from the FK under test is not used: numpy's own
    product of URDF origins and Rodrigues rotations)."""
    chain, t, out = robot.chain, [np.eye(4)], []
    k = 0
    for j, kind in enumerate(chain.joint_types):
        m = t[-1] @ chain.origins[j]
        if kind == "revolute":
            a, th = chain.axes[j], q[k]
            kx = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            rot = np.eye(4)
            rot[:3, :3] = np.eye(3) + np.sin(th) * kx + (1 - np.cos(th)) * kx @ kx
            m = m @ rot
            k += 1
        t.append(m)
    for link, centre in zip(robot.spheres.link, robot.spheres.centers):
        out.append(t[link][:3, :3] @ centre + t[link][:3, 3])
    return np.array(out)


def test_sphere_model_counts(robot):
    per_link = {name: len(s) for name, s in robot.sphere_model.spheres.items()}
    arm = sum(per_link[f"link_{i}"] for i in range(1, 7) if f"link_{i}" in per_link)
    assert arm == 9  # the paper's Fig. 4 has 7; our longer upper arm and elbow get one more each
    assert per_link["base_top"] == 4 and per_link["roller"] == 3 and per_link["head"] == 2
    assert robot.spheres.centers.shape == (18, 3)


def test_world_centers_and_self_clearances_match_numpy(robot):
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(30, 6))
    centers = np.asarray(world_centers(robot.spheres, link_transforms(robot.chain, q)))
    ref = np.stack([numpy_centers(robot, qi) for qi in q])
    assert centers.shape == (30, 18, 3)
    assert np.abs(centers - ref).max() < 1e-12
    clear = np.asarray(self_clearances(robot.spheres, jnp.asarray(centers)))
    i, j = robot.spheres.self_pairs.T
    r = robot.spheres.radii
    ref_clear = np.linalg.norm(ref[:, i] - ref[:, j], axis=-1) - r[i] - r[j]
    assert np.abs(clear - ref_clear).max() < 1e-9


def test_self_pairs_skip_adjacent_bodies_and_ignored_links(robot):
    names = robot.spheres.link_names
    pairs = {frozenset((names[i], names[j])) for i, j in robot.spheres.self_pairs}
    assert frozenset(("link_1", "link_2")) not in pairs  # adjacent
    assert frozenset(("head", "roller")) not in pairs  # one body (fixed joint)
    assert frozenset(("link_5", "head")) not in pairs  # head rides on link_6: adjacent to link_5
    assert frozenset(("base_top", "link_2")) in pairs  # the upper arm pointing down can reach the base
    assert frozenset(("base_top", "link_5")) not in pairs  # the elbow's limit keeps the wrist 0.8 m out
    assert not pairs & robot.sphere_model.ignore


def test_shipped_ignore_list_is_the_sampled_one(robot):
    found = sampled_ignore_pairs(robot.chain, robot.sphere_model, samples=20_000, seed=0)
    assert found["at_rest"] | found["never"] == robot.sphere_model.ignore
    assert len(robot.sphere_model.ignore) == 19


def test_inter_robot_clearances_match_numpy(robot):
    rng = np.random.default_rng(1)
    centers = rng.normal(size=(4, 3, 18, 3))  # batch 4, three robots
    out = np.asarray(inter_robot_clearances(jnp.asarray(centers), robot.spheres.radii))
    assert out.shape == (4, 3, 18, 18)
    r = robot.spheres.radii
    for k, (a, b) in enumerate([(0, 1), (0, 2), (1, 2)]):
        ref = np.linalg.norm(centers[:, a, :, None] - centers[:, b, None, :], axis=-1) - r[:, None] - r[None, :]
        assert np.abs(out[:, k] - ref).max() < 1e-9


def test_floor_clearance():
    out = floor_clearances(jnp.array([[0.0, 0.0, 0.3], [1.0, 2.0, 0.05]]), np.array([0.1, 0.1]), floor_z=0.0)
    assert np.allclose(out, [0.2, -0.05])


def test_clearance_gradient_matches_finite_differences(robot):
    q0 = np.array([0.3, 1.2, 1.5, 0.4, 1.6, -0.2])

    def worst(q):
        centers = world_centers(robot.spheres, link_transforms(robot.chain, q))
        return jnp.min(self_clearances(robot.spheres, centers))

    g = np.asarray(jax.grad(worst)(q0))
    h = 1e-6
    fd = np.array([(worst(q0 + h * e) - worst(q0 - h * e)) / (2 * h) for e in np.eye(6)])
    assert np.abs(g - fd).max() < 1e-6


# Jitted, as the planner runs them: one program per example's shapes, not one per operation.
_grid_clearances = jax.jit(PointGrid.clearances)
_brute_clearances = jax.jit(brute_clearances)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), cell=st.sampled_from([0.1, 0.2, 0.35]))
def test_point_grid_is_exact_near_contact(seed, cell):
    rng = np.random.default_rng(seed)
    points = rng.uniform(-1.0, 1.0, size=(int(rng.integers(1, 400)), 3))
    centers = rng.uniform(-1.4, 1.4, size=(64, 3))
    radii = rng.uniform(0.02, 0.08, size=64)
    grid = PointGrid.build(points, cell)
    ours = np.asarray(_grid_clearances(grid, jnp.asarray(centers), radii))
    ref = np.linalg.norm(points[None] - centers[:, None], axis=-1).min(axis=1) - radii
    near = ref < cell - radii
    assert np.abs(ours[near] - ref[near]).max(initial=0.0) < 1e-9
    assert np.allclose(ours[~near], cell - radii[~near])  # far: capped at the cell, a lower bound
    assert np.abs(np.asarray(_brute_clearances(points, jnp.asarray(centers), radii)) - ref).max() < 1e-9


def test_distance_field_is_exact_at_nodes_and_within_its_bound():
    rng = np.random.default_rng(5)
    points = rng.uniform(-0.5, 0.5, size=(300, 3)) * [1.0, 1.0, 0.1]  # a slab, like a sampled surface
    field = DistanceField.build(points, spacing=0.02, margin=0.2)
    nodes = np.asarray(field.corner) + 0.02 * np.array([[3, 4, 5], [10, 20, 7], [0, 0, 0]])
    ref_nodes = np.linalg.norm(points[None] - nodes[:, None], axis=-1).min(axis=1)
    assert np.abs(np.asarray(field.distances(jnp.asarray(nodes))) - ref_nodes).max() < 1e-12
    x = rng.uniform(-0.8, 0.8, size=(2000, 3))
    ref = np.linalg.norm(points[None] - x[:, None], axis=-1).min(axis=1)
    ours = np.asarray(field.distances(jnp.asarray(x)))
    inside = np.all(np.abs(x) < [0.7, 0.7, 0.25], axis=1)
    assert np.abs(ours[inside] - ref[inside]).max() <= field.error_bound
    assert np.all(ours[~inside] >= 0.0)
    assert field.error_bound == pytest.approx(0.02 * np.sqrt(3))
    g = np.asarray(jax.grad(lambda p: field.distances(p))(jnp.array([0.1, 0.2, 0.15])))
    assert np.isfinite(g).all() and np.linalg.norm(g) <= 1.0 + 1e-6  # 1-Lipschitz
    # Capped: min(distance, cap) at every node (the bounded k-d tree query prunes the far nodes).
    capped = DistanceField.build(points, spacing=0.02, margin=0.2, cap=0.05)
    assert np.array_equal(np.asarray(capped.values), np.minimum(np.asarray(field.values), 0.05))
    assert np.asarray(capped.values).min() < 0.05 and np.mean(np.asarray(capped.values) == 0.05) > 0.5
    with pytest.raises(ValueError, match="cap must be positive, got 0"):
        DistanceField.build(points, cap=0.0)
