"""Where a mobile AIR's base stands for a tool-path, and its pose at the first waypoint (MODEL.md, [14]).

For an arm the closed-form inverse kinematics fits, candidate bases are first checked for the whole
tool-path in batched calls (planning/candidates.py), first success wins:
a. the previous base pose alone (no base motion), at three compactions;
b. (mobile) `local_bases` around the previous base and the ring of `ring_guesses` around the tool-path,
   nearest first, a few at a time (`_nearest_first`): of those that lay the whole tool-path, the least base motion of
   Eq. 14, then the smallest joint change along it; then the bases between that one and the previous one
   (`shorter`), in one call.
   When none lays it: the two that lay the most, moved `shifts` away from and towards the first waypoint
   they fail; then the ring farther out (`far_scales`, `far_bearings_deg`); then the candidates of b at
   three compactions;
c. (mobile) evosax's CMA-ES over the base pose, each generation's population scored by that batched check
   (fitness: the base motion plus `lead_penalty` times the share of the waypoints not laid), from the
   candidate of b that lays the most.
(The names in backquotes are `PlacementConfig`'s settings, planning/config.py.)
Every candidate is kept inside the workspace, as the solver's box keeps a base.
The tool-path's plan is then the checked chain of exact poses. When none of these plans the whole
tool-path (or the arm has no closed form), the serial search below runs. Its order of candidates, first
success wins:
1. the previous base pose (no base motion), from the previous joints, the reaching guesses and the
   inverse kinematics of the tool-path (`ik_guesses`; for a fixed base, and for an arm not built like
   fpjax-6dof, before the reaching guesses);
2. a global search with evosax's CMA-ES over base pose and joints (fitness: the base motion of Eq. 14
   plus a large penalty on the squared constraint violations at the first waypoint), started at the
   previous base and, as a second run, at a base straight out from the waypoint; its best few
   distinct candidates are polished by the solver (base motion first, then joint motion with the base
   pinned).
3. a ring of bases around the tool-path (`ring_guesses`), nearest the previous base first, with the
   reach rows and placing margins below, then without them;
4. the base of the candidate that planned the most waypoints, moved away from and towards the first
   waypoint it failed (`shifts`).
A candidate succeeds when the whole tool-path is reachable from it: `solve_path` plans every waypoint
with the base pinned, against the other AIRs' present poses. A base from which some waypoint is
certainly out of the arm's reach is skipped unsolved. A fixed base has only candidate 1. When no
candidate plans the whole tool-path, the one that plans the most waypoints from the first is used (the
other AIRs move on meanwhile; each step re-solves against their poses at that step).
With an `accept` test (the planner's, planner.Exits: joints a laying can follow, a clear way onto the
first waypoint and off the last, the laying within the joints' limits), a whole-tool-path plan that
fails it does not win: the search goes on, and when no candidate passes, the first such plan is used (as
without the test).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache, partial
from itertools import chain

import jax
import jax.numpy as jnp
import numpy as np
from evosax.algorithms import CMA_ES

from fpjax.kinematics.ik import bend_slack, roller_solutions
from fpjax.kinematics.reach import beyond_every_base, within_reach
from fpjax.planning.candidates import PathCheck, PathCheckConfig, PathChecker, check_paths
from fpjax.planning.config import DEFAULT_PLACEMENT, PlacementConfig
from fpjax.planning.problem import (
    ANGLE_MARGIN,
    BASE_TRANSLATION_CAP,
    BASE_YAW_CAP,
    N_BASE,
    N_JOINTS,
    StepProblem,
    jit_with_fields,
)
from fpjax.planning.steps import FEASIBLE, PathSolution, StepSolver, feasible


@dataclass(frozen=True)
class Placement:
    x: np.ndarray  # [10] the first waypoint's solution
    path: object  # Solution [M] of the tool-path from that base (None when none was found)
    found: bool  # the first waypoint is placed; `path` may lay only part of the tool-path (see `place`): it is
    # whole when its largest violation is within FEASIBLE
    candidates_tried: int
    how: str = "serial"  # "previous", "candidates", "search" (the batched check's a, b, c) or "serial"


def base_motion(bases, base_prev, xp=np):
    """[C]: Eq. 14's base motion of each base [C, 3] from `base_prev` [3] (`xp`: numpy or jax.numpy)."""
    bases = xp.reshape(xp.asarray(bases, np.float64), (-1, N_BASE))
    dxy = xp.linalg.norm(bases[:, :2] - base_prev[:2], axis=1) / BASE_TRANSLATION_CAP
    dyaw = xp.abs(xp.arctan2(xp.sin(bases[:, 2] - base_prev[2]), xp.cos(bases[:, 2] - base_prev[2]))) / BASE_YAW_CAP
    return xp.maximum(dxy, dyaw)


