"""Stage 2: plan every step of an allocation (MODEL.md): joints of every AIR, and base poses per tool-path.

At each step the active AIRs, in AIR order, execute their waypoint against the others' poses at that
step (the AIRs solved before them at this step already at their new poses, so every pair is checked
once with both final poses); the others hold their latest pose. Before its first tool-path an AIR holds
the pose of that tool-path's first waypoint (placed up front, AIR by AIR).
At a first waypoint `BasePlacer` picks the base and plans the whole tool-path from it; at the later
waypoints that plan is kept when it is still clear of the other AIRs as they stand at the step, and
re-solved (warm-started from it, then from the previous pose and the reaching guesses) when not.
When no start reaches a waypoint, the step is solved again with the other AIRs away (`why_unreached`). If
a pose is found there and one AIR alone is in its way, laying or holding a pose, that AIR's present
tool-path is laid again from its first waypoint (`_make_room`: the batched check from its base, bases
around it and a ring around the tool-path, each waypoint against the other AIRs where they stand when it
takes that pose and when it leaves it, the blocked AIR at the pose it needs) and kept when every pose it
takes from that tool-path's start to the step clears every other AIR; its rows are rewritten, the blocked
AIR takes its pose, and the later steps follow the new chain. When none is kept and the blocked AIR is
past its tool-path's first waypoint, the blocked AIR's own tool-path is laid again so instead, clear of
that AIR where it stands and then along its plan. Otherwise the waypoint is recorded as a failure, with
why: out of reach (proven), blocked by the AIRs named, or no solution found; the best pose found is kept,
the validator names its violations, and planning goes on.
"""

from __future__ import annotations

import time
from bisect import bisect_right
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.config import AIRSpec
from fpjax.instance import Instance
from fpjax.kinematics.reach import beyond_every_base, within_reach
from fpjax.kinematics.robots import Robot
from fpjax.kinematics.roller import laying_directions
from fpjax.kinematics.spheres import cross_clearances
from fpjax.planning.base import (
    BasePlacer,
    arm_guesses,
    base_guess,
    complete_chains,
    inside_workspace,
    local_bases,
    nearest_groups,
    ring_guesses,
)
from fpjax.planning.candidates import PathChecker
from fpjax.planning.config import PlannerConfig
from fpjax.planning.laying import LayingPlanner
from fpjax.planning.motion_check import RATIO_TOLERANCE
from fpjax.planning.problem import CLEARANCE_MARGIN, N_BASE, N_JOINTS, StepProblem, jit_with_fields
from fpjax.planning.scene import Scene, build_scene
from fpjax.planning.solver import violation_of
from fpjax.planning.steps import FAR, FEASIBLE, StepSolver, feasible
from fpjax.planning.timeline import Timeline, build_timeline
from fpjax.planning.transitions import TransitionPlanner
from fpjax.planning.validate import wrist_side


@dataclass(frozen=True)
class Exits:
    """What `Planner.plan` asks of a tool-path's plan for the motion to come, where some candidate base
    allows (base.BasePlacer.place's accept test): joints that a laying can follow (`layable`), a clear way
    onto its first waypoint and off its last one (transitions.TransitionPlanner.way_off: where a transition
    arrives and leaves) and, when `timed`, a laying within the joints' velocity and acceleration limits
    (laying.LayingPlanner.peaks; stage2.plan_solution asks it once the motion check finds one too fast).
    `ways` and `follower` are the ones that plan the motion afterwards (their results kept for it:
    transitions.plan_motion)."""

    ways: TransitionPlanner  # on the plan's AIRs' base heights (`base_heights`)
    follower: LayingPlanner
    timed: bool = False


def base_heights(robot: Robot, airs) -> np.ndarray:
    """[n] m: each AIR's base top height, a fixed base's given one, a mobile base's the robot's."""
    return np.array([a.position[2] if not a.mobile else robot.base_size[2] for a in airs], np.float64)


