"""Candidate bases checked for a whole tool-path in one batched call (MODEL.md, Stage 2).

For every candidate base pose of a batch, and every waypoint of the tool-path at once:
1. the roller's poses on the waypoint from the arm's inverse kinematics (`roller_joints`: the closed form of
   kinematics/arm_ik.py where it fits the arm, else the numerical multi-start pruned to a few distinct
   branches, kinematics/ik.py) at `PathCheckConfig.pitches` pitches of the approach and one or three
   compactions (the roller pressed to mid-range, or also to near either bound: `DEFORMATIONS`), for the
   `branches` solution families that stay farthest inside the joint limits along the whole tool-path;
2. each pose's constraint rows (`StepProblem.pose_rows`: the roller, self pairs, the other AIRs as they stand
   or, given per waypoint, where they stand at its step,
   the part, the floor, obstacles; the position and orientation rows; the joint limits) and the base's
   fixture row;
3. a dynamic programme over the waypoints: among the chains of feasible poses whose joints change by at
   most `max_step` between consecutive waypoints, the one whose largest change is smallest (Eq. 13 over the
   whole tool-path, minimised jointly rather than waypoint by waypoint), ties broken by the change from the
   previous pose; and how many waypoints from the first some chain lays (`lead`);
4. that chain checked again by the step problem's own functions, exactly as the planner checks a planned
   waypoint before it executes it (`violation`).
Every candidate costs the same fixed work (no loop that a lane would wait in), so a batch is one vectorised
program; the candidate count is padded to a bucket (`bucket`) so that one compiled program serves a run.
An arm without the closed form is checked so too when `PathCheckConfig.numerical` asks for it: each
candidate's numerical solve is fixed work (fixed iteration budgets, no lane waits), about ten times the
closed form's.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.kinematics.arm_ik import closed_form_solutions
from fpjax.kinematics.ik import bend_slack, numerical_branches
from fpjax.kinematics.reach import arc_frames
from fpjax.kinematics.spheres import cross_clearances, world_centers
from fpjax.planning.problem import (
    ANGLE_MARGIN,
    CLEARANCE_MARGIN,
    N_BASE,
    N_JOINTS,
    StepParams,
    StepProblem,
    jit_with_fields,
    padded_rows,
)
from fpjax.planning.solver import violation_of
from fpjax.planning.steps import FEASIBLE

LIMIT_MARGIN = 1e-6  # rad inside the joint limits: the validator's bound is exact
DEFORMATIONS = (0.5, 0.995, 0.005)  # of the way from D_min to D_max: the compactions sampled (the first alone,
# or all three)


@dataclass(frozen=True)
class PathCheckConfig:
    """Static settings of the batched check."""

    pitches: int = 9  # sampled pitches of the approach, over the whole allowed range
    branches: int = 4  # solution families kept per candidate (of the closed form's 16)
    max_step: float = 0.6  # the largest joint change (over joint_cap) between consecutive waypoints of a chain
    # An arm without the closed form checked in batch too, by its numerical branches (`roller_joints`); off,
    # the planner places it by the serial search alone (docs/model.md weighs the two).
    numerical: bool = False
    # Candidates per call at most: more are checked in calls of this many. None: CPU_CHUNK on a CPU (where a
    # large call costs more than its share: docs/model.md), ACCELERATOR_CHUNK on a GPU.
    chunk: int | None = None


CPU_CHUNK = 8
ACCELERATOR_CHUNK = 1024


class PathCheck(NamedTuple):
    """Per candidate base [C]: `lead` waypoints from the first are laid by some chain (all of them when the
    tool-path is reachable); the best whole chain's poses x [C, M, 10] (base, joints, t = the joint change
    into the waypoint over joint_cap), its largest joint change `cost` [C] (rad over joint_cap; inf when no
    whole chain exists), the change from the previous pose to its first waypoint `transition` [C], and each
    waypoint's largest violation of the step problem `violation` [C, M] (0 on padded waypoints)."""

    lead: jax.Array
    cost: jax.Array
    transition: jax.Array
    x: jax.Array
    violation: jax.Array