def local_bases(base_prev, point, config: PlacementConfig = DEFAULT_PLACEMENT) -> list[np.ndarray]:
    """Bases `config.local_steps` away from `base_prev` [3] at `config.local_bearings_deg` from the direction
    towards `point` [3], the yaw kept or turned `config.local_turn` towards the point's bearing: 2 x steps x
    bearings bases [3]."""
    base_prev = np.asarray(base_prev, np.float64)
    toward = np.asarray(point[:2]) - base_prev[:2]
    angle = np.arctan2(toward[1], toward[0])
    turn = config.local_turn * np.sign(np.arctan2(np.sin(angle - base_prev[2]), np.cos(angle - base_prev[2])) or 1.0)
    out = []
    for step in config.local_steps:
        for bearing in np.radians(config.local_bearings_deg):
            xy = base_prev[:2] + step * np.array([np.cos(angle + bearing), np.sin(angle + bearing)])
            out += [np.array([*xy, base_prev[2]]), np.array([*xy, base_prev[2] + turn])]
    return out


def _wrap(a):
    return np.arctan2(np.sin(a), np.cos(a))


def arm_guesses(
    problem: StepProblem, base, base_z, waypoint, normal, q_prev, config: PlacementConfig = DEFAULT_PLACEMENT
) -> list[np.ndarray]:
    """Starting joints: the previous ones, then reaching poses from planar inverse kinematics of the arm
    (joint 1 turned to the wrist; shoulder, elbow and wrist bends in that vertical plane putting the wrist
    where the roller needs it, approaching along -n or leant `config.lean_deg` towards the vertical; elbow
    forward and back), each with the roller's axis in four directions (the orientation constraints pick
    one), then the fixed reaching pose."""
    arm = problem.arm
    shoulder0, a, b, tool = arm.shoulder, arm.upper, arm.forearm, arm.tool
    c, s = np.cos(base[2]), np.sin(base[2])
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    shoulder = np.array([base[0], base[1], base_z]) + rot @ shoulder0
    normal = np.asarray(normal, float)
    centre = np.asarray(waypoint) + problem.roller_lift * normal
    lower, upper = problem.robot.lower, problem.robot.upper
    out = [np.asarray(q_prev, float)]
    bearing = 0.0
    for lean in (0.0, np.radians(config.lean_deg)):
        side = np.cross(normal, [0.0, 0.0, 1.0])
        if lean and np.linalg.norm(side) < 1e-6:
            continue  # a vertical normal: leaning changes nothing
        approach = -normal
        if lean:  # rotate -n towards -z by `lean`, in the plane of n and z
            k = side / np.linalg.norm(side)
            approach = (
                approach * np.cos(lean) + np.cross(k, approach) * np.sin(lean) + k * (k @ approach) * (1 - np.cos(lean))
            )
            if approach[2] > -normal[2]:  # turned the wrong way: towards the horizontal
                approach = (
                    -normal * np.cos(lean)
                    - np.cross(k, -normal) * np.sin(lean)
                    + k * (k @ -normal) * (1 - np.cos(lean))
                )
        wrist = centre - tool * approach
        bearing = _wrap(np.arctan2(wrist[1] - shoulder[1], wrist[0] - shoulder[0]) - base[2])
        heading = np.array([np.cos(base[2] + bearing), np.sin(base[2] + bearing)])
        rho, dz = float(heading @ (wrist[:2] - shoulder[:2])), float(wrist[2] - shoulder[2])
        d = np.clip(np.hypot(rho, dz), abs(a - b) + 1e-6, a + b - 1e-6)
        tool_tilt = np.arctan2(float(heading @ approach[:2]), float(approach[2]))  # from +z, forward positive
        for elbow in (1.0, -1.0):
            q3 = elbow * np.arccos(np.clip((d * d - a * a - b * b) / (2 * a * b), -1.0, 1.0))
            q2 = np.arctan2(rho, dz) - np.arctan2(b * np.sin(q3), a + b * np.cos(q3))
            q5 = _wrap(tool_tilt - q2 - q3)
            for q6 in (0.0, np.pi / 2, -np.pi / 2, np.pi):
                out.append(np.clip(np.array([bearing, q2, q3, 0.0, q5, q6]), lower, upper))
    q = np.array(config.reach_guess, float)
    q[0] = bearing
    out.append(q)
    return out


