"""Forward kinematics for any leading batch axes: world transforms of every link, and the frames Stage 2
reads (flange, roller centre P^COM, approach vector z_R, roller axis y_R). Jacobians come from jax
autodiff of these functions (`position_jacobian`).

    T = link_transforms(chain, q)            # q [..., dof] -> [..., J + 1, 4, 4]
    T_world_roller = T[..., -1, :, :]
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.compile_cache import Traced, fingerprint
from fpjax.kinematics.chain import Chain
from fpjax.kinematics.transforms import axis_angle


def joint_motion(joint_type: str, axis, value):
    """[..., 4, 4]: the motion of one joint at `value` [...] (a rotation about, or a shift along, axis)."""
    value = jnp.asarray(value, dtype=jnp.result_type(float, value))
    axis = jnp.asarray(axis, dtype=value.dtype)
    out = jnp.broadcast_to(jnp.eye(4, dtype=value.dtype), value.shape + (4, 4))
    if joint_type == "revolute":
        return out.at[..., :3, :3].set(axis_angle(axis, value))
    if joint_type == "prismatic":
        return out.at[..., :3, 3].set(value[..., None] * axis)
    return out


def link_transforms(chain: Chain, q, root=None):
    """[..., J + 1, 4, 4]: the world transform of every link at configurations q [..., dof]; `root`
    [..., 4, 4] places link 0 (identity when None). The joints are unrolled: chains are short."""
    q = jnp.asarray(q)
    batch = q.shape[:-1]
    dtype = jnp.result_type(float, q)
    origins = jnp.asarray(chain.origins, dtype)
    axes = jnp.asarray(chain.axes, dtype)
    t = jnp.broadcast_to(jnp.eye(4, dtype=dtype) if root is None else jnp.asarray(root, dtype), batch + (4, 4))
    out = [t]
    k = 0
    for j, joint_type in enumerate(chain.joint_types):
        t = t @ origins[j]
        if joint_type != "fixed":
            t = t @ joint_motion(joint_type, axes[j], q[..., k])
            k += 1
        out.append(t)
    return jnp.stack(out, axis=-3)


def rest_transforms(chain: Chain) -> np.ndarray:
    """[J + 1, 4, 4] numpy: `link_transforms` at q = 0, a constant of the robot (one compiled call, also
    when first asked inside a jitted function: op by op it compiled some 45 small programs, a second
    of a cold start)."""
    with jax.ensure_compile_time_eval():
        return np.asarray(Traced(partial(link_transforms, chain), f"rest {fingerprint(chain)}")(np.zeros(chain.dof)))


def roller_frame(chain: Chain, q, root=None):
    """[..., 4, 4] T_world_roller: the last link's frame (origin P^COM, y the roller's axis, z approach)."""
    return link_transforms(chain, q, root)[..., -1, :, :]


def frames(chain: Chain, q, root=None) -> dict[str, jax.Array]:
    """The frames Stage 2 reads: T_world_flange, T_world_roller [..., 4, 4], p_world_roller (P^COM),
    approach (z_R) and roller_axis (y_R) [..., 3]."""
    t = link_transforms(chain, q, root)
    roller = t[..., -1, :, :]
    return {
        "T_world_flange": t[..., chain.flange, :, :],
        "T_world_roller": roller,
        "p_world_roller": roller[..., :3, 3],
        "approach": roller[..., :3, 2],
        "roller_axis": roller[..., :3, 1],
    }


def position_jacobian(chain: Chain, q, root=None):
    """[..., 3, dof]: d P^COM / d q by forward-mode autodiff (vmapped over the batch axes)."""
    q = jnp.asarray(q)

    def p(qq, rr):
        return roller_frame(chain, qq, rr)[:3, 3]

    jac = jax.jacfwd(p)
    flat_q = q.reshape(-1, q.shape[-1])
    if root is None:
        out = jax.vmap(lambda qq: jac(qq, None))(flat_q)
    else:
        flat_root = jnp.broadcast_to(jnp.asarray(root), q.shape[:-1] + (4, 4)).reshape(-1, 4, 4)
        out = jax.vmap(jac)(flat_q, flat_root)
    return out.reshape(q.shape[:-1] + (3, q.shape[-1]))
