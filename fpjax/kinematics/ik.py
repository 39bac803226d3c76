"""Inverse kinematics of the roller on a waypoint, for any serial 6R arm a URDF describes.

The roller's pose on a waypoint has one free parameter, the pitch phi of the approach vector about the
roller's axis (kinematics/reach.py): -z_R = cos(phi) n + sin(phi) e, y_R = +-(n x e). For each sampled
pitch, `roller_solutions` returns S joint vectors that put the roller there:
- arms built like fpjax-6dof (`closed_form_fits`: the closed form of kinematics/arm_ik.py recovers the
  joints of sampled poses of this very arm): its 16 exact solutions;
- any other 6R arm (a shoulder off joint 1's axis, an offset wrist, other axis conventions): a batched
  numerical multi-start, Levenberg-Marquardt on the pose's seven residuals with fixed iteration budgets
  (no lane waits for another), `STARTS` lanes per pitch. Each lane is continued from its solution at the
  neighbouring pitch (from the middle one out) and along the waypoints of a tool-path from its solution at
  the previous waypoint, so that lane s stays one branch (family) of solutions, as the closed form's
  families do. A lane that does not converge is NaN.
"""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.compile_cache import Traced
from fpjax.kinematics.fk import link_transforms

STARTS = 32  # lanes of the numerical solver per waypoint and pitch (`_starts`)
FIRST_ITERATIONS = 40  # Levenberg-Marquardt iterations at a tool-path's first waypoint (from the starts)
NEXT_ITERATIONS = 6  # at each later waypoint (from the lane's previous solution)
MAX_STEP = 0.2  # rad: the largest joint change of one iteration
TOLERANCE = 1e-7  # m and unit vector: a lane's largest residual for a solution
WAYPOINT_BUCKET = 8  # waypoints are padded to a power of 2 below it, a multiple of it above: one compiled
# solver serves many tool-paths


BENDS = (1, 2, 4)  # joints 2, 3 and 5 (shoulder, elbow, wrist bends): branches are ranked by their slack


def bend_slack(q, lower, upper, xp=jnp):
    """[...] rad: how far joints 2, 3 and 5 of q [..., 6] stay inside the limits lower, upper [6] (the least
    of the three), -inf where any joint is outside them (or q is NaN); `xp`: numpy or jax.numpy."""
    inside = xp.all((q >= lower) & (q <= upper), axis=-1)
    return xp.where(inside, xp.min(xp.minimum(q - lower, upper - q)[..., list(BENDS)], axis=-1), -xp.inf)


# The chain is an argument (a pytree): one program a topology and shape.
_fk = Traced(link_transforms, "fpjax.kinematics.ik._fk")


def closed_form_fits(arm) -> bool:
    """Whether arm_ik's closed form holds for `arm` (a kinematics.reach.ArmReach): its shoulder on joint
    1's axis and, for 8 random poses within the joint limits (seed 0), one of its 16 solutions for the
    roller's frame reproduces the pose (roller centre within 1e-9 m, z_R and the roller's axis within
    1e-9)."""
    from fpjax.kinematics.arm_ik import closed_form_solutions

    if abs(arm.shoulder[0]) > 1e-9 or abs(arm.shoulder[1]) > 1e-9:
        return False
    chain = arm.chain
    rng = np.random.default_rng(0)
    lower, upper = np.maximum(arm.joint_lower, -np.pi), np.minimum(arm.joint_upper, np.pi)
    q = rng.uniform(lower, upper, size=(8, chain.dof))
    with jax.ensure_compile_time_eval():  # a constant of the robot, also when first asked while tracing
        roller = np.asarray(_fk(chain, q))[:, -1]
        sols, _ = closed_form_solutions(arm, _frames_of(roller), np.zeros(1))  # [8, 1, 16, 6]
        got = np.asarray(_fk(chain, sols))[..., -1, :, :]  # [8, 1, 16, 4, 4]
    centre = np.linalg.norm(got[..., :3, 3] - roller[:, None, None, :3, 3], axis=-1)
    approach = np.linalg.norm(got[..., :3, 2] - roller[:, None, None, :3, 2], axis=-1)
    axis = 1.0 - np.abs(np.sum(got[..., :3, 1] * roller[:, None, None, :3, 1], axis=-1))
    ok = (centre < 1e-9) & (approach < 1e-9) & (axis < 1e-9)
    return bool(np.all(np.any(ok, axis=(-1, -2))))