def ik_guesses(
    problem: StepProblem, base, base_z, frames, q_prev, config: PlacementConfig = DEFAULT_PLACEMENT
) -> list[np.ndarray]:
    """Up to `config.ik_guesses` joint vectors that lay a tool-path's first waypoint exactly from `base`
    (inverse kinematics, kinematics/ik.py, over sampled pitches), each from a family of
    solutions (elbow, arm turned back, wrist bend, roller axis) that stays within the joint limits at
    every waypoint of the tool-path, so that following it on does not have to change branch: first the
    one nearest `q_prev`, then those farthest inside the limits of joints 2, 3 and 5 along the path.
    `frames` [M, 3, 3]: the tool-path's wrist arcs (`problem.reach_targets`). Collisions are left to the solver."""
    c, s = np.cos(base[2]), np.sin(base[2])
    to_base = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world to base_top axes
    frames = np.array(frames, float)
    frames[:, 0] -= np.array([base[0], base[1], base_z])
    frames = frames @ to_base.T
    pitch = np.radians(problem.limits.pitch_deg) - 10 * ANGLE_MARGIN
    q, _ = roller_solutions(problem.arm, frames, np.linspace(-pitch, pitch, config.ik_pitches))  # [M, P, S, 6]
    margin = np.radians(config.ik_margin_deg)
    lower, upper = problem.robot.lower + margin, problem.robot.upper - margin
    slack = bend_slack(q, lower, upper, xp=np)  # [M, P, S]
    path_slack = np.min(np.max(slack, axis=1), axis=0)  # [S]: the family's worst waypoint, best pitch each
    first = q[0]  # [P, S, 6]
    candidates = [(family, int(np.argmax(slack[0, :, family]))) for family in np.flatnonzero(np.isfinite(path_slack))]
    if not candidates:
        return []
    nearest = min(candidates, key=lambda c: np.max(np.abs(first[c[1], c[0]] - q_prev)))
    ranked = [nearest] + sorted(candidates, key=lambda c: -path_slack[c[0]])
    picked = []
    for family, p in ranked:
        if all(np.max(np.abs(first[p, family] - first[pp, ff])) > 1e-3 for ff, pp in picked):
            picked.append((family, p))
        if len(picked) == config.ik_guesses:
            break
    return [first[p, family] for family, p in picked]


def base_guess(scene_center, waypoint, config: PlacementConfig = DEFAULT_PLACEMENT) -> np.ndarray:
    """[3]: a base straight out from the part's centre [2] through the waypoint [3], `config.stand_off`
    away, facing it."""
    u = np.asarray(waypoint[:2]) - scene_center
    u = u / max(np.linalg.norm(u), 1e-9)
    xy = np.asarray(waypoint[:2]) + config.stand_off * u
    return np.array([xy[0], xy[1], np.arctan2(-u[1], -u[0])])


def ring_guesses(
    scene_center,
    point,
    config: PlacementConfig = DEFAULT_PLACEMENT,
    scales=(1.0, 0.8, 1.2),
    bearings_deg=(0.0, 30.0, -30.0, 60.0, -60.0),
) -> list[np.ndarray]:
    """Bases [3] facing `point` from `bearings_deg` either side of straight out from the part's centre,
    at `scales` times the stand-off (by default 15: up to 60 degrees, 0.8 to 1.2 times)."""
    u = np.asarray(point[:2]) - scene_center
    angle = np.arctan2(u[1], u[0])
    out = []
    for turn in np.radians(bearings_deg):
        for scale in scales:
            a = angle + turn
            xy = np.asarray(point[:2]) + scale * config.stand_off * np.array([np.cos(a), np.sin(a)])
            out.append(np.array([xy[0], xy[1], a + np.pi]))
    return out


