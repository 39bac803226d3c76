"""Stage 2 on a built-in part (the dome by default) with 2 mobile AIRs: the whole plan's wall time and
compile time, the plan's quality (base moves, the largest joint change between consecutive waypoints of a
tool-path), how its bases were placed; whole-tool-path checks of candidate bases per second, the batched
check (planning/candidates.py) at batch sizes 1 to 256 against the same check one candidate at a time and
against the serial solver's check (a first-waypoint solve and `solve_path`), with the waypoints each solves
per second; and the per-step solve time of our jitted augmented-Lagrangian solver against scipy's SLSQP
(the fmincon analogue) on the same per-step problems, same starts, same jitted functions and Jacobians;
the transitions between tool-paths (seconds each, the whole plan with and without them) and the check of
the motion.

    python benchmarks/stage2.py [--part dome|curved] [--robot URDF] [--allocation ALLOC.json] [--steps 100]
                                [--batches 1,8,64,128,256] [--numerical-check]

--numerical-check: an arm without the closed form checked in batch too (PathCheckConfig(numerical=True));
without it such an arm is placed by the serial search alone. Run both to compare them.

Without --allocation, Stage 1 runs first (population 200, 500 generations, seed 0: what `fpjax allocate
PART --airs 2` does) and its chosen solution is planned.
"""

from __future__ import annotations

import argparse
import copy
import time

import jax
import jax.numpy as jnp
import numpy as np
from scipy.optimize import minimize

import fpjax.kinematics  # noqa: F401  (float64)
from fpjax.kinematics.robots import load_robot
from fpjax.parts import open_part
from fpjax.planning.candidates import PathCheckConfig
from fpjax.planning.config import PlannerConfig
from fpjax.planning.planner import Planner, plan_data
from fpjax.planning.problem import N_BASE, N_JOINTS
from fpjax.planning.steps import FEASIBLE
from fpjax.planning.validate import validate_plan


def chosen_sequences(part, allocation: str | None):
    if allocation:
        from fpjax.allocation_file import load_allocation

        alloc = load_allocation(allocation, part.instance)
        return alloc["airs"], alloc["solutions"][alloc["chosen"]]["sequences"]
    from fpjax.allocation.run import allocate
    from fpjax.config import identical_airs

    airs = identical_airs(2, transition_time=part.default_transition_time)
    result = allocate(part.instance, airs)
    return airs, result.solutions[result.chosen].sequences


def step_problems(planner: Planner, result, count: int):
    """(x0, lower, upper, params) of `count` later-waypoint steps of the plan, started from the previous pose."""
    s, inst = planner.solver, planner.instance
    out = []
    for t in range(1, len(result.waypoint_of)):
        for i, v in enumerate(result.waypoint_of[t]):
            if v is None or v[1] == 0:
                continue
            k, m = v
            w, n, d = planner.path_arrays(k)
            x_prev = np.concatenate([result.bases[t - 1, i], result.joints[t - 1, i], [1.0]])
            others = [
                np.asarray(
                    s.centers(
                        jnp.asarray(np.concatenate([result.bases[t, j], result.joints[t, j], [0.0]])), result.base_z[j]
                    )
                )
                for j in range(len(result.base_z))
                if j != i
            ]
            params = s.params(
                w[m],
                n[m],
                d[m],
                x_prev[N_BASE : N_BASE + N_JOINTS],
                x_prev[:N_BASE],
                result.base_z[i],
                np.concatenate(others),
            )
            lower, upper = planner.problem.bounds(x_prev[:N_BASE], base_free=False)
            out.append((x_prev, lower, upper, params))
    rng = np.random.default_rng(0)
    pick = np.sort(rng.choice(len(out), size=min(count, len(out)), replace=False))
    del inst
    return [out[p] for p in pick]


