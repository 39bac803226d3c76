"""Closed-form inverse kinematics of the roller on a waypoint, for arms built like fpjax-6dof.

The structure it assumes (fpjax-6dof's, checked against forward kinematics in tests/test_reach.py): joint 1
turns about the base's z through the shoulder; joints 2 and 3 bend about parallel horizontal axes, so
shoulder, elbow and wrist lie in one vertical plane; joints 4 and 6 turn about the tool's axis and joint 5
bends across it (a spherical wrist), with the roller's centre `tool` beyond the wrist along z_R and every
frame aligned with base_top at zero joints. On a waypoint the roller's axis is fixed and z_R may pitch
about it (kinematics/reach.py), so for each pitch there are 16 solutions: the elbow either side of the
shoulder-wrist line; the arm facing the wrist or turned back over the shoulder (q1 + pi, -q2, -q3,
q4 - pi); the wrist bent either way (q4 + pi, -q5, q6 + pi); the roller's axis either way (q6 + pi: the
roller is symmetric and the orientation constraints accept both).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from fpjax.kinematics.reach import ArmReach


def closed_form_solutions(arm: ArmReach, frames, pitches, xp=np) -> tuple[np.ndarray, np.ndarray]:
    """([..., P, 16, 6] joint angles, [..., P] shoulder-to-wrist distance) putting the roller's centre
    on each frame's centre (`frames` [..., 3, 3]: centre, n, e as `arc_frames` makes them, in the
    base_top frame) with -z_R = cos(phi) n + sin(phi) e and y_R = +-(n x e), for each pitch phi of
    `pitches` [P]: the 16 solutions of each pitch, every combination of the four choices above. Joint limits are not applied; where the wrist is out of the arm's
    stretch or fold (see the distance) the elbow is put at its nearest possible bend. Whether an arm is
    built so (`kinematics.ik.closed_form_fits`) is checked, not assumed, by `kinematics.ik.roller_solutions`.
    `xp`: numpy, or jax.numpy inside a traced function."""

    def _wrap(a):
        return xp.arctan2(xp.sin(a), xp.cos(a))

    frames = xp.asarray(frames, np.float64)[..., None, :, :]  # [..., 1, 3, 3]
    phi = xp.asarray(pitches, np.float64)[:, None]  # [P, 1]
    centre, n, e = frames[..., 0, :], frames[..., 1, :], frames[..., 2, :]
    out_of_part = xp.cos(phi) * n + xp.sin(phi) * e  # [..., P, 3]: -z_R
    roller_axis = xp.broadcast_to(xp.cross(n, e), out_of_part.shape)  # y_R (e = y_R x n)
    v = centre + arm.tool * out_of_part - arm.shoulder  # shoulder to wrist
    rho, dz = xp.hypot(v[..., 0], v[..., 1]), v[..., 2]
    distance = xp.hypot(rho, dz)
    q1 = xp.arctan2(v[..., 1], v[..., 0])
    a, b = arm.upper, arm.forearm
    fold = xp.arccos(xp.clip((distance**2 - a * a - b * b) / (2 * a * b), -1.0, 1.0))
    z_r = -out_of_part
    target = xp.stack([xp.cross(roller_axis, z_r), roller_axis, z_r], axis=-1)  # columns x_R, y_R, z_R
    c1, s1 = xp.cos(q1), xp.sin(q1)
    solutions = []
    for q3 in (fold, -fold):
        q2 = _wrap(xp.arctan2(rho, dz) - xp.arctan2(b * xp.sin(q3), a + b * xp.cos(q3)))
        c23, s23 = xp.cos(q2 + q3), xp.sin(q2 + q3)
        zero = xp.zeros_like(c1)
        # The forearm's frame: Rz(q1) Ry(q2 + q3).
        forearm = xp.stack(
            [
                xp.stack([c1 * c23, -s1, c1 * s23], axis=-1),
                xp.stack([s1 * c23, c1, s1 * s23], axis=-1),
                xp.stack([-s23, zero, c23], axis=-1),
            ],
            axis=-2,
        )
        w = xp.swapaxes(forearm, -1, -2) @ target  # Rz(q4) Ry(q5) Rz(q6)
        q5 = xp.arctan2(xp.hypot(w[..., 0, 2], w[..., 1, 2]), w[..., 2, 2])
        q4 = xp.arctan2(w[..., 1, 2], w[..., 0, 2])
        q6 = xp.arctan2(w[..., 2, 1], -w[..., 2, 0])
        for turn in (0.0, np.pi):  # the roller's axis either way: the orientation rows accept both
            for t4, s5, t6 in ((0.0, 1.0, 0.0), (np.pi, -1.0, np.pi)):  # the wrist bent either way
                for t1, s23, f4 in ((0.0, 1.0, 0.0), (np.pi, -1.0, -np.pi)):  # the arm turned back over
                    solutions.append(
                        xp.stack(
                            [_wrap(q1 + t1), s23 * q2, s23 * q3, _wrap(q4 + t4 + f4), s5 * q5, _wrap(q6 + t6 + turn)],
                            axis=-1,
                        )
                    )
    return xp.stack(solutions, axis=-2), distance