def _cma_es(key, dim: int, population: int, std: float, generations: int, score):
    """evosax's CMA-ES in unit-scaled coordinates: `generations` of ask, `score` (u [population, dim] ->
    fitness [population]) and tell. Returns (the best u [dim], the mean [dim], a final sample [population,
    dim])."""
    es = CMA_ES(population_size=population, solution=jnp.zeros(dim))
    es_params = es.default_params.replace(std_init=std)

    def generation(state, key):
        k1, k2 = jax.random.split(key)
        u, state = es.ask(k1, state, es_params)
        state, _ = es.tell(k2, u, score(u), state, es_params)
        return state, None

    k0, k1, k2 = jax.random.split(key, 3)
    state = es.init(k0, jnp.zeros(dim), es_params)
    state, _ = jax.lax.scan(generation, state, jax.random.split(k1, generations))
    u, _ = es.ask(k2, state, es_params)
    return state.best_solution, state.mean, u


def _search(problem: StepProblem, key, mean, lower, upper, params, config: PlacementConfig):
    """CMA-ES over z = [base, joints] (the epigraph variable fixed at 0): [P, 9] final population and fitness."""
    lo, hi = lower[:-1], upper[:-1]
    scale = jnp.where(hi > lo, hi - lo, 1.0)

    def fitness(z):
        x = jnp.concatenate([z, jnp.zeros(1)])
        g = problem.inequality(x, params)[2 * N_JOINTS + 2 :]  # the constraints proper, not the epigraph rows
        h = problem.equality(x, params)
        motion = base_motion(z[:N_BASE], params.base_prev, xp=jnp)[0]
        return motion + config.penalty * (jnp.sum(jnp.maximum(g, 0.0) ** 2) + jnp.sum(h**2))

    def to_box(u):  # the search runs in unit-scaled coordinates, mapped into the box
        return jnp.clip(mean + u * scale, lo, hi)

    def score(u):
        return jax.vmap(fitness)(jax.vmap(to_box)(u))

    dim = N_BASE + N_JOINTS
    best, centre, u = _cma_es(key, dim, config.search_population, config.search_std, config.search_generations, score)
    z = jax.vmap(to_box)(jnp.concatenate([best[None], centre[None], u]))
    return z, jax.vmap(fitness)(z)


def _check_search(
    problem: StepProblem, key, mean, base_prev, lower, upper, args, config: PathCheckConfig, placement: PlacementConfig
):
    """CMA-ES over the base pose [3] from `mean`, unit-scaled in the box lower, upper [3], each population
    scored by the batched whole-tool-path check (`check_paths` with `args`, as `PathChecker.arguments` makes
    them) and the base motion from `base_prev`. Returns the final population [P, 3] (best, mean, then a
    sample)."""
    scale = upper - lower
    count = args[-2]

    def to_box(u):
        return jnp.clip(mean + u * scale, lower, upper)

    def score(u):
        bases = jax.vmap(to_box)(u)
        got = check_paths(problem, bases, *args, config=config)
        whole = jnp.isfinite(got.cost) & (got.violation.max(axis=1) <= FEASIBLE)
        laid = jnp.where(whole, count, jnp.minimum(got.lead, count - 1))
        return base_motion(bases, base_prev, xp=jnp) + placement.lead_penalty * (1.0 - laid / count)

    p = placement
    best, centre, u = _cma_es(key, N_BASE, p.check_population, p.check_std, p.check_generations, score)
    return jax.vmap(to_box)(jnp.concatenate([best[None], centre[None], u[:-2]]))