def plan_quality(result) -> dict:
    """What a plan costs the cell: `base_moves` (steps at which some base pose changed), `base_travel` (m, the
    bases' summed planar travel), `joint_step` (rad, the largest change of any joint between an AIR's
    consecutive waypoints of one tool-path: Eq. 13's quantity) and `joint_step_p95` (its 95th percentile)."""
    steps = []
    for i in range(result.bases.shape[1]):
        last = None  # (tool-path, waypoint, joints) of the AIR's previous waypoint
        for t, row in enumerate(result.waypoint_of):
            if row[i] is None:
                continue
            k, m = row[i]
            if last is not None and last[0] == k and last[1] == m - 1:
                d = result.joints[t, i] - last[2]
                steps.append(float(np.max(np.abs(np.arctan2(np.sin(d), np.cos(d))))))
            last = (k, m, result.joints[t, i])
    travel = float(np.sum(np.linalg.norm(np.diff(result.bases[:, :, :2], axis=0), axis=-1)))
    return {
        "base_moves": result.base_moves,
        "base_travel": travel,
        "joint_step": max(steps, default=0.0),
        "joint_step_p95": float(np.percentile(steps, 95)) if steps else 0.0,
    }


def candidate_rates(planner: Planner, result, sizes) -> None:
    """Print whole-tool-path candidate checks per second on the plan's first placed tool-path: the ring of
    bases around it, jittered (seed 0) to each batch size."""
    from fpjax.planning.base import arm_guesses, base_guess, ring_guesses

    s, p = planner.solver, planner.problem
    t0, i = next((t, i) for t, row in enumerate(result.waypoint_of) for i, v in enumerate(row) if v and v[1] == 0)
    k = result.waypoint_of[t0][i][0]
    w, nm, d = planner.path_arrays(k)
    base_z = result.base_z[i]
    center = p.scene.part_points[:, :2].mean(axis=0)
    ring = np.array([base_guess(center, w.mean(axis=0)), *ring_guesses(center, w.mean(axis=0))])
    rng = np.random.default_rng(0)
    q_prev = result.joints[max(t0 - 1, 0), i]
    params = s.params(w[0], nm[0], d[0], q_prev, ring[0], base_z, None)
    print(f"whole-tool-path candidate checks, {planner.instance.ids[k]} ({len(w)} waypoints):")
    if planner.checker is None:
        print("  (no batched check: the arm has no closed form; --numerical-check checks it numerically)")
        return

    def bases(n):
        return ring[np.arange(n) % len(ring)] + rng.normal(0.0, 0.05, (n, 3)) * (np.arange(n) >= len(ring))[:, None]

    def timed(fn, repeat=3):
        fn()  # compiled (and warm) first
        best = np.inf
        for _ in range(repeat):
            t = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t)
        return best

    one = bases(8)
    t_one = timed(lambda: [planner.checker(b[None], q_prev, w, nm, d, params) for b in one]) / len(one)

    def serial(b):
        x0 = np.concatenate([b, arm_guesses(p, b, base_z, w[0], nm[0], q_prev)[1], [1.0]])
        lo, hi = p.bounds(b, base_free=False, placing=True)
        sol = s.solve_step(jnp.asarray(x0), lo, hi, params._replace(base_prev=jnp.asarray(b)))
        full_lo, full_hi = p.bounds(b, base_free=False)
        return s.solve_path(sol.x, full_lo, full_hi, params, w, nm, d)

    t_serial = timed(lambda: [jax.block_until_ready(serial(b)) for b in one], repeat=1) / len(one)
    print(
        f"  one at a time: batched kernel at batch 1 {1 / t_one:8.1f} /s; serial solver (first waypoint, solve_path) "
        f"{1 / t_serial:6.1f} /s ({len(w) / t_serial:7.1f} waypoints/s)"
    )
    default = planner.checker.chunk
    for n in sizes:
        b = bases(n)
        for chunk in sorted({n, min(n, default)}, reverse=True):  # one call of n; the planner's calls of `chunk`
            checker = copy.copy(planner.checker)
            checker.chunk = chunk
            t = timed(lambda b=b, checker=checker: checker(b, q_prev, w, nm, d, params))
            how = "one call" if chunk == n else f"calls of {chunk} (the planner's)"
            print(
                f"  batch {n:5d} in {how}: {n / t:9.1f} checks/s, {n * len(w) / t:10.1f} waypoints/s; "
                f"x{(n / t) * t_one:6.1f} one at a time, x{(n / t) * t_serial:7.1f} the serial solver"
            )