def _to_base(frames, base, base_z):
    """[..., 3, 3] (centre, n, e) rows from the world into the base_top frame of `base` (x, y, yaw)."""
    c, s = jnp.cos(base[2]), jnp.sin(base[2])
    rotation = jnp.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world to base_top axes
    shifted = frames.at[..., 0, :].add(-jnp.stack([base[0], base[1], base_z]))
    return shifted @ rotation.T


def _params(p: StepParams, m, waypoints, normals, directions, q_prev):
    others = p.others[m] if p.others.ndim == 3 else p.others  # [M, O, 3]: where the others stand at each waypoint
    return p._replace(waypoint=waypoints[m], normal=normals[m], direction=directions[m], q_prev=q_prev, others=others)


def roller_joints(arm, frames, pitches, branches: int) -> jax.Array:
    """[M, D, P, S, 6] rad: the joints that put the roller on frames [M, D, 3, 3] (a tool-path's waypoints,
    one frame per sampled compaction, in the base_top frame) at each of `pitches` [P]: the closed form's
    S = 16 families for an arm it fits, else S = 2 `branches` lanes of the numerical solver (NaN where a
    lane did not converge; each lane follows one branch along the waypoints: `ik.numerical_branches`)."""
    if arm.closed_form:
        q, _ = closed_form_solutions(arm, frames, pitches, xp=jnp)
        return q
    return numerical_branches(arm, frames.swapaxes(0, 1), pitches, 2 * branches).swapaxes(0, 1)


def pose_violation(problem: StepProblem, T, p: StepParams):
    """[]: `violation_of` the pose's rows (`StepProblem.pose_rows`) and its position and orientation rows, at
    the link transforms T [L, 4, 4]: the largest, taken part by part, the other AIRs' by their least
    clearance one of their spheres at a time (a scan), so that a batch of poses never holds every pose's
    sphere pairs in memory at once (docs/model.md)."""
    spheres = problem.robot.spheres
    roller, own, _, part, floor, obstacle = problem.pose_rows(T, p)
    rows = [roller, own, part, floor] + ([obstacle] if obstacle is not None else [])
    if p.others.shape[0]:
        centers, radii = world_centers(spheres, T), jnp.asarray(spheres.radii)

        def nearer(least, other):
            o, r = other
            return jnp.minimum(least, jnp.min(cross_clearances(centers, radii, o[None], r[None]))), None

        least, _ = jax.lax.scan(nearer, jnp.asarray(jnp.inf, centers.dtype), (p.others, p.others_radii))
        rows.append(jnp.atleast_1d(CLEARANCE_MARGIN - least))  # the air rows' largest, exactly
    worst = jnp.stack([jnp.max(r, initial=0.0) for r in rows])
    return violation_of(worst, problem.equality_at(T, p))