class BasePlacer:
    def __init__(
        self,
        solver: StepSolver,
        seed: int = 0,
        checker: PathChecker | None = None,
        config: PlacementConfig = DEFAULT_PLACEMENT,
    ):
        self.solver = solver
        self.problem = solver.problem
        self.config = config
        self.search = jit_with_fields(self.problem, partial(_search, config=config))
        self.checker = checker
        if checker is not None:
            check = partial(_check_search, config=checker.config, placement=config)
            self.search_bases = jit_with_fields(self.problem, check)
        self.key = jax.random.key(seed)
        self.center = self.problem.scene.part_points[:, :2].mean(axis=0)

    def _path_from(self, x, base, base_z, q_prev, others, wp, nm, dr, frames, ik_first: bool = False):
        """The first waypoint's joints (base pinned at `base`) and the whole tool-path, or None. The first
        waypoint is tried from the previous joints inside the placing margins, then within the full joint
        limits, then from every other start inside the margins, then within the full limits. A base
        from which some waypoint's wrist arc lies wholly outside the arm's reach is skipped at once (no
        joint angles reach it; pruning at the reach rows' 97 % lost tool-paths the arm lays at its limits).
        `frames`: the tool-path's wrist arcs (`problem.reach_targets`), the same for every candidate."""
        problem = self.problem
        if not within_reach(problem.arm, base, base_z, frames, np.radians(problem.limits.pitch_deg)):
            return None, 0
        s = self.solver
        full_lower, full_upper = self.problem.bounds(base, base_free=False)
        params = s.params(wp[0], nm[0], dr[0], q_prev, base, base_z, others)
        q_start = x[N_BASE : N_BASE + N_JOINTS]
        # The reaching guesses are planar inverse kinematics of an arm built like fpjax-6dof: for any other
        # arm they are rough, and its exact solutions go first too.
        ik_first = ik_first or not problem.arm.closed_form
        arm = arm_guesses(problem, base, base_z, wp[0], nm[0], q_start, self.config)
        guesses = [np.concatenate([base, q, [1.0]]) for q in arm]

        @cache
        def exact() -> list[np.ndarray]:
            qs = ik_guesses(problem, base, base_z, frames, q_start, self.config)
            return [np.concatenate([base, q, [1.0]]) for q in qs]

        def exact_starts():  # solved when first needed: an earlier start often plans the tool-path
            yield from exact()

        def attempts():
            # The previous joints within both bounds first (often all the placing guesses fail and the
            # previous joints within the full limits succeed), then every other start within each. A
            # fixed base has no other candidate: its exact solutions first. A mobile one tries them last
            # (measured: first, they made the dome's compiled plan 82 s instead of 69 s, in failed path
            # checks).
            yield True, guesses[0]
            yield False, guesses[0]
            for placing in (True, False):
                rest = chain(exact_starts(), guesses[1:]) if ik_first else chain(guesses[1:], exact_starts())
                for x0 in rest:
                    yield placing, x0

        paths_checked = 0
        tried = 0
        margins = {placing: self.problem.bounds(base, base_free=False, placing=placing) for placing in (True, False)}
        for placing, x0 in attempts():
            lower, upper = margins[placing]
            tried += 1
            sol = s.solve_step(jnp.asarray(x0), lower, upper, params)
            if not feasible(sol):
                continue
            path = s.solve_path(sol.x, full_lower, full_upper, params, wp, nm, dr)
            violation = np.asarray(path.violation)
            if violation.max() <= FEASIBLE:
                if self._accepted(path):
                    return path, tried
            else:
                self._keep_partial(path, violation)
            paths_checked += 1
            if paths_checked == self.config.paths_per_base:
                return None, tried
        return None, tried

    def _accepted(self, path) -> bool:
        """Whether a whole-tool-path plan passes `place`'s accept test; the first that fails is kept."""
        if self._accept is None or self._accept(np.asarray(path.x)):
            return True
        if self._unaccepted is None:
            self._unaccepted = path
        return False

    def _keep_partial(self, path, violation):
        """Remember the tool-path plan that lays the most waypoints from the first before one fails."""
        lead = int(np.argmax(violation > FEASIBLE))
        if lead > self._partial_lead:
            self._partial, self._partial_lead = path, lead

    def place(self, base_prev, q_prev, base_z, mobile: bool, others, wp, nm, dr, accept=None) -> Placement:
        """The tool-path with waypoints, normals and laying directions wp, nm, dr [M, 3]. When no candidate
        plans the whole tool-path against the other AIRs' present poses (they will have moved by the later
        waypoints), the one that plans the most waypoints from the first is taken: the steps then solve
        each later waypoint against the others' poses at its own step, and report it if it fails.
        `accept(x [M, 10]) -> bool`: a test a whole-tool-path plan must also pass to win (the module's
        docstring); None: every one passes."""
        self._accept, self._unaccepted = accept, None
        self._partial, self._partial_lead = None, 0
        self._from_previous = None  # the serial attempt from the previous base, once made: (path, tried)
        frames = self.problem.reach_targets(wp, nm, dr)  # the wrist arcs, for every candidate base
        if self.checker is not None:
            base_prev = np.asarray(base_prev, float)
            placement = self._batched(base_prev, q_prev, base_z, mobile, others, wp, nm, dr, frames)
            if placement is not None:
                return placement
        placement = self._place(base_prev, q_prev, base_z, mobile, others, wp, nm, dr, frames)
        if not placement.found and self._unaccepted is not None:
            return self._result(self._unaccepted, placement.x, placement.candidates_tried, "unaccepted")
        if not placement.found and self._partial is not None:
            tried = placement.candidates_tried
            if mobile:
                path, n = self._shifted(base_z, q_prev, others, wp, nm, dr, frames)
                tried += n
                if path is not None:
                    return self._result(path, path.x[0], tried)
            return self._result(self._partial, placement.x, tried)
        return placement

    def _batched(self, base_prev, q_prev, base_z, mobile: bool, others, wp, nm, dr, frames) -> Placement | None:
        """The batched checks a, b, c of the module's docstring; None when none lays the whole tool-path.
        `frames`: the tool-path's wrist arcs (`problem.reach_targets`)."""
        params = self.solver.params(wp[0], nm[0], dr[0], q_prev, base_prev, base_z, others)
        ws = self.problem.scene.workspace  # [2, 2]: x and y bounds of a base

        def inside(bases):
            return inside_workspace(bases, ws) if mobile else np.array(bases, np.float64)

        def check(bases, compactions=1):
            return self.checker(inside(bases), q_prev, wp, nm, dr, params, compactions)

        got = check(base_prev[None], compactions=3)
        if complete_chains(got)[0] and self._accepted(PathSolution(got.x[0], got.violation[0])):
            return self._checked(got, 0, 1, "previous")
        if not self.problem.arm.closed_form:
            # The numerical lanes sample the arm's branches where the closed form has them all: the serial
            # solver, continuous in the joints, from the previous base lays some tool-paths they miss. Taken
            # before any base moves when its joints change between waypoints no more than a checked chain's
            # may (`PathCheckConfig.max_step`), so that the plan is held to the built-in arm's rule.
            x_prev = np.concatenate([base_prev, q_prev, [1.0]])
            path, n = self._path_from(x_prev, base_prev, base_z, q_prev, others, wp, nm, dr, frames, True)
            self._from_previous = path, n  # the serial search's first attempt: `_place` does not repeat it
            if path is not None:
                q = np.asarray(path.x)[:, N_BASE : N_BASE + N_JOINTS]
                step = np.abs(np.diff(q, axis=0)).max(initial=0.0) / self.problem.limits.joint_cap
                if step <= self.checker.config.max_step:
                    return self._result(path, x_prev, 1 + n)
        if not mobile:
            return None
        point = wp.mean(axis=0)
        bases = np.array(
            local_bases(base_prev, wp[0], self.config)
            + [base_guess(self.center, point, self.config)]
            + ring_guesses(self.center, point, self.config)
        )
        got, checked = _nearest_first(check, inside(bases), base_prev, self.config.nearest_first)
        tried = 1 + checked
        best = self._least_motion(got, base_prev)
        if best is not None:
            move = got.x[best, 0, :N_BASE] - base_prev
            shorter = np.array([base_prev + f * move for f in self.config.shorter])
            near = check(shorter)
            tried += len(shorter)
            nearer = self._least_motion(near, base_prev)
            if nearer is not None:
                return self._checked(near, nearer, tried, "candidates")
            return self._checked(got, best, tried, "candidates")
        frames = self.problem.reach_targets(wp, nm, dr)
        if beyond_every_base(self.problem.arm, base_z, frames, np.radians(self.problem.limits.pitch_deg)):
            return None
        # The candidates that lay the most, moved away from and towards the first waypoint they fail (the arm
        # at its stretch or fold there, as `_shifted` below), in one call; then the ring farther out; then the
        # first candidates with the roller also pressed near either bound.
        leaders = np.argsort(-got.lead, kind="stable")[:2]
        shifted = []
        for i in leaders:
            b = got.x[i, 0, :N_BASE]  # as checked: inside the workspace
            away = b[:2] - wp[min(int(got.lead[i]), len(wp) - 1), :2]
            away = away / max(float(np.linalg.norm(away)), 1e-9)
            shifted += [np.array([*(b[:2] + f * away), b[2]]) for f in self.config.shifts]
        far = ring_guesses(self.center, point, self.config, self.config.far_scales, self.config.far_bearings_deg)
        for more, compactions in ((np.array(shifted), 1), (np.array(far), 1), (bases, 3)):
            near = check(more, compactions=compactions)
            tried += len(more)
            i = self._least_motion(near, base_prev)
            if i is not None:
                return self._checked(near, i, tried, "candidates")
        lower = jnp.asarray([ws[0, 0], ws[1, 0], base_prev[2] - np.pi])
        upper = jnp.asarray([ws[0, 1], ws[1, 1], base_prev[2] + np.pi])
        self.key, key = jax.random.split(self.key)
        args = self.checker.arguments(q_prev, wp, nm, dr, params)
        mean = jnp.asarray(got.x[leaders[0], 0, :N_BASE])
        population = np.asarray(self.search_bases(key, mean, jnp.asarray(base_prev), lower, upper, args))
        found = check(population)
        tried += len(population)
        i = self._least_motion(found, base_prev)
        return None if i is None else self._checked(found, i, tried, "search")

    def _least_motion(self, got: PathCheck, base_prev) -> int | None:
        """`_least_motion`'s order, the first candidate that passes the accept test (None: none does)."""
        for i in _by_least_motion(got, base_prev):
            if self._accepted(PathSolution(got.x[i], got.violation[i])):
                return int(i)
        return None

    def _checked(self, got: PathCheck, i: int, tried: int, how: str) -> Placement:
        path = PathSolution(got.x[i], got.violation[i])
        return Placement(np.asarray(got.x[i, 0]), path, True, tried, how)

    def _shifted(self, base_z, q_prev, others, wp, nm, dr, frames):
        """The base of the plan that lays the most waypoints, moved towards and away from the first waypoint
        it fails (`PlacementConfig.shifts`, in x y; yaw kept): a tool-path whose every candidate stops at one
        waypoint usually has the arm at its folded or stretched limit there (measured: the curved panel's L2-P07,
        every one of 144 candidates stopped at waypoint 7 with the elbow at its limit)."""
        x = np.asarray(self._partial.x[0])
        base, target = x[:N_BASE], wp[self._partial_lead]
        away = base[:2] - target[:2]
        away = away / max(float(np.linalg.norm(away)), 1e-9)
        tried = 0
        for shift in self.config.shifts:
            b = np.array([*(base[:2] + shift * away), base[2]])
            path, n = self._path_from(np.concatenate([b, x[N_BASE:]]), b, base_z, q_prev, others, wp, nm, dr, frames)
            tried += n
            if path is not None:
                return path, tried
        return None, tried

    def _place(self, base_prev, q_prev, base_z, mobile: bool, others, wp, nm, dr, frames) -> Placement:
        base_prev = np.asarray(base_prev, float)
        x_prev = np.concatenate([base_prev, q_prev, [1.0]])
        path, tried = self._from_previous or self._path_from(
            x_prev, base_prev, base_z, q_prev, others, wp, nm, dr, frames, not mobile
        )
        if path is not None or not mobile:
            return self._result(path, x_prev, tried)
        if beyond_every_base(self.problem.arm, base_z, frames, np.radians(self.problem.limits.pitch_deg)):
            return self._result(None, x_prev, tried)  # certain: no base pose reaches it, so no search
        s = self.solver
        lower, upper = self.problem.bounds(base_prev, base_free=True)
        params = s.params(
            wp[0], nm[0], dr[0], q_prev, base_prev, base_z, others, w_joint=0.0, w_base=1.0, reach=(wp, nm, dr)
        )
        guess = base_guess(self.center, wp.mean(axis=0), self.config)
        for mean_base in (base_prev, guess):
            self.key, key = jax.random.split(self.key)
            q_mean = arm_guesses(self.problem, mean_base, base_z, wp[0], nm[0], q_prev, self.config)[1]
            z, fit = self.search(key, jnp.asarray(np.concatenate([mean_base, q_mean])), lower, upper, params)
            z, fit = np.asarray(z), np.asarray(fit)
            for i in np.argsort(fit)[: self.config.candidates]:
                sol = s.solve_step(jnp.asarray(np.concatenate([z[i], [1.0]])), lower, upper, params)
                tried += 1
                if not feasible(sol):
                    continue
                x = np.asarray(sol.x)
                for cand in (x, self._recentred(x)):
                    path, n = self._path_from(cand, cand[:N_BASE], base_z, q_prev, others, wp, nm, dr, frames)
                    tried += n
                    if path is not None:
                        return self._result(path, cand, tried)
        # Last resort: a ring of bases around the tool-path, nearest to the previous base first; then the
        # ring again without the reach rows and the placing margins (they are heuristics, and can be wrong).
        ring = ring_guesses(self.center, wp.mean(axis=0), self.config)
        ring = sorted(ring, key=lambda b: np.linalg.norm(b[:2] - base_prev[:2]))
        loose_lower, loose_upper = self.problem.bounds(base_prev, base_free=True, placing=False)
        loose = params._replace(w_reach=jnp.asarray(0.0))
        for lo, hi, prm in ((lower, upper, params), (loose_lower, loose_upper, loose)):
            for b in ring:
                for q in arm_guesses(self.problem, b, base_z, wp[0], nm[0], q_prev, self.config)[1:2]:
                    sol = s.solve_step(jnp.asarray(np.concatenate([b, q, [1.0]])), lo, hi, prm)
                    tried += 1
                    if not feasible(sol):
                        continue
                    x = np.asarray(sol.x)
                    path, n = self._path_from(x, x[:N_BASE], base_z, q_prev, others, wp, nm, dr, frames)
                    tried += n
                    if path is not None:
                        return self._result(path, x, tried)
        return self._result(None, x_prev, tried)

    def _recentred(self, x):
        """The same roller pose with joint 1's turn moved into the base's yaw (joint 1 turns about the base's
        own vertical axis on arms like ours): joint 1 back at mid-range for the rest of the tool-path."""
        y = np.array(x)
        y[2], y[N_BASE] = y[2] + y[N_BASE], 0.0
        return y

    @staticmethod
    def _result(path, x, tried, how: str = "serial") -> Placement:
        if path is None:
            return Placement(np.asarray(x), None, False, tried)
        return Placement(np.asarray(path.x[0]), path, True, tried, how)