def _frames_of(roller) -> np.ndarray:
    """[..., 3, 3] (centre, n, e) of roller frames [..., 4, 4] at pitch 0: n = -z_R, e = y_R x n."""
    centre, y, n = roller[..., :3, 3], roller[..., :3, 1], -roller[..., :3, 2]
    return np.stack([centre, n, np.cross(y, n)], axis=-2)


def roller_solutions(arm, frames, pitches) -> tuple[np.ndarray, np.ndarray]:
    """([..., M, P, S, 6] joint angles (rad, NaN where a numerical lane found none), [..., M, P, S] m the
    shoulder-to-wrist distance of each) putting the roller's centre on the centre of each frame of
    `frames` [..., M, 3, 3] (the waypoints of one tool-path in order, in the base_top frame, as
    `reach.arc_frames` makes them) at each pitch of `pitches` [P]. Joint limits are not applied. For an
    arm `closed_form_fits` accepts, S = 16 (arm_ik.py; where the wrist is beyond the arm's stretch or fold
    the elbow is put at its nearest bend, and the distance says so); else S = `STARTS` (numerical)."""
    frames = np.asarray(frames, np.float64)
    pitches = np.asarray(pitches, np.float64)
    if arm.closed_form:
        from fpjax.kinematics.arm_ik import closed_form_solutions

        q, distance = closed_form_solutions(arm, frames, pitches)
        return q, np.broadcast_to(distance[..., None], q.shape[:-1])
    batch, m = frames.shape[:-3], frames.shape[-3]
    flat = frames.reshape((-1, m, 3, 3))
    rows = 1 << (m - 1).bit_length() if m < WAYPOINT_BUCKET else -(-m // WAYPOINT_BUCKET) * WAYPOINT_BUCKET
    padded = np.concatenate([flat, np.repeat(flat[:, -1:], rows - m, axis=1)], axis=1)  # repeats the last
    q, distance = numerical_lanes(arm, jnp.asarray(padded), jnp.asarray(pitches))
    q, distance = np.asarray(q)[:, :m], np.asarray(distance)[:, :m]
    return q.reshape(batch + q.shape[1:]), distance.reshape(batch + distance.shape[1:])


def numerical_lanes(arm, frames: jax.Array, pitches) -> tuple[jax.Array, jax.Array]:
    """The numerical multi-start on frames [B, M, 3, 3] (centre, n, e rows in the base_top frame, the
    waypoints of one tool-path in order) at pitches [P], traceable inside a jitted caller (the batched
    path check): ([B, M, P, STARTS, 6] rad, NaN where a lane did not converge; [B, M, P, STARTS] m the
    wrist's distance from the shoulder)."""
    links = jnp.asarray([arm.shoulder_link, arm.wrist_link], jnp.int32)
    return _numerical(arm.chain, jnp.asarray(_starts(arm)), links, frames, jnp.asarray(pitches))


def numerical_branches(arm, frames: jax.Array, pitches, lanes: int) -> jax.Array:
    """The numerical multi-start pruned to `lanes` branches, traceable inside a jitted caller (the batched
    path check, planning/candidates.py): frames [B, M, 3, 3] (centre, n, e rows in the base_top frame, the
    waypoints of one tool-path in order), pitches [P] -> [B, M, P, lanes, 6] rad, NaN where a lane did not
    converge. All `STARTS` lanes are solved at the first waypoint's middle pitch (FIRST_ITERATIONS); the
    `lanes` distinct converged ones farthest inside the limits of joints 2, 3 and 5 (the closed form's
    families are ranked so) are then followed across the pitches and along the waypoints, as
    `numerical_lanes` follows all of them: the later waypoints, most of the work, for a few lanes only."""
    chain, pitches = arm.chain, jnp.asarray(pitches)
    lower, upper = jnp.asarray(arm.joint_lower), jnp.asarray(arm.joint_upper)
    targets = _arc_targets(frames, pitches)
    mid = pitches.shape[0] // 2
    q0, err = _from_starts(chain, jnp.asarray(_starts(arm)), targets, mid)  # [B, S, 6], [B, S]
    q_wrapped = _wrap(q0)
    slack = jnp.where(err < TOLERANCE, bend_slack(q_wrapped, lower, upper), -jnp.inf)  # [B, S]
    # A lane that found what a better (or as good and earlier) lane found adds no branch.
    same = jnp.max(jnp.abs(_wrap(q_wrapped[:, :, None] - q_wrapped[:, None, :])), axis=-1) < 1e-4  # [B, S, S]
    index = jnp.arange(STARTS)
    ahead = (slack[:, :, None] > slack[:, None, :]) | (
        (slack[:, :, None] == slack[:, None, :]) & (index[:, None] < index[None, :])
    )
    repeated = jnp.any(same & ahead & jnp.isfinite(slack)[:, :, None], axis=1)
    _, kept = jax.lax.top_k(jnp.where(repeated, -jnp.inf, slack), lanes)  # [B, lanes]
    q, err, _ = _follow(chain, jnp.take_along_axis(q0, kept[..., None], axis=1), targets, mid)
    return jnp.where((err < TOLERANCE)[..., None], _wrap(q), jnp.nan)


def _wrap(q):
    return jnp.arctan2(jnp.sin(q), jnp.cos(q))


def _arc_targets(frames, pitches):
    """The roller's targets on frames [B, M, 3, 3] at pitches [P]: (centre, z_R, x) each [M, B, P, 3], y_R to
    be normal to x (and to z_R)."""
    centre, n, e = frames[..., 0, :], frames[..., 1, :], frames[..., 2, :]
    phi = pitches[:, None]
    z_target = -(jnp.cos(phi) * n[..., None, :] + jnp.sin(phi) * e[..., None, :])  # [B, M, P, 3]
    x_target = jnp.cross(jnp.cross(n, e)[..., None, :], z_target)
    centre = jnp.broadcast_to(centre[..., None, :], z_target.shape)
    return tuple(t.swapaxes(0, 1) for t in (centre, z_target, x_target))


def _solve(chain, q, target, iterations: int):
    """Levenberg-Marquardt on every lane of q [..., L, 6] at targets 3 x [..., 3] (each lane its row's):
    (q [..., L, 6], largest |residual| [..., L])."""
    flat = [jnp.broadcast_to(t[..., None, :], q.shape[:-1] + (3,)).reshape(-1, 3) for t in target]
    solved, err = jax.vmap(partial(_lm, chain, iterations=iterations))(q.reshape(-1, 6), tuple(flat))
    return solved.reshape(q.shape), err.reshape(q.shape[:-1])


def _from_starts(chain, starts, targets, mid: int):
    """Every start [S, 6], joint 1 turned to face the first waypoint, solved at its middle pitch `mid`
    (targets as `_arc_targets` gives them): ([B, S, 6], [B, S])."""
    centre = targets[0][0, :, 0]  # [B, 3]
    q0 = jnp.broadcast_to(starts, (centre.shape[0],) + starts.shape)
    q0 = q0.at[..., 0].add(jnp.arctan2(centre[:, 1], centre[:, 0])[:, None])
    return _solve(chain, q0, tuple(t[0, :, mid] for t in targets), FIRST_ITERATIONS)


def _follow(chain, start, targets, mid: int, each=None):
    """Lanes start [B, L, 6], solved at the first waypoint's middle pitch, continued pitch after pitch from
    the middle one (the pitches are sorted; the middle one is the most often reached) outwards, each from
    its solution at the neighbouring pitch, so that a lane is one branch across the pitches too; then along
    the waypoints, every pitch from the lane's solution at the previous waypoint. Returns q [B, M, P, L, 6]
    and the residuals [B, M, P, L] (unwrapped, unmasked), and each(q) [B, M, ...] of every waypoint's
    solutions (one waypoint at a time), or None."""

    def step(q, target, each=None):
        solved, err = _solve(chain, q, target, NEXT_ITERATIONS)
        return solved, (solved, err, None if each is None else each(solved))

    by_pitch = tuple(t[0].swapaxes(0, 1) for t in targets)  # [P, B, 3]
    _, (q_up, err_up, _) = jax.lax.scan(step, start, tuple(t[mid:] for t in by_pitch))
    _, (q_down, err_down, _) = jax.lax.scan(step, q_up[0], tuple(t[:mid][::-1] for t in by_pitch))
    q_first = jnp.concatenate([q_down[::-1], q_up]).swapaxes(0, 1)  # [B, P, L, 6]
    err_first = jnp.concatenate([err_down[::-1], err_up]).swapaxes(0, 1)  # [B, P, L]
    later = partial(step, each=each)
    _, (rest, rest_err, rest_each) = jax.lax.scan(later, q_first, tuple(t[1:] for t in targets))
    q = jnp.concatenate([q_first[None], rest]).swapaxes(0, 1)  # [B, M, P, L, 6]
    err = jnp.concatenate([err_first[None], rest_err]).swapaxes(0, 1)
    extra = None if each is None else jnp.concatenate([each(q_first)[None], rest_each]).swapaxes(0, 1)
    return q, err, extra


def _starts(arm) -> np.ndarray:
    """[STARTS, 6]: every combination of signs of joints 2, 3 and 5 (at half their range) and of joint 1
    facing the first waypoint or turned back (an offset 0 or pi from its bearing) and joint 6 at 0 or pi,
    joint 4 at 0: the branches of an industrial arm (elbow up or down, arm turned back, wrist flipped)
    whatever its axes' signs."""
    half = 0.5 * np.minimum(np.maximum(np.abs(arm.joint_lower), np.abs(arm.joint_upper)), np.pi)
    out = []
    for turn in (0.0, np.pi):
        for s2 in (1.0, -1.0):
            for s3 in (1.0, -1.0):
                for s5 in (1.0, -1.0):
                    for q6 in (0.0, np.pi):
                        out.append([turn, s2 * half[1], s3 * half[2], 0.0, s5 * half[4], q6])
    return np.clip(np.array(out), arm.joint_lower, arm.joint_upper)


def _residual_and_jacobian(chain, q, target):
    """([7], [7, 6]): the roller's centre less the target centre (m), z_R less the target approach, and
    y_R . x_target (zero with the roller's axis either way along n x e), and their derivatives from one
    pass of forward kinematics: joint j turns every later frame about its axis a_j through o_j, so
    d p / d q_j = a_j x (p - o_j) and d v / d q_j = a_j x v for the roller's axes v."""
    centre, z_target, x_target = target
    t = link_transforms(chain, q)
    roller = t[-1]
    p, y, z = roller[:3, 3], roller[:3, 1], roller[:3, 2]
    joints = [j + 1 for j in chain.movable]  # each movable joint's child frame: on its axis, rotated with it
    axes = jnp.stack([t[c, :3, :3] @ chain.axes[j] for c, j in zip(joints, chain.movable)])  # [6, 3]
    origins = t[jnp.asarray(joints), :3, 3]  # [6, 3]
    jac = jnp.concatenate(
        [jnp.cross(axes, p - origins), jnp.cross(axes, z), (jnp.cross(axes, y) @ x_target)[:, None]], axis=1
    ).T
    residual = jnp.concatenate([p - centre, z - z_target, (y @ x_target)[None]])
    return residual, jac


def _lm(chain, q, target, iterations: int):
    """Levenberg-Marquardt from q [6] on `target` (centre, z, x): (q [6], largest |residual|)."""
    step_of = partial(_residual_and_jacobian, chain)

    def step(_, carry):
        q, damping = carry
        r, jac = step_of(q, target)
        dq = -jnp.linalg.solve(jac.T @ jac + damping * jnp.eye(6), jac.T @ r)
        dq = dq * jnp.minimum(1.0, MAX_STEP / jnp.max(jnp.abs(dq)))  # small steps: a lane keeps its branch
        better = jnp.sum(step_of(q + dq, target)[0] ** 2) < jnp.sum(r**2)
        q = jnp.where(better, q + dq, q)
        return q, jnp.clip(jnp.where(better, damping * 0.3, damping * 10.0), 1e-12, 1e6)

    q, _ = jax.lax.fori_loop(0, iterations, step, (q, jnp.asarray(1e-3, q.dtype)))
    return q, jnp.max(jnp.abs(step_of(q, target)[0]))


def _numerical_solve(chain, starts, links, frames, pitches):
    """The chain's arrays, starts [S, 6] and links (the shoulder's and the wrist's index) are arguments: one
    compiled solver serves every arm of the same topology. frames [B, M, 3, 3], pitches [P] -> ([B, M, P,
    S, 6] rad, NaN where unconverged; [B, M, P, S] m the wrist's distance from the shoulder). Every lane
    is followed across the pitches and along the waypoints (`_follow`)."""

    def wrist_distance(q):  # [..., 6] -> [...] m, one waypoint at a time (all links' frames are large)
        t = link_transforms(chain, q)
        return jnp.linalg.norm(t[..., links[1], :3, 3] - t[..., links[0], :3, 3], axis=-1)

    targets = _arc_targets(frames, pitches)
    mid = len(pitches) // 2
    start, _ = _from_starts(chain, jnp.asarray(starts), targets, mid)
    q, err, distance = _follow(chain, start, targets, mid, wrist_distance)
    return jnp.where((err < TOLERANCE)[..., None], _wrap(q), jnp.nan), distance


_numerical = Traced(_numerical_solve, "fpjax.kinematics.ik._numerical")