def layable(xs: np.ndarray, chain, base_z: float, step_cap: float) -> bool:
    """Whether a tool-path's plan xs [M, 10] (base pose, joints, compaction per waypoint) moves its joints
    as a laying may: no joint changes more than step_cap (rad) between consecutive waypoints, and the wrist
    stays on one side of its singularity (validate.wrist_side never zero, never changing sign: crossing it,
    joints 4 and 6 spin however slowly the roller moves)."""
    q = xs[:, N_BASE : N_BASE + N_JOINTS]
    if len(q) > 1 and np.abs(np.diff(q, axis=0)).max() > step_cap:
        return False
    side = wrist_side(chain, q, xs[:, :N_BASE], base_z)
    return bool(np.all(side > 0) or np.all(side < 0))


@dataclass
class SoFar:
    """A plan as far as the step being solved, for `Planner._make_room`."""

    step: int
    x: np.ndarray  # [n, 10] every AIR's pose as the step sees it now
    bases: np.ndarray  # [T, n, 3]: the plan's bases and joints, filled before `step`
    joints: np.ndarray  # [T, n, 6]
    visiting: set  # the AIRs with a waypoint at `step`
    moved: set  # those of them that have taken it already
    plans: dict  # AIR -> (tool-path, [M, 10]): its plan of its present tool-path
    steps_of: dict  # (AIR, tool-path) -> [M] the step of each waypoint (`visit_steps`)
    latest: list  # per AIR, [T] (tool-path, waypoint) of its latest visit at or before each step
    sequences: tuple  # per AIR, its tool-paths in order
    base_z: np.ndarray  # [n] m
    mobile: tuple  # [n] bool


@dataclass
class PlanResult:
    timeline: Timeline
    bases: np.ndarray  # [T, n, 3] base pose of every AIR at every step
    joints: np.ndarray  # [T, n, 6]
    waypoint_of: list[list[tuple[int, int] | None]]  # [T][n]: (tool-path, m) of active AIRs
    base_z: np.ndarray  # [n]
    # unreached waypoints: step, air, toolpath, waypoint, and why (`Planner.why_unreached`)
    failures: list[dict] = field(default_factory=list)
    seconds: dict[str, float] = field(default_factory=dict)  # start poses, steps (placing: the first waypoints'), total
    placements: int = 0  # tool-paths whose base was placed (first waypoints)
    placed_by: dict[str, int] = field(default_factory=dict)  # placements by how they were found (base.Placement.how)
    waits: dict[str, float] = field(default_factory=dict)  # tool-path id -> s added before its start

    @property
    def base_moves(self) -> int:
        """Steps at which some AIR's base pose changed."""
        return int(np.sum(np.any(np.abs(np.diff(self.bases, axis=0)) > 1e-12, axis=(1, 2))))

    def waypoint_labels(self, instance: Instance) -> list[list[str | None]]:
        return [[None if v is None else f"{instance.ids[v[0]]}/{v[1]}" for v in row] for row in self.waypoint_of]


def plan_data(result: PlanResult, planner: Planner, airs, instance_ref: str, instance_file, allocation_ref: str):
    """The plan as the file holds it (fpjax.plan_file.PlanData)."""
    from fpjax.plan_file import PlanData

    T = len(result.waypoint_of)
    return PlanData(
        instance_ref,
        instance_file,
        allocation_ref,
        tuple(airs),
        [[planner.instance.ids[k] for k in seq] for seq in result.timeline.sequences],
        planner.robot,
        tuple(planner.problem.limits.deformation),
        result.base_z,
        result.timeline.times[:T],
        result.bases,
        result.joints,
        result.waypoint_labels(planner.instance),
        None,
        waits=dict(result.waits),
    )


DEFAULT_CONFIG = PlannerConfig()