def inside_workspace(bases, workspace) -> np.ndarray:
    """[C, 3]: a copy of the bases [C, 3] with x and y clipped into `workspace` [2, 2] (the scene's x and y
    bounds), as the solver's box keeps a base."""
    bases = np.array(bases, np.float64).reshape(-1, N_BASE)
    bases[:, :2] = np.clip(bases[:, :2], workspace[:, 0], workspace[:, 1])
    return bases


def complete_chains(got: PathCheck) -> np.ndarray:
    """[C] bool: the candidate's chain lays every waypoint, each within the step problem's bounds."""
    return np.isfinite(got.cost) & (got.lead == got.x.shape[1]) & np.all(got.violation <= FEASIBLE, axis=1)


def nearest_groups(distance, first: int) -> list[np.ndarray]:
    """Candidates by ascending `distance` [C] in groups of indices (each ascending) of at most `first`
    candidates, the nearest first, ties kept together (a tie of more than `first` is one group). Checked
    group by group, first success wins, they try the candidates in the order one sorted list would, a few
    at a time."""
    order = np.argsort(distance, kind="stable")
    _, starts = np.unique(np.asarray(distance)[order], return_index=True)  # where each tie begins
    groups, current = [], []
    for begin, end in zip(starts, [*starts[1:], len(order)]):
        if current and len(current) + end - begin > first:
            groups.append(np.sort(current))
            current = []
        current += list(order[begin:end])
    return groups + ([np.sort(current)] if current else [])


