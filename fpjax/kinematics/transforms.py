"""4x4 homogeneous transforms, in numpy for building chains and in jax for batched forward kinematics."""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np


def rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def matrix_rpy(rotation: np.ndarray) -> tuple[float, float, float]:
    """The inverse of `rpy_matrix` (pitch in [-pi/2, pi/2])."""
    r = np.asarray(rotation)
    pitch = float(np.arcsin(np.clip(-r[2, 0], -1.0, 1.0)))
    if abs(np.cos(pitch)) < 1e-9:  # gimbal lock: put everything in yaw
        return 0.0, pitch, float(np.arctan2(-r[0, 1], r[1, 1]))
    return float(np.arctan2(r[2, 1], r[2, 2])), pitch, float(np.arctan2(r[1, 0], r[0, 0]))


def transform(rotation=None, translation=None) -> np.ndarray:
    """A 4x4 transform (numpy) from a 3x3 rotation and a translation."""
    out = np.eye(4)
    if rotation is not None:
        out[:3, :3] = rotation
    if translation is not None:
        out[:3, 3] = translation
    return out


def rot_x(angle: float) -> np.ndarray:
    return transform(rpy_matrix(angle, 0.0, 0.0))


def rot_z(angle: float) -> np.ndarray:
    return transform(rpy_matrix(0.0, 0.0, angle))


def trans(x: float, y: float, z: float) -> np.ndarray:
    return transform(translation=[x, y, z])


def axis_angle(axis, angle):
    """[..., 3, 3] rotations by `angle` [...] about the unit `axis` [3] (Rodrigues), in jax."""
    k = jnp.asarray(axis)
    kx, ky, kz = k[0], k[1], k[2]
    zero = jnp.zeros((), k.dtype)
    cross = jnp.array([[zero, -kz, ky], [kz, zero, -kx], [-ky, kx, zero]])
    s, c = jnp.sin(angle)[..., None, None], jnp.cos(angle)[..., None, None]
    return jnp.eye(3, dtype=k.dtype) + s * cross + (1.0 - c) * (cross @ cross)


def planar_pose(x, y, yaw, z: float):
    """[..., 4, 4]: translation (x, y, z) then a turn by yaw about the world z axis (a base pose)."""
    c, s = jnp.cos(yaw), jnp.sin(yaw)
    zero, one = jnp.zeros_like(c), jnp.ones_like(c)
    rows = [
        [c, -s, zero, x + zero],
        [s, c, zero, y + zero],
        [zero, zero, one, z + zero],
        [zero, zero, zero, one],
    ]
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)