def _check_one(problem: StepProblem, config: PathCheckConfig, base, q_prev, frames, wp, nm, dr, count, p):
    """One candidate base [3]: (lead, cost, transition, x [M, 10], violation [M])."""
    robot, lim = problem.robot, problem.limits
    base_z = p.base_z
    M = wp.shape[0]
    real = jnp.arange(M) < count
    pitch = np.radians(lim.pitch_deg) - 10 * ANGLE_MARGIN
    pitches = np.linspace(-pitch, pitch, config.pitches)
    q = roller_joints(problem.arm, _to_base(frames, base, base_z), pitches, config.branches)
    q = q.reshape((M, -1) + q.shape[-2:])
    lower, upper = robot.lower + LIMIT_MARGIN, robot.upper - LIMIT_MARGIN
    slack = bend_slack(q, lower, upper)  # [M, D P, S]: as ik_guesses ranks families
    inside = jnp.isfinite(slack)
    path_slack = jnp.min(jnp.where(real[:, None], jnp.max(slack, axis=1), jnp.inf), axis=0)  # [16]
    _, kept = jax.lax.top_k(path_slack, config.branches)
    qs = q[:, :, kept].reshape(M, -1, N_JOINTS)
    ok = inside[:, :, kept].reshape(M, -1)

    def pose_ok(qm, m):  # qm [6] at waypoint m: every pose row and the position and orientation rows hold
        x = jnp.concatenate([base, qm, jnp.zeros(1)])
        T = problem.transforms(x, base_z)
        pm = _params(p, m, wp, nm, dr, q_prev)
        return pose_violation(problem, T, pm) <= FEASIBLE  # the solver's acceptance, far inside the validator's

    by_waypoint = jax.vmap(lambda qm, m: jax.vmap(lambda qq: pose_ok(qq, m))(qm))
    fixture = problem.fixture_row(jnp.concatenate([base, jnp.zeros(N_JOINTS + 1)]))[0] <= FEASIBLE
    valid = (ok & by_waypoint(qs, jnp.arange(M)) & fixture) | ~real[:, None]  # [M, N]

    lead, cost, transition, chain = best_chain(qs, valid, real, q_prev, lim.joint_cap, config.max_step)
    q_chain = qs[jnp.arange(M), chain]  # [M, 6]
    q_before = jnp.concatenate([q_prev[None], q_chain[:-1]])
    t = jnp.max(jnp.abs(q_chain - q_before), axis=-1) / lim.joint_cap
    x = jnp.concatenate([jnp.broadcast_to(base, (M, N_BASE)), q_chain, t[:, None]], axis=-1)

    def violation(xm, qb, m):  # the planner's own check of a planned waypoint
        pm = _params(p, m, wp, nm, dr, qb)
        return violation_of(problem.inequality(xm, pm), problem.equality(xm, pm))

    v = jnp.where(real, jax.vmap(violation)(x, q_before, jnp.arange(M)), 0.0)
    return lead, cost, transition, x, v


def best_chain(qs, valid, real, q_prev, cap: float, max_step: float):
    """The dynamic programme over a tool-path's waypoints: joints qs [M, N, 6] of N poses per waypoint,
    valid [M, N] (the pose is feasible), real [M] (False: a padded waypoint, always valid and free to step
    into), the joints before the tool-path q_prev [6]. A chain picks one valid pose per waypoint with every
    step's largest joint change, over `cap`, at most `max_step`. Returns (lead: how many waypoints from the
    first some chain lays; cost: the least, over whole chains, of the largest step (inf: none); transition:
    the step from q_prev to that chain's first pose; chain [M]: its pose indices), the first pose chosen,
    among the best, with the least transition (the tie broken at 1e-3 of it)."""
    qs, valid, real, q_prev = (jnp.asarray(a) for a in (qs, valid, real, q_prev))
    M = qs.shape[0]
    step = jnp.max(jnp.abs(qs[1:, None, :, :] - qs[:-1, :, None, :]), axis=-1) / cap  # [M-1, N, N] a -> b
    inner = real[1:, None, None]  # a step into a padded waypoint costs nothing
    allowed = jnp.where(inner, step <= max_step, True)
    step = jnp.where(inner, step, 0.0)

    def forward(reached, m):
        now = valid[m + 1] & jnp.any(reached[:, None] & allowed[m], axis=0)
        return now, jnp.any(now)

    _, later = jax.lax.scan(forward, valid[0], jnp.arange(M - 1))
    reached = jnp.concatenate([jnp.any(valid[:1], axis=1), later]) & real
    lead = jnp.sum(jnp.cumprod(reached.astype(jnp.int32)))

    def backward(value, m):  # value [N]: the best chain's largest step from waypoint m + 1 on
        through = jnp.where(allowed[m], jnp.maximum(step[m], value[None, :]), jnp.inf)
        return jnp.where(valid[m], jnp.min(through, axis=1), jnp.inf), value

    last = jnp.where(valid[-1], 0.0, jnp.inf)
    first, later_values = jax.lax.scan(backward, last, jnp.arange(M - 2, -1, -1))
    values = jnp.concatenate([first[None], later_values[::-1]])  # [M, N]: from waypoint m on
    transition = jnp.max(jnp.abs(qs[0] - q_prev), axis=-1) / cap  # [N]
    start = jnp.argmin(jnp.where(jnp.isfinite(first), first + 1e-3 * transition, jnp.inf))

    def pick(a, m):
        through = jnp.where(allowed[m, a], jnp.maximum(step[m, a], values[m + 1]), jnp.inf)
        b = jnp.argmin(through)
        return b, b

    _, rest = jax.lax.scan(pick, start, jnp.arange(M - 1))
    return lead, first[start], transition[start], jnp.concatenate([start[None], rest])