def visit_steps(tl: Timeline, n: int):
    """({(air, tool-path): [M] the step of each of its waypoints}, per AIR [T] (tool-path, waypoint) of its
    latest visit at or before each step, (-1, 0) before its first)."""
    steps_of: dict[tuple[int, int], list[int]] = {}
    latest = [[(-1, 0)] * len(tl.visits) for _ in range(n)]
    last = [(-1, 0)] * n
    for t, visits in enumerate(tl.visits):
        for v in visits:
            steps_of.setdefault((v.air, v.path), []).append(t)
            last[v.air] = (v.path, v.waypoint)
        for j in range(n):
            latest[j][t] = last[j]
    return steps_of, latest


def _reach(robot: Robot) -> float:
    """Base top to the roller's centre with every joint at zero (the arm's length)."""
    from fpjax.kinematics.fk import rest_transforms

    return float(np.linalg.norm(rest_transforms(robot.chain)[-1, :3, 3]))


def _violation(problem: StepProblem, x, params):
    return violation_of(problem.inequality(x, params), problem.equality(x, params))


class Planner:
    """Compiled once per robot and scene; `plan` runs any allocation of that instance."""

    def __init__(
        self,
        instance: Instance,
        mesh,
        robot: Robot,
        config: PlannerConfig = DEFAULT_CONFIG,
        scene: Scene | None = None,
    ):
        """`mesh`: the part's (trimesh) or None (the tool-paths' tow bands stand for it); `config`: every
        setting of Stage 2 (planning/config.py); `scene`: a scene built already (build_scene)."""
        self.instance, self.robot, self.config = instance, robot, config
        self.scene = scene or build_scene(instance, mesh, _reach(robot), float(np.max(robot.spheres.radii)))
        self.problem = StepProblem(robot, self.scene, config.limits)
        reach_count = instance.waypoints.shape[1]  # the instance's most waypoints: tool-paths are padded to it
        self.solver = StepSolver(self.problem, reach_count=reach_count, config=config.solver)
        p = self.problem
        # The batched whole-tool-path check: for the closed form's arms, and for others when asked
        # (PathCheckConfig.numerical); else they are placed by the serial search alone.
        batched = p.arm.closed_form or config.check.numerical
        self.checker = PathChecker(p, reach_count, config.check) if batched else None
        self._violation = jit_with_fields(p, _violation)
        self._directions = {}

    def warm_up(self, n_airs: int, seed: int = 0) -> None:
        """Call every compiled kernel `plan` uses, once, with the shapes a plan of `n_airs` AIRs gives
        them (at the first tool-path's first waypoint): with JAX's persistent compilation cache on, a
        later Planner of the same part and robot then reads them from disk instead of compiling."""
        s, p = self.solver, self.problem
        w, nm, d = self.path_arrays(0)
        base_z = np.float64(self.robot.base_size[2])  # as `plan` passes it: a numpy scalar, not a weak float
        placer = BasePlacer(s, seed, self.checker, self.config.placement)
        base = base_guess(placer.center, w[0], self.config.placement)
        q = np.zeros(N_JOINTS)
        others = np.full(((n_airs - 1) * len(self.robot.spheres.radii), 3), FAR) if n_airs > 1 else None
        params = s.params(w[0], nm[0], d[0], q, base, base_z, others)
        x0 = jnp.asarray(np.concatenate([base, q, [1.0]]))
        lower, upper = p.bounds(base, base_free=False)
        s.solve_step(x0, lower, upper, params)
        self._violation(x0, params)
        s.centers(x0, base_z)
        s.path_centers(np.repeat(np.asarray(x0)[None], len(w), axis=0), base_z)
        free_lower, free_upper = p.bounds(base, base_free=True)
        search = s.params(w[0], nm[0], d[0], q, base, base_z, others, w_joint=0.0, w_base=1.0, reach=(w, nm, d))
        placer.search(jax.random.key(seed), x0[:-1], free_lower, free_upper, search)
        if self.checker is not None:
            for count, compactions in ((8, 1), (64, 1), (64, 3), (1, 3)):
                self.checker(np.repeat(base[None], count, axis=0), q, w, nm, d, params, compactions)
            ws = self.scene.workspace
            box = [jnp.asarray([ws[0, 0], ws[1, 0], -np.pi]), jnp.asarray([ws[0, 1], ws[1, 1], np.pi])]
            placer.search_bases(
                jax.random.key(seed),
                jnp.asarray(base),
                jnp.asarray(base),
                *box,
                self.checker.arguments(q, w, nm, d, params),
            )

    def path_arrays(self, k: int):
        """Waypoints, normals and laying directions [M_k, 3] of tool-path k."""
        if k not in self._directions:
            inst = self.instance
            m = int(inst.waypoint_mask[k].sum())
            w, n = inst.waypoints[k, :m], inst.normals[k, :m]
            self._directions[k] = (w, n, laying_directions(w, n))
        return self._directions[k]

    def plan(
        self,
        airs: tuple[AIRSpec, ...],
        sequences: list[list[str]],
        seed: int = 0,
        progress=None,
        max_steps: int | None = None,
        waits: dict[str, float] | None = None,
        exits: Exits | None = None,
    ) -> PlanResult:
        """Every step (or the first `max_steps`) of `sequences` (per AIR, tool-path ids in order); `waits`
        {tool-path id: s}: time added before those tool-paths' starts (the schedule shifted so, timeline.py);
        `progress(tool-paths finished)` is called after each step. `exits`: what a tool-path's plan must
        allow of the motion to come (`Exits`); None: nothing is asked."""
        t0 = time.perf_counter()
        inst, robot, s = self.instance, self.robot, self.solver
        placement = self.config.placement
        placer = BasePlacer(s, seed, self.checker, placement)
        alone = BasePlacer(s, seed, self.checker, placement)  # for failures only: `placer`'s state stays
        waits = dict(waits or {})
        tl = build_timeline(inst, airs, sequences, {inst.index[pid]: w for pid, w in waits.items()})
        n = len(airs)
        base_z = base_heights(robot, airs)
        x = np.zeros((n, N_BASE + N_JOINTS + 1))
        centers = np.full((n, robot.spheres.radii.shape[0], 3), 1e3)  # absent AIRs are far away
        path_plan: dict[int, np.ndarray] = {}  # air -> [M, 10] planned solutions of its present tool-path
        plan_of: dict[int, int] = {}  # air -> the tool-path of path_plan[air]
        failures = []
        placed_by: dict[str, int] = {}
        steps_of, latest = visit_steps(tl, n)
        if exits is not None and not np.array_equal(exits.ways.base_z, base_z):
            raise ValueError(f"Exits' base heights {exits.ways.base_z} are not the AIRs' {base_z}")
        times_of: dict[int, list[float]] = {}  # tool-path -> its waypoints' step times, s
        for t, visits in zip(tl.times, tl.visits):
            for v in visits:
                times_of.setdefault(v.path, []).append(float(t))
        step_cap = self.config.check.max_step * self.config.limits.joint_cap

        def accept(i, k):
            if exits is None:
                return None
            ways = exits.ways
            normals = inst.path_normals[k]

            def executable(xs):  # [M, 10]: laid as a chain may, with a clear way onto it and off it
                if not layable(xs, robot.chain, base_z[i], step_cap):
                    return False
                if not all(ways.way_off(xs[j, : N_BASE + N_JOINTS], normals[j], i)[1] for j in (0, -1)):
                    return False
                if not exits.timed:
                    return True
                peaks = exits.follower.peaks(
                    k, times_of[k], xs[:, : N_BASE + N_JOINTS], base_z[i], inst.path_waypoints, inst.path_normals
                )
                return max(peaks) <= 1.0 + RATIO_TOLERANCE

            return executable

        def others(i):
            return np.concatenate([centers[j] for j in range(n) if j != i], axis=0) if n > 1 else None

        def set_pose(i, xi):
            x[i] = xi
            centers[i] = np.asarray(s.centers(jnp.asarray(xi), base_z[i]))

        def place(i, k, base_prev, q_prev):
            w, nm, d = self.path_arrays(k)
            got = placer.place(base_prev, q_prev, base_z[i], airs[i].mobile, others(i), w, nm, d, accept(i, k))
            placed_by[got.how] = placed_by.get(got.how, 0) + 1
            if got.path is not None:
                path_plan[i] = np.asarray(got.path.x)
                plan_of[i] = k
            else:
                path_plan.pop(i, None)
                plan_of.pop(i, None)
            return got

        # Start poses: each AIR at its first tool-path's first waypoint.
        for i, seq in enumerate(tl.sequences):
            if not seq:  # an AIR with nothing to lay stands upright, parked 1 m beyond the workspace
                parked = (
                    [self.scene.workspace[0, 1] + 1.0 + i, 0.0, 0.0]
                    if airs[i].mobile
                    else [*airs[i].position[:2], airs[i].yaw]
                )
                set_pose(i, np.concatenate([parked, np.zeros(N_JOINTS), [0.0]]))
                continue
            w0 = self.path_arrays(seq[0])[0][0]
            if airs[i].mobile:
                base = base_guess(placer.center, w0, placement)
            else:
                base = np.array([*airs[i].position[:2], airs[i].yaw])
            n0 = self.path_arrays(seq[0])[1][0]
            q = arm_guesses(self.problem, base, base_z[i], w0, n0, np.zeros(N_JOINTS), placement)[1]
            got = place(i, seq[0], base, q)
            set_pose(i, got.x)
        t_first = time.perf_counter()

        T = len(tl.times) if max_steps is None else min(max_steps, len(tl.times))
        bases, joints = np.zeros((T, n, 3)), np.zeros((T, n, N_JOINTS))
        waypoint_of = []
        done_paths, placements, placing = 0, 0, 0.0
        for step, visits in enumerate(tl.visits[:T]):
            row = [None] * n
            moved = set()
            for v in visits:
                i, k, m = v.air, v.path, v.waypoint
                w, nm, d = self.path_arrays(k)
                done_paths += v.last
                if v.first:
                    placements += 1
                    t_place = time.perf_counter()
                    got = place(i, k, x[i, :N_BASE], x[i, N_BASE : N_BASE + N_JOINTS])
                    placing += time.perf_counter() - t_place
                    xi, ok = got.x, got.found
                    if ok:
                        xi = path_plan[i][0]
                else:
                    xi, ok = self._follow(i, k, m, x[i], path_plan.get(i), base_z[i], others(i), w, nm, d)
                if not ok:
                    laying = {u.air for u in visits}  # the AIRs with a waypoint at this step
                    mobile, planned = airs[i].mobile, path_plan.get(i)
                    why, pose, path = self._diagnose(
                        alone, i, m, x[i], base_z[i], mobile, centers, laying, planned, w, nm, d
                    )
                    blockers = [b["air"] for b in why["by"]] if why["reason"] == "blocked" else []
                    if len(blockers) == 1:
                        j = blockers[0]
                        plans = {a: (plan_of[a], path_plan[a]) for a in path_plan}
                        sf = SoFar(
                            step, x, bases, joints, laying, moved, plans,
                            steps_of, latest, tl.sequences, base_z, tuple(a.mobile for a in airs),
                        )  # fmt: skip
                        mover, room = j, self._make_room(j, i, pose, path, k, m, sf)
                        kj, mj = latest[j][step]
                        if room is None and m > 0 and kj >= 0:
                            # j cannot step out of i's way: i's tool-path laid again from its first waypoint
                            # instead, clear of j where it stands at this step and then along its plan.
                            pose_j = x[j]
                            if j in laying and j not in moved and plan_of.get(j) == kj:
                                pose_j = path_plan[j][mj]
                            mover, room = i, self._make_room(i, j, pose_j, None, kj, mj, sf)
                        if room is not None:
                            kr, chain, start, poses, now = room
                            bases[start:step, mover] = poses[:, :N_BASE]
                            joints[start:step, mover] = poses[:, N_BASE : N_BASE + N_JOINTS]
                            set_pose(mover, now)
                            path_plan[mover] = chain
                            plan_of[mover] = kr
                            # The rewritten rows lay each of their waypoints: failures there are gone.
                            failures[:] = [f for f in failures if not (f["air"] == mover and start <= f["step"] < step)]
                            xi, ok = (pose, True) if mover == j else (now, True)
                            if mover == j and path is not None:
                                path_plan[i] = path
                                plan_of[i] = k
                if not ok:
                    failures.append({"step": step, "air": i, "toolpath": inst.ids[k], "waypoint": m, **why})
                set_pose(i, xi)
                moved.add(i)
                row[i] = (k, m)
            bases[step], joints[step] = x[:, :N_BASE], x[:, N_BASE : N_BASE + N_JOINTS]
            waypoint_of.append(row)
            if progress is not None:
                progress(done_paths)
        bases[..., 2] = np.arctan2(np.sin(bases[..., 2]), np.cos(bases[..., 2]))
        t_end = time.perf_counter()
        seconds = {"start_poses": t_first - t0, "steps": t_end - t_first, "placing": placing, "total": t_end - t0}
        return PlanResult(tl, bases, joints, waypoint_of, base_z, failures, seconds, placements, placed_by, waits)

    def why_unreached(self, placer, i, m, x_prev, base_z, mobile, centers, laying, planned, w, nm, d) -> dict:
        """Why AIR i found no pose for waypoint m of a tool-path (waypoints, normals, laying directions
        w, nm, d [M, 3]) at a step: x_prev [10] its pose before the step, centers [n, S, 3] every AIR's
        spheres as the step saw them, `laying` the AIRs active at the step, `planned` [M, 10] its plan of the
        tool-path or None; `placer` a BasePlacer whose state may change. Returns one of
        - {"reason": "out of reach", "of": "every base"}: a mobile AIR's waypoint whose wrist arc lies wholly
          above or below the arm's stretch from any base pose (`beyond_every_base`): proven;
        - {"reason": "out of reach", "of": "its base"}: beyond the arm's stretch from the base the AIR lays
          the tool-path from (a fixed base, or a mobile one's base placed at the first waypoint): proven;
        - {"reason": "blocked", "by": [{"air": j, "laying": bool}]}: with every other AIR away (their
          spheres parked far off) a pose is found (at a first waypoint: a base that lays the whole
          tool-path), and the AIRs j come within the solver's clearance margin of it, laying at the step
          or holding their pose;
        - {"reason": "no solution found"}: neither; not proven out of reach."""
        return self._diagnose(placer, i, m, x_prev, base_z, mobile, centers, laying, planned, w, nm, d)[0]

    def _diagnose(self, placer, i, m, x_prev, base_z, mobile, centers, laying, planned, w, nm, d):
        """`why_unreached`'s answer, the pose [10] found with the other AIRs away (None if none) and, at a first
        waypoint, that placement's plan of the tool-path [M, 10] (else None)."""
        problem = self.problem
        frames = problem.reach_targets(w[m : m + 1], nm[m : m + 1], d[m : m + 1])
        pitch = np.radians(problem.limits.pitch_deg)
        if mobile and beyond_every_base(problem.arm, base_z, frames, pitch):
            return {"reason": "out of reach", "of": "every base"}, None, None
        placing = m == 0 and mobile  # x_prev's base is the last tool-path's, not this one's
        if not placing and not within_reach(problem.arm, x_prev[:N_BASE], base_z, frames, pitch):
            return {"reason": "out of reach", "of": "its base"}, None, None
        n = len(centers)
        if n == 1:
            return {"reason": "no solution found"}, None, None
        far = np.full(((n - 1) * centers.shape[1], 3), FAR)
        if m == 0:
            got = placer.place(x_prev[:N_BASE], x_prev[N_BASE : N_BASE + N_JOINTS], base_z, mobile, far, w, nm, d)
            ok, path = got.found, (np.asarray(got.path.x) if got.found else None)
            pose = path[0] if ok else None
        else:
            (pose, ok), path = self._follow(i, None, m, x_prev, planned, base_z, far, w, nm, d), None
        if not ok:
            return {"reason": "no solution found"}, None, None
        mine = np.asarray(self.solver.centers(jnp.asarray(pose), base_z))
        by = [
            {"air": j, "laying": j in laying}
            for j in range(n)
            if j != i and self._gap(mine, centers[j]) < CLEARANCE_MARGIN
        ]
        return ({"reason": "blocked", "by": by}, pose, path) if by else ({"reason": "no solution found"}, pose, path)

    def _make_room(self, j, i, pose_i, path_i, k_i, m_i, sf: SoFar):
        """AIR j is in the way of AIR i's pose_i [10] at waypoint m_i of its tool-path k_i at step `sf.step`
        (path_i [M_i, 10]: i's plan of that tool-path when m_i is its first waypoint, else None). j's present
        tool-path (the one it lays, or laid last and holds the last pose of; before its first, that one) is
        laid again from its first waypoint: the batched check from j's base and, mobile, 63 others (around
        it, `local_bases`, and around the tool-path, `ring_guesses`), each waypoint against every other AIR
        where it stands at the step j takes that pose and at the last step j holds it (as planned before
        `sf.step`; from it on, i at pose_i and then along its plan, the others along theirs). A complete
        chain is kept when every pose j takes from that tool-path's first step (or step 0: an AIR holds its
        first tool-path's first pose before it) to `sf.step` clears every other AIR at that step by the
        clearance margin; bases nearest j's come first, and the farther ones are checked only when none
        of the nearest few is kept (`nearest_groups`). The later steps solve j's waypoints against the new
        chain, as any plan. Returns (j's tool-path, the chain [M, 10], the first step rewritten, j's pose at
        each step from it to before `sf.step` [., 10], j's pose at `sf.step` [10]) or None."""
        if self.checker is None or not sf.sequences[j]:
            return None
        s, n, step = self.solver, len(sf.x), sf.step
        at = step if j in sf.moved else step - 1  # the latest step whose pose of j is settled
        kj = sf.latest[j][at][0] if at >= 0 else -1
        first = kj == -1 or kj == sf.sequences[j][0]
        kj = sf.sequences[j][0] if kj == -1 else kj
        js = sf.steps_of[j, kj]
        start = 0 if first else js[0]
        later = sf.sequences[j].index(kj) + 1
        stop = sf.steps_of[j, sf.sequences[j][later]][0] if later < len(sf.sequences[j]) else len(sf.latest[j])
        ki = sf.steps_of[i, k_i]
        if stop <= step:  # j places its next tool-path at this step, after i: not held in the way
            return None
        w, nm, d = self.path_arrays(kj)
        seen = {}

        def spheres(xa, a):
            key = (a, np.asarray(xa).tobytes())
            if key not in seen:
                seen[key] = np.asarray(s.centers(jnp.asarray(xa), sf.base_z[a]))
            return seen[key]

        own = path_i if path_i is not None else (sf.plans[i][1] if sf.plans.get(i, (None,))[0] == k_i else None)

        def pose_at(a, t):  # every AIR but j at step t: as planned before `step`; from it on, as expected
            if t < step:
                return np.concatenate([sf.bases[t, a], sf.joints[t, a], [0.0]])
            if a == i:
                c = bisect_right(ki, t) - 1
                if c == m_i or own is None:
                    return pose_i
                return own[c] if sf.latest[i][t][0] == k_i else own[-1]
            kp, mp = sf.latest[a][t]
            ahead = t > step or (a in sf.visiting and a not in sf.moved)  # its pose there not settled yet
            if ahead and a in sf.plans and sf.plans[a][0] == kp:
                return sf.plans[a][1][mp]
            return sf.x[a]

        def others_at(t):
            return np.stack([spheres(pose_at(a, t), a) for a in range(n) if a != j])  # [n - 1, S, 3]

        radii = self.robot.spheres.radii
        # The steps whose poses are settled, this one's included, are checked here; later ones are solved as
        # the plan comes to them, against j's new chain.
        window = range(start, step + 1)
        around = np.stack([others_at(t) for t in window])  # [T, n - 1, S, 3]
        # Each waypoint's pose against the others where they stand when j takes it and when j leaves it
        # (its last step held; for the last waypoint, this step at most).
        held = [start] + list(js[1:])
        left = [u - 1 for u in js[1:]] + [max(js[-1], min(step, stop - 1))]
        per_waypoint = np.stack([np.concatenate([others_at(a), others_at(b)]) for a, b in zip(held, left)])
        per_waypoint = per_waypoint.reshape(len(js), -1, 3)
        base = sf.x[j, :N_BASE]
        q_before = sf.joints[start - 1, j] if start > 0 else sf.x[j, N_BASE : N_BASE + N_JOINTS]
        params = s.params(w[0], nm[0], d[0], q_before, base, sf.base_z[j], per_waypoint[0])
        params = params._replace(others=jnp.asarray(per_waypoint))
        candidates = [base]
        if sf.mobile[j]:  # its base, then bases around it and a ring around the tool-path: 64 in all
            ws, placement = self.scene.workspace, self.config.placement
            centre = self.problem.scene.part_points[:, :2].mean(axis=0)
            more = local_bases(base, w[0], placement) + ring_guesses(centre, w.mean(axis=0), placement)
            candidates += list(inside_workspace(more, ws))
        candidates = np.array(candidates)
        distance = np.linalg.norm(candidates[:, :2] - base[:2], axis=1)
        index = np.array([max(bisect_right(js, t) - 1, 0) for t in window])  # j's waypoint at each step
        for group in nearest_groups(distance, self.config.placement.nearest_first):
            got = self.checker(candidates[group], q_before, w, nm, d, params, compactions=3)
            for c in sorted(np.flatnonzero(complete_chains(got)), key=lambda c: distance[group[c]]):
                chain = np.asarray(got.x[c])
                mine = s.path_centers(chain, sf.base_z[j])[index]  # [T, S, 3]
                gaps = cross_clearances(mine[:, None], radii, around, radii)
                if float(jnp.min(gaps)) >= CLEARANCE_MARGIN - FEASIBLE:
                    poses = chain[index[: step - start]]
                    return kj, chain, start, poses, chain[index[step - start]]
        return None

    def _gap(self, a, b) -> float:
        """m: the least clearance between two AIRs' spheres (centres a, b [S, 3])."""
        radii = self.robot.spheres.radii
        return float(jnp.min(cross_clearances(a, radii, b, radii)))

    def _follow(self, i, k, m, x_prev, planned, base_z, others, w, nm, d):
        """Waypoint m > 0 of tool-path k, the base pinned: the tool-path's plan if it is still clear, else a
        re-solve from it, from the previous pose, then from the reaching guesses."""
        s = self.solver
        base = x_prev[:N_BASE]
        q_prev = x_prev[N_BASE : N_BASE + N_JOINTS]
        params = s.params(w[m], nm[m], d[m], q_prev, base, base_z, others)
        lower, upper = self.problem.bounds(base, base_free=False)
        starts = []
        if planned is not None:
            cand = planned[m]
            if np.allclose(cand[:N_BASE], base) and float(self._violation(jnp.asarray(cand), params)) <= FEASIBLE:
                return cand, True
            starts.append(cand)
        starts.append(x_prev)
        guesses = arm_guesses(self.problem, base, base_z, w[m], nm[m], q_prev, self.config.placement)
        starts += [np.concatenate([base, q, [1.0]]) for q in guesses[1:]]
        best, best_v = x_prev, np.inf
        for x0 in starts:
            sol = s.solve_step(jnp.asarray(x0), lower, upper, params)
            if feasible(sol):
                return np.asarray(sol.x), True
            if float(sol.violation) < best_v:
                best, best_v = np.asarray(sol.x), float(sol.violation)
        return best, False