def slsqp_solver(planner: Planner):
    p = planner.problem
    g, h = jax.jit(p.inequality), jax.jit(p.equality)
    jg, jh = jax.jit(jax.jacfwd(p.inequality)), jax.jit(jax.jacfwd(p.equality))

    def run(x0, lower, upper, params):
        cons = [
            {"type": "ineq", "fun": lambda x: -np.asarray(g(x, params)), "jac": lambda x: -np.asarray(jg(x, params))},
            {"type": "eq", "fun": lambda x: np.asarray(h(x, params)), "jac": lambda x: np.asarray(jh(x, params))},
        ]
        grad = np.zeros(len(x0))
        grad[-1] = 1.0
        res = minimize(
            lambda x: x[-1],
            np.clip(x0, lower, upper),
            jac=lambda x: grad,
            method="SLSQP",
            bounds=list(zip(lower, upper)),
            constraints=cons,
            options={"maxiter": 200, "ftol": 1e-12},
        )
        viol = max(float(np.max(g(res.x, params), initial=0.0)), float(np.max(np.abs(h(res.x, params)))))
        return res.x, viol

    return run


def transitions_and_motion(plan, part, steps_seconds: float) -> None:
    """The motion's cost (planned twice: the first compiles the inverse kinematics): the layings' knots
    alone, then with the transitions, and the motion check's, against the steps' (compiled)."""
    from fpjax.planning.laying import LayingPlanner
    from fpjax.planning.motion import air_visits
    from fpjax.planning.motion_check import validate_all
    from fpjax.planning.transitions import plan_motion
    from fpjax.planning.validate import PartModel, resolve

    model = PartModel.of(part)
    inst = part.instance
    t0 = time.perf_counter()
    plan.motion = plan_motion(plan, part, model=model)
    t1 = time.perf_counter()
    plan.motion = plan_motion(plan, part, model=model)
    t2 = time.perf_counter()
    waypoints, normals = inst.path_waypoints, inst.path_normals
    visits = air_visits(plan.times, plan.bases, plan.joints, resolve(plan, part)[0], len(plan.airs))
    follower = LayingPlanner(plan.robot, plan.motion.limits)
    follower.knots(visits[0], float(plan.base_z[0]), waypoints, normals)  # compiles
    t3 = time.perf_counter()
    dense = [follower.knots(v, float(plan.base_z[i]), waypoints, normals)[0] for i, v in enumerate(visits)]
    t4 = time.perf_counter()
    rep = validate_all(plan, part, "plan", model)["motion"]
    t5 = time.perf_counter()
    knots = sum(len(t) - 1 for air in dense for _, t, _ in air)
    count = sum(len(air) for air in visits)
    print(
        f"motion: {t2 - t1:.2f} s for {count} tool-paths and their transitions ({(t2 - t1) / max(count, 1) * 1e3:.0f}"
        f" ms each; first run {t1 - t0:.2f} s), of which the layings' {knots} knots {t4 - t3:.2f} s; the whole plan"
        f" {steps_seconds:.1f} s without the motion, {steps_seconds + t2 - t1:.1f} s with"
    )
    w = rep["worst"]
    print(
        f"motion check: {rep['checked']['samples']} samples in {t5 - t4:.1f} s, feasible {rep['feasible']} "
        f"({len(rep['violations'])} violations); worst part clearance {w['part_clearance']:.4f} m, AIRs "
        f"{w.get('air_clearance', float('inf')):.3f} m, joint velocity {w['joint_velocity']:.3f} and acceleration "
        f"{w['joint_acceleration']:.3f} of their limits; the roller {w['roller_lateral'] * 1e3:.3f} mm across its "
        f"tool-paths at most, D {w['roller_deformation_min'] * 1e3:.2f} to {w['roller_deformation_max'] * 1e3:.2f} mm"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", default="dome", choices=["dome", "curved"])
    ap.add_argument("--allocation")
    ap.add_argument("--robot", default="fpjax-6dof", help="built-in robot or URDF file (its spheres beside it)")
    ap.add_argument("--steps", type=int, default=100, help="per-step problems compared with SLSQP (100)")
    ap.add_argument("--batches", default="1,8,64,128,256", help="candidate batch sizes (1,8,64,128,256)")
    ap.add_argument("--numerical-check", action="store_true", help="batched check of an arm without the closed form")
    args = ap.parse_args(argv)
    part = open_part(args.part)
    airs, sequences = chosen_sequences(part, args.allocation)
    robot = load_robot(args.robot)
    t0 = time.perf_counter()
    config = PlannerConfig(check=PathCheckConfig(numerical=True)) if args.numerical_check else PlannerConfig()
    planner = Planner(part.instance, part.mesh, robot, config)
    t_scene = time.perf_counter() - t0
    first = planner.plan(airs, sequences)
    second = planner.plan(airs, sequences)  # the same plan again: compiled
    plan = plan_data(second, planner, airs, args.part, None, "benchmark")
    report = validate_plan(plan, part)
    n_steps = len(second.waypoint_of)
    print(
        f"{args.part}, {len(airs)} AIRs of {robot.name}: {n_steps} steps, {second.placements} base placements, "
        f"{len(second.failures)} unreached waypoints"
    )
    print(f"scene (sampled part, distance field): {t_scene:.1f} s")
    print(
        f"whole plan, first run: {first.seconds['total']:.1f} s; compiled: {second.seconds['total']:.1f} s "
        f"(so about {first.seconds['total'] - second.seconds['total']:.1f} s of compiling)"
    )
    print(
        f"validator: feasible {report['feasible']}, worst position error {report['worst']['position_error']:.2e} m, "
        f"closest AIRs {report['worst']['air_clearance']:.3f} m"
    )

    q = plan_quality(second)
    print(
        f"plan: {q['base_moves']} base moves, bases' travel {q['base_travel']:.2f} m, largest joint change between "
        f"consecutive waypoints {q['joint_step']:.4f} rad (95th percentile {q['joint_step_p95']:.4f})"
    )

    print("bases placed by: " + ", ".join(f"{how} {n}" for how, n in sorted(second.placed_by.items())))
    transitions_and_motion(plan, part, second.seconds["total"])
    candidate_rates(planner, second, [int(v) for v in args.batches.split(",")])

    problems = step_problems(planner, second, args.steps)
    ours, theirs = [], []
    ok_ours = ok_theirs = 0
    objective_gap = []
    run_slsqp = slsqp_solver(planner)
    x, lo, hi, prm = problems[0]
    planner.solver.solve_step(jnp.asarray(x), lo, hi, prm)  # compiled already; warm the dispatch
    run_slsqp(x, lo, hi, prm)
    for x0, lower, upper, params in problems:
        t = time.perf_counter()
        sol = planner.solver.solve_step(jnp.asarray(x0), lower, upper, params)
        jax.block_until_ready(sol)
        ours.append(time.perf_counter() - t)
        t = time.perf_counter()
        xs, viol = run_slsqp(x0, lower, upper, params)
        theirs.append(time.perf_counter() - t)
        a_ok, b_ok = float(sol.violation) <= FEASIBLE, viol <= FEASIBLE
        ok_ours += a_ok
        ok_theirs += b_ok
        if a_ok and b_ok:
            objective_gap.append(float(sol.x[-1]) - float(xs[-1]))
    ours, theirs = np.array(ours), np.array(theirs)
    print(f"per-step solve, {len(problems)} later-waypoint steps from the previous pose:")
    print(
        f"  fpjax (jitted AL + L-BFGS):   median {1e3 * np.median(ours):7.2f} ms, mean {1e3 * ours.mean():7.2f} ms, feasible {ok_ours}/{len(problems)}"
    )
    print(
        f"  scipy SLSQP (jax Jacobians): median {1e3 * np.median(theirs):7.2f} ms, mean {1e3 * theirs.mean():7.2f} ms, feasible {ok_theirs}/{len(problems)}"
    )
    print(
        f"  ratio (SLSQP / fpjax): median {np.median(theirs) / np.median(ours):.1f}x, mean {theirs.mean() / ours.mean():.1f}x"
    )
    if objective_gap:
        gap = np.array(objective_gap)
        print(
            f"  objective (Eq. 13) fpjax - SLSQP where both feasible: median {np.median(gap):.2e}, max {gap.max():.2e} rad"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