def check_paths(problem: StepProblem, bases, q_prev, frames, wp, nm, dr, count, params, config: PathCheckConfig):
    """The batched check (traceable; `PathChecker` jits it): candidate bases [C, 3], the joints before the
    tool-path q_prev [6], its roller centres' frames [M, D, 3, 3] (`reach.arc_frames`, D compactions) and
    waypoints, normals, directions [M, 3] padded to
    M rows, its waypoint count, and the step's parameters (base_top's height, the other AIRs). -> PathCheck."""
    one = partial(_check_one, problem, config)
    return PathCheck(*jax.vmap(lambda b: one(b, q_prev, frames, wp, nm, dr, count, params))(bases))


class PathChecker:
    """The batched check of one problem, compiled once per candidate bucket (the tool-paths are padded to the
    instance's most waypoints)."""

    def __init__(self, problem: StepProblem, reach_count: int, config: PathCheckConfig = PathCheckConfig()):
        self.problem, self.reach_count, self.config = problem, reach_count, config
        self._kernel = jit_with_fields(problem, partial(check_paths, config=config))
        default = CPU_CHUNK if jax.default_backend() == "cpu" else ACCELERATOR_CHUNK
        self.chunk = config.chunk or default

    @staticmethod
    def bucket(count: int) -> int:
        """Candidates are padded to 1, 8, 64 or a multiple of 64."""
        for size in (1, 8, 64):
            if count <= size:
                return size
        return -(-count // 64) * 64

    def arguments(self, q_prev, waypoints, normals, directions, params: StepParams, compactions: int = 1) -> tuple:
        """`check_paths`' arguments after the bases, for a tool-path of M waypoints [M, 3] and the first
        `compactions` of `DEFORMATIONS` (1 or 3)."""
        m = len(waypoints)
        rows = padded_rows(m, self.reach_count)
        lo, hi = self.problem.limits.deformation
        radius = self.problem.robot.roller_radius
        frames = np.stack(
            [
                arc_frames(waypoints, normals, directions, radius - (lo + f * (hi - lo)))
                for f in DEFORMATIONS[:compactions]
            ],
            axis=1,
        )  # [M, D, 3, 3]
        arrays = [jnp.asarray(np.asarray(a, np.float64)[rows]) for a in (frames, waypoints, normals, directions)]
        if np.ndim(params.others) == 3:  # the others per waypoint, padded as the waypoints are
            params = params._replace(others=jnp.asarray(np.asarray(params.others, np.float64)[rows]))
        return (jnp.asarray(q_prev, jnp.float64), *arrays, jnp.int32(m), params)

    def __call__(
        self,
        bases,
        q_prev,
        waypoints,
        normals,
        directions,
        params: StepParams,
        compactions: int = 1,
    ) -> PathCheck:
        """Candidate bases [C, 3] for the tool-path (waypoints, normals, directions [M, 3]), the arm at joints
        q_prev [6] before it, base_top's height and the other AIRs as `params` has them (its waypoint, joint
        and base fields are ignored; `others` [O, 3] for every waypoint, or [M, O, 3] a set per waypoint),
        the roller at 1 or 3 compactions (`DEFORMATIONS`; 3 triples the work): PathCheck with C rows and M
        waypoints. At most `chunk` candidates a call, each call's padded to its bucket."""
        bases = np.asarray(bases, np.float64).reshape(-1, N_BASE)
        m = len(waypoints)
        arguments = self.arguments(q_prev, waypoints, normals, directions, params, compactions)
        parts = []
        for start in range(0, max(len(bases), 1), self.chunk):
            chunk = bases[start : start + self.chunk]
            c = len(chunk)
            padded = np.concatenate([chunk, np.repeat(chunk[:1], self.bucket(c) - c, axis=0)])
            got = self._kernel(jnp.asarray(padded), *arguments)
            parts.append([np.asarray(a)[:c] for a in got[:3]] + [np.asarray(a)[:c, :m] for a in got[3:]])
        return PathCheck(*(np.concatenate(a) for a in zip(*parts)))
