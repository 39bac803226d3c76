"""The roller against the surface (MODEL.md, Stage 2; the paper's Eq. 18-21).

Roller frame R: origin P^COM, y_R the roller's axis, z_R the approach vector. Surface frame S at the
waypoint o: z_S = -n (into the part), x_S the laying direction made orthogonal to n, y_S = z_S x x_S.

    pitch  phi = signed angle from z_R to z_S about y_R
    P^c  = T_R Rot(y, phi) Trans(0, 0, r)          the undeformed roller's point nearest the part
    D    = r - (P^COM - o) . n                     deformation (compaction), within [D_min, D_max]
    P^ee = P^c moved by D back towards P^COM       within delta_pos of o
    yaw error  = asin(y_R . x_S), roll error = asin(y_R . z_S), approach angle = angle(z_R, z_S)
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np


class RollerContact(NamedTuple):
    pitch: object  # [...] rad
    p_contact: object  # [..., 3] P^c
    deformation: object  # [...] m: D
    p_end_effector: object  # [..., 3] P^ee
    position_error: object  # [...] m: || P^ee - o ||
    yaw_error: object  # [...] rad
    roll_error: object  # [...] rad
    approach_angle: object  # [...] rad: the full angle between z_R and z_S


def _asin(x):
    return jnp.arcsin(jnp.clip(x, -1.0, 1.0))


def roller_contact(T_world_roller, waypoint, normal, direction, radius) -> RollerContact:
    """Everything of Eq. 18-21 for roller frames [..., 4, 4] at waypoints, unit normals and unit laying
    directions x_S (orthogonal to the normals) [..., 3]."""
    x_r, y_r, z_r = T_world_roller[..., :3, 0], T_world_roller[..., :3, 1], T_world_roller[..., :3, 2]
    p_com = T_world_roller[..., :3, 3]
    z_s = -normal
    dot = lambda a, b: jnp.sum(a * b, axis=-1)  # noqa: E731
    pitch = jnp.arctan2(dot(jnp.cross(z_r, z_s), y_r), dot(z_r, z_s))
    # Rot(y, phi) Trans(0, 0, r) in the roller frame: r (sin phi, 0, cos phi).
    p_contact = p_com + radius * (jnp.sin(pitch)[..., None] * x_r + jnp.cos(pitch)[..., None] * z_r)
    deformation = radius - dot(p_com - waypoint, normal)
    p_ee = p_contact + (deformation / radius)[..., None] * (p_com - p_contact)
    err = p_ee - waypoint
    position_error = jnp.sqrt(dot(err, err) + 1e-30)  # smooth at zero; 1e-15 m
    approach = jnp.arccos(jnp.clip(dot(z_r, z_s), -1.0, 1.0))
    return RollerContact(
        pitch, p_contact, deformation, p_ee, position_error, _asin(dot(y_r, direction)), _asin(dot(y_r, z_s)), approach
    )


def laying_directions(waypoints: np.ndarray, normals: np.ndarray, count: int | None = None) -> np.ndarray:
    """[M, 3] x_S of one tool-path's first `count` waypoints: the central difference w[m+1] - w[m-1]
    (forward at the first, backward at the last), made orthogonal to the normal and normalised."""
    w = np.asarray(waypoints, dtype=np.float64)[:count]
    n = np.asarray(normals, dtype=np.float64)[:count]
    if len(w) < 2:
        raise ValueError("a tool-path needs two waypoints for a laying direction")
    d = np.empty_like(w)
    d[1:-1] = w[2:] - w[:-2]
    d[0] = w[1] - w[0]
    d[-1] = w[-1] - w[-2]
    d -= np.sum(d * n, axis=1, keepdims=True) * n
    return d / np.linalg.norm(d, axis=1, keepdims=True)