def _nearest_first(check, bases, base_prev, first: int) -> tuple[PathCheck, int]:
    """`check(bases)` for candidates [C, 3] by `nearest_groups` of their base motion (Eq. 14 to 1 mm, as
    `_least_motion` ranks them), group by group until one lays the whole tool-path. Every later candidate
    moves the base farther, so the pick by `_least_motion` from the groups checked is the one all C would
    give. Returns the PathCheck of the candidates checked (all C when none lays it), in `bases`' order, and
    how many were checked."""
    groups = nearest_groups(np.round(base_motion(bases, base_prev), 3), first)
    checked, parts = [], []
    for group in groups:
        parts.append(check(bases[group]))
        checked.append(group)
        if complete_chains(parts[-1]).any():
            break
    order = np.argsort(np.concatenate(checked), kind="stable")
    return PathCheck(*(np.concatenate(a)[order] for a in zip(*parts))), len(order)


def _least_motion(got: PathCheck, base_prev) -> int | None:
    """Of the complete candidates, the one of least base motion (to 1 mm), then smallest joint change; None
    when none is complete."""
    order = _by_least_motion(got, base_prev)
    return int(order[0]) if len(order) else None


def _by_least_motion(got: PathCheck, base_prev) -> np.ndarray:
    """The complete candidates' indices by least base motion (to 1 mm), then smallest joint change."""
    done = complete_chains(got)
    motion = np.where(done, np.round(base_motion(got.x[:, 0, :N_BASE], base_prev), 3), np.inf)
    order = np.lexsort((np.where(done, got.cost, np.inf), motion))
    return order[done[order]]
