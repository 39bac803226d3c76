"""Running Stage 1: NSGA-II over the two-part chromosome for an Instance and its AIRs."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from fpjax.allocation import nsga2
from fpjax.allocation.bounds import makespan_lower_bound
from fpjax.allocation.chromosome import Chromosome, mutate, random_chromosome, sweep_chromosome, tcx
from fpjax.allocation.indicators import nondominated
from fpjax.allocation.objectives import SIGN, evaluate, objective_values, reach_violation
from fpjax.allocation.problem import AllocationProblem, build_problem
from fpjax.allocation.schedule import Schedule, schedule
from fpjax.allocation.select import choose
from fpjax.compile_timer import CompileTimer
from fpjax.config import OBJECTIVES, AIRSpec, Stage1Config
from fpjax.instance import Instance
from fpjax.progress import Progress


def _operators(problem: AllocationProblem, config: Stage1Config) -> nsga2.Operators:
    sizes, n = problem.layer_sizes, problem.n_airs

    def init(key, i):
        # A quarter each: random with balanced counts, random counts, swept strips, swept sectors.
        rand = random_chromosome(key, sizes, n, i % 4 == 0)
        swept = sweep_chromosome(key, problem.centroids, sizes, n, i % 4 == 3, problem.reachable)
        return jax.tree.map(lambda a, b: jnp.where(i % 4 >= 2, b, a), rand, swept)

    return nsga2.Operators(
        init=init,
        evaluate=lambda c: evaluate(problem, c, config.objectives),
        crossover=lambda key, a, b: tcx(key, a, b, sizes),
        mutate=lambda key, c: mutate(key, c, sizes, config.swap_rate, config.count_rate),
        violation=lambda c: reach_violation(problem, c),
    )


@partial(jax.jit, static_argnames=("config",))
def _init(problem: AllocationProblem, keys: jax.Array, config: Stage1Config) -> nsga2.NSGA2State:
    ops = _operators(problem, config)
    return jax.vmap(lambda k: nsga2.init_state(k, ops, config.population))(keys)


@partial(jax.jit, static_argnames=("config",))
def _chunk(state: nsga2.NSGA2State, problem: AllocationProblem, total: jax.Array, config: Stage1Config):
    # Every generation's whole population is recorded, ordered as `front_record` orders it; the host keeps
    # the first record_capacity rows (the same rows), so the capacity is not compiled in.
    ops = _operators(problem, config)
    run = lambda s: nsga2.run_chunk(s, ops, config.crossover_rate, config.chunk, total, config.population)  # noqa: E731
    return jax.vmap(run)(state)


def runs_sequential(n_runs: int, sharding) -> bool:
    """Whether `run_nsga2` runs its runs one after another, each with the one-run program, rather than
    vmapped: on a CPU (one device, no sharding), where vmapping several runs was slower than running them
    in turn (the population's evaluation already fills the vector units; benchmarks/stage1_runs.py), and
    never on an accelerator. The one-run program is the one `allocate` compiles: several seeds share it."""
    return n_runs > 1 and sharding is None and jax.default_backend() == "cpu"


@jax.jit
def _exact(problem: AllocationProblem, chrom: Chromosome) -> tuple[dict[str, jax.Array], Schedule, jax.Array]:
    """A population (chrom: leading axis [P]) in the problem's dtype: every objective the problem has
    ({name: [P]} in its own sense, `OBJECTIVES`, reachability with fixed bases only), the Schedule ([P, N]
    fields) and the reach violation [P] int32. One compiled program per problem shape, whichever
    objectives the search used (the ablations search one problem for several sets)."""
    names = OBJECTIVES if problem.fixed_bases else OBJECTIVES[:3]
    return jax.vmap(lambda c: (objective_values(problem, c, names), schedule(problem, c), reach_violation(problem, c)))(
        chrom
    )


@dataclass
class Solution:
    """One solution of the final front, every number re-evaluated in float64."""

    perm: np.ndarray  # [N] part 1
    counts: np.ndarray  # [n, Z] part 2
    objectives: dict[str, float]
    sequences: list[list[str]]  # per AIR, tool-path ids in execution order
    schedule: list[dict]  # one row per tool-path: toolpath, air, start, finish, idle
    out_of_reach: int = 0  # tool-paths given to an AIR that may not lay them (`reachable`)


@dataclass
class AllocationResult:
    instance: Instance
    airs: tuple[AIRSpec, ...]
    config: Stage1Config
    solutions: list[Solution]  # the final non-dominated set, by makespan
    chosen: int
    lower_bound: dict[str, float]
    compile_seconds: float  # tracing and compiling (0 when the compiled functions were cached)
    run_seconds: float  # the search itself, compilation excluded
    evaluations: int
    history: np.ndarray | None = None  # [G, min(P, capacity), m] front objectives per generation (minimised)
    history_mask: np.ndarray | None = None  # [G, min(P, capacity)] bool
    extra: dict = field(default_factory=dict)

    @property
    def best(self) -> dict[str, float]:
        """The best value of each objective on the front (its own sense)."""
        return {
            name: (max if name == "min_distance" else min)(s.objectives[name] for s in self.solutions)
            for name in self.config.objectives
        }


def runs_sharding(n_runs: int, devices=None) -> jax.sharding.NamedSharding | None:
    """How independent runs spread over several accelerators: their leading axis split evenly over the
    most devices that divide the number of runs (None when that is one device)."""
    devices = jax.devices() if devices is None else devices
    k = max(d for d in range(1, len(devices) + 1) if n_runs % d == 0)
    if k == 1:
        return None
    mesh = jax.sharding.Mesh(np.array(devices[:k]), ("runs",))
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec("runs"))


def run_nsga2(
    problem: AllocationProblem, config: Stage1Config, seeds: tuple[int, ...], progress: bool = False, spread=True
):
    """Independent runs, one per seed: vmapped in one jitted call per chunk, or on a CPU one after another
    with the one-run program (`runs_sequential`); with several accelerators (and `spread`), the runs are
    split over them (`runs_sharding`: jax places the vmapped axis, the problem is copied to each). Returns
    the final states (leading axis: runs), the recorded fronts ([runs, G, min(P, capacity), m] and mask,
    or None), and timings."""
    keys = jnp.stack([jax.random.key(s) for s in seeds])
    sharding = runs_sharding(len(seeds)) if spread else None
    if sharding is not None:
        keys = jax.device_put(keys, sharding)
    # Each group of runs is one vmapped call per chunk: all runs together, or (sequential) one each.
    groups = [keys[i : i + 1] for i in range(len(seeds))] if runs_sequential(len(seeds), sharding) else [keys]
    total = jnp.int32(config.generations)
    records, masks = [], []
    bar = Progress(config.generations, progress)
    done = 0
    t0 = time.perf_counter()
    static = config.compiled()
    with CompileTimer() as compiling:
        states = [_init(problem, k, static) for k in groups]
        if sharding is not None:
            # _init's generation counter comes out replicated, _chunk's split over the runs: one layout
            # for both, so that the second chunk reuses the first one's compiled program.
            states = [jax.device_put(states[0], sharding)]
        while done < config.generations:
            states, fronts = zip(*(_chunk(s, problem, total, static) for s in states))
            n_new = min(config.chunk, config.generations - done)
            if config.record_fronts:
                rows = config.record_capacity
                records.append(np.concatenate([np.asarray(front)[:, :n_new, :rows] for front, _ in fronts]))
                masks.append(np.concatenate([np.asarray(mask)[:, :n_new, :rows] for _, mask in fronts]))
            done += n_new
            if progress:
                jax.block_until_ready(states)
            bar.show(done)
        state = states[0] if len(states) == 1 else jax.tree.map(lambda *xs: jnp.concatenate(xs), *states)
        state = jax.block_until_ready(state)
    wall = time.perf_counter() - t0
    history = (np.concatenate(records, axis=1), np.concatenate(masks, axis=1)) if records else (None, None)
    timing = {
        "compile_seconds": compiling.seconds,
        "compiles": compiling.compiles,
        "run_seconds": wall - compiling.seconds,
    }
    return state, history, timing


def _unique_rows(perm: np.ndarray, counts: np.ndarray) -> np.ndarray:
    flat = np.concatenate([perm.reshape(len(perm), -1), counts.reshape(len(counts), -1)], axis=1)
    _, idx = np.unique(flat, axis=0, return_index=True)
    return np.sort(idx)


def final_front(
    instance: Instance,
    airs: tuple[AIRSpec, ...],
    config: Stage1Config,
    population: Chromosome,
    reachable: np.ndarray | None = None,
) -> list[Solution]:
    """The distinct non-dominated chromosomes of a final population, every number in float64; with
    `reachable`, only those that violate it least (none, once the search found a feasible one)."""
    problem64 = build_problem(instance, airs, dtype=jnp.float64, reachable=reachable)
    # The whole population (a fixed shape: compiled once), then its distinct chromosomes.
    values, sched, violation = jax.device_get(_exact(problem64, population))
    perm, counts = np.asarray(population.perm), np.asarray(population.counts)
    keep = _unique_rows(perm, counts)
    violation = np.asarray(violation)
    keep = keep[violation[keep] == violation[keep].min()]
    perm, counts, out_of_reach = perm[keep], counts[keep], int(violation[keep].min())
    values = {k: np.asarray(v)[keep] for k, v in values.items()}
    sched = jax.tree.map(lambda x: np.asarray(x)[keep], sched)
    minimised = np.stack([SIGN[k] * values[k] for k in config.objectives], axis=1)
    on_front = np.flatnonzero(nondominated(minimised))
    order = on_front[np.lexsort(minimised[on_front].T[::-1])]  # by the first objective, then the next
    solutions = []
    for p in order:
        air = np.asarray(sched.air[p])
        ids = [instance.ids[k] for k in perm[p]]
        seqs = [[ids[q] for q in range(len(ids)) if air[q] == i] for i in range(len(airs))]
        rows = [
            {
                "toolpath": ids[q],
                "air": int(air[q]),
                "start": float(sched.start[p][q]),
                "finish": float(sched.finish[p][q]),
                "idle": float(sched.idle[p][q]),
            }
            for q in range(len(ids))
        ]
        objectives = {k: float(values[k][p]) for k in config.objectives}
        solutions.append(Solution(perm[p], counts[p], objectives, seqs, rows, out_of_reach))
    return solutions


def allocate(
    instance: Instance,
    airs: tuple[AIRSpec, ...],
    config: Stage1Config | None = None,
    progress: bool = False,
    reachable: np.ndarray | None = None,
) -> AllocationResult:
    """Stage 1: the Pareto front of allocations of `instance` to `airs`, and the chosen solution.
    `reachable` [n, N] bool: which AIR may lay which tool-path (a constraint; see `fixed_base_reach`)."""
    config = config or Stage1Config()
    if "reachability" in config.objectives and any(a.mobile for a in airs):
        raise ValueError("the objective reachability needs fixed bases for every AIR")
    dtype = jnp.float32 if config.precision == "float32" else jnp.float64
    problem = build_problem(instance, airs, dtype=dtype, reachable=reachable)
    state, (history, history_mask), timing = run_nsga2(problem, config, (config.seed,), progress=progress)
    population = jax.tree.map(lambda x: x[0], state.population)
    solutions = final_front(instance, airs, config, population, reachable)
    values = {k: np.array([s.objectives[k] for s in solutions]) for k in config.objectives}
    minimised = np.stack([SIGN[k] * values[k] for k in config.objectives], axis=1)
    return AllocationResult(
        instance=instance,
        airs=airs,
        config=config,
        solutions=solutions,
        chosen=choose(config.choose, config.objectives, values, minimised),
        lower_bound=makespan_lower_bound(instance, airs),
        compile_seconds=timing["compile_seconds"],
        run_seconds=timing["run_seconds"],
        evaluations=config.population * (config.generations + 1),
        history=None if history is None else history[0],
        history_mask=None if history_mask is None else history_mask[0],
        extra={"compiles": timing["compiles"]},
    )
