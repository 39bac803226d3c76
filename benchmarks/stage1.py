"""Stage 1 benchmark: fpjax's jitted NSGA-II against pymoo's NSGA-II on numpy, in the same run.

    python benchmarks/stage1.py                      # the dome, 2 AIRs, 3 objectives, 200 x 500
    python benchmarks/stage1.py --generations 100    # shorter
    python benchmarks/stage1.py --seeds 3            # fronts compared over three seeds a side

Prints evaluations per second of both evaluations (and their ratio), the wall time of the whole fpjax
run with its compile time apart, pymoo's wall time on the same budget, and both fronts' normalised
hypervolume on common bounds. Needs the `bench` extra (pymoo).
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import fpjax.allocation  # noqa: E402, F401
from benchmarks.numpy_stage1 import NumpyStage1  # noqa: E402
from fpjax.allocation.indicators import nondominated, normalised_hypervolume  # noqa: E402
from fpjax.allocation.objectives import evaluate  # noqa: E402
from fpjax.allocation.problem import build_problem  # noqa: E402
from fpjax.allocation.run import _operators, allocate  # noqa: E402
from fpjax.config import Stage1Config, identical_airs  # noqa: E402
from fpjax.surfaces import PAPER_PARTS  # noqa: E402

NAMES = ("makespan", "min_distance", "consecutive_distance")


BLOCK_SECONDS = 0.5  # each side's timed block runs at least this long


def timed_rate(fn, population: int, seconds: float = BLOCK_SECONDS) -> float:
    """Evaluations per second of `fn` (one population a call), called back to back for `seconds`."""
    calls, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds or calls == 0:
        fn()
        calls += 1
    return population * calls / elapsed


def block_rates(ours, theirs, population: int, rounds: int) -> dict[str, float]:
    """Evaluations per second of both, timed in alternating blocks (this machine's speed drifts by tens
    of percent over a minute): the median and the best block of each, and the median of the blocks'
    ratios. Each block starts with an untimed call and runs BLOCK_SECONDS: a search calls back to back,
    so neither side is timed cold (measured: the first ten calls of ours after numpy's run 30-40 %
    slower than the next hundred, and blocks of ten calls, 40 ms, swung from 37,000 to 70,000 a second)."""
    ours(), theirs()  # compile and warm up
    r_ours, r_theirs = [], []
    for _ in range(rounds):
        for fn, rates in ((ours, r_ours), (theirs, r_theirs)):
            fn()
            rates.append(timed_rate(fn, population))
    r_ours, r_theirs = np.array(r_ours), np.array(r_theirs)
    return {
        "ours": float(np.median(r_ours)),
        "theirs": float(np.median(r_theirs)),
        "ours_best": float(r_ours.max()),
        "theirs_best": float(r_theirs.max()),
        "ratio": float(np.median(r_ours / r_theirs)),
    }


# --- pymoo's side: the same encoding and operators, in numpy -----------------------------------------


def tcx_numpy(rng, g1, c1, g2):
    """TCX on one layer, as fpjax.allocation.chromosome._tcx_layer, in numpy."""
    size, n = len(g1), len(c1)
    ends = np.cumsum(c1)
    starts = ends - c1
    u, v = rng.integers(0, c1 + 1), rng.integers(0, c1 + 1)
    seg_start, seg_len = starts + np.minimum(u, v), np.abs(u - v)
    kept = np.zeros(size, bool)
    for k in range(n):
        kept[seg_start[k] : seg_start[k] + seg_len[k]] = True
    order2 = {gene: r for r, gene in enumerate(g2)}
    rest = sorted((g for g, keep in zip(g1, kept) if not keep), key=order2.__getitem__)
    cuts = np.sort(rng.integers(0, len(rest) + 1, size=n - 1))
    bounds = np.concatenate([[0], cuts, [len(rest)]])
    genes, counts = [], []
    for k in range(n):
        block = rest[bounds[k] : bounds[k + 1]]
        genes += list(g1[seg_start[k] : seg_start[k] + seg_len[k]]) + block
        counts.append(seg_len[k] + len(block))
    return np.array(genes), np.array(counts)


def make_pymoo_problem(npv, layer_sizes, n_airs, seed, initial_population):
    from pymoo.core.crossover import Crossover
    from pymoo.core.mutation import Mutation
    from pymoo.core.problem import Problem
    from pymoo.core.sampling import Sampling

    n_paths = sum(layer_sizes)
    offsets = np.concatenate([[0], np.cumsum(layer_sizes)[:-1]])
    rng = np.random.default_rng(seed)

    def split(x):
        return x[:n_paths].astype(int), x[n_paths:].astype(int).reshape(n_airs, len(layer_sizes))

    def join(perm, counts):
        return np.concatenate([perm, counts.ravel()])

    class AllocationProblem(Problem):
        def __init__(self):
            super().__init__(n_var=n_paths + n_airs * len(layer_sizes), n_obj=3, xl=0, xu=n_paths, vtype=int)

        def _evaluate(self, x, out, *args, **kwargs):
            x = x.astype(int)
            out["F"] = npv.evaluate(x[:, :n_paths], x[:, n_paths:].reshape(len(x), n_airs, len(layer_sizes)))

    class Seeds(Sampling):
        """fpjax's own initial population (random and swept seeds), so both start alike."""

        def _do(self, problem, n_samples, **kwargs):
            pop = initial_population(seed, n_samples)
            return np.concatenate([np.asarray(pop.perm), np.asarray(pop.counts).reshape(n_samples, -1)], axis=1)

    class TCX(Crossover):
        def __init__(self):
            super().__init__(2, 2, prob=0.9)

        def _do(self, problem, x, **kwargs):
            _, n_matings, _ = x.shape
            out = np.empty_like(x)
            for m in range(n_matings):
                (p1, c1), (p2, c2) = split(x[0, m]), split(x[1, m])
                for child, (a, ca, b) in enumerate(((p1, c1, p2), (p2, c2, p1))):
                    perm, counts = a.copy(), ca.copy()
                    for z, (o, s) in enumerate(zip(offsets, layer_sizes)):
                        perm[o : o + s], counts[:, z] = tcx_numpy(rng, a[o : o + s], ca[:, z], b[o : o + s])
                    out[child, m] = join(perm, counts)
            return out

    class SwapAndMove(Mutation):
        def _do(self, problem, x, **kwargs):
            x = x.copy()
            for row in x:
                perm, counts = split(row)
                if rng.random() < 0.5:  # swap two genes of one layer
                    p = rng.integers(n_paths)
                    z = np.searchsorted(offsets, p, side="right") - 1
                    q = offsets[z] + rng.integers(layer_sizes[z])
                    perm[p], perm[q] = perm[q], perm[p]
                if rng.random() < 0.5 and n_airs > 1:  # move one count between two AIRs of a layer
                    z = rng.integers(len(layer_sizes))
                    givers = np.flatnonzero(counts[:, z] > 0)
                    giver = rng.choice(givers)
                    taker = (giver + rng.integers(1, n_airs)) % n_airs
                    counts[giver, z] -= 1
                    counts[taker, z] += 1
                row[:] = join(perm, counts)
            return x

    return AllocationProblem(), Seeds(), TCX(), SwapAndMove()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", default="dome", choices=sorted(PAPER_PARTS))
    parser.add_argument("--airs", type=int, default=2)
    parser.add_argument("--population", type=int, default=200)
    parser.add_argument("--generations", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--seeds", type=int, default=1, help="runs per side for the hypervolume comparison (1)")
    parser.add_argument("--repeats", type=int, default=8, help="timed blocks per side for the evaluation rates (8)")
    args = parser.parse_args()

    paper = PAPER_PARTS[args.part]
    instance, _ = paper.build()
    airs = identical_airs(args.airs, transition_time=paper.transition_time)
    print(
        f"{args.part}, {args.airs} AIRs, objectives {', '.join(NAMES)}; population {args.population}, {args.generations} generations"
    )
    print(f"jax {jax.__version__} on {jax.devices()[0].platform}, {os.cpu_count()} CPUs")

    # 1. Evaluations per second, on the same initial population (fpjax's: random and swept seeds).
    problem = build_problem(instance, airs)
    config = Stage1Config(population=args.population, generations=args.generations, seed=args.seed)

    def initial(seed, size):
        ops = _operators(problem, dataclasses.replace(config, population=size))
        keys = jax.random.split(jax.random.split(jax.random.key(seed))[0], size)
        return jax.vmap(ops.init)(keys, jnp.arange(size))

    pop = initial(args.seed, args.population)
    ours = jax.jit(jax.vmap(lambda c: evaluate(problem, c, NAMES)))
    npv = NumpyStage1(instance, airs)
    perm, counts = np.asarray(pop.perm), np.asarray(pop.counts)
    diff = np.abs(np.asarray(ours(pop), dtype=np.float64) - npv.evaluate(perm, counts)).max()
    rates = block_rates(
        lambda: jax.block_until_ready(ours(pop)), lambda: npv.evaluate(perm, counts), args.population, args.repeats
    )
    print(
        f"evaluation, fpjax (jit, float32):  {rates['ours']:10,.0f} per second (median of {args.repeats} blocks; best {rates['ours_best']:,.0f})"
    )
    print(
        f"evaluation, numpy (vectorised):    {rates['theirs']:10,.0f} per second (best {rates['theirs_best']:,.0f}; largest difference {diff:.1e})"
    )
    print(
        f"ratio fpjax / numpy:               {rates['ratio']:10.1f} x   (median of the blocks' ratios; "
        f"best against best {rates['ours_best'] / rates['theirs_best']:.1f} x)"
    )

    # 2. The whole fpjax run (the first seed's timings; later seeds reuse the compiled functions).
    seeds = list(range(args.seed, args.seed + args.seeds))
    fronts_ours, fronts_pm = [], []
    for seed in seeds:
        t0 = time.perf_counter()
        result = allocate(instance, airs, dataclasses.replace(config, seed=seed))
        wall = time.perf_counter() - t0
        if seed == seeds[0]:
            print(
                f"fpjax run:  {wall:6.1f} s wall = {result.compile_seconds:.1f} s compiling + {result.run_seconds:.1f} s "
                f"searching + {wall - result.compile_seconds - result.run_seconds:.1f} s final front in float64; "
                f"{result.evaluations / result.run_seconds:,.0f} evaluations per second in the search"
            )
            search_seconds = result.run_seconds
            result_rate = result.evaluations / result.run_seconds
        fronts_ours.append(
            np.array(
                [
                    [s.objectives["makespan"], -s.objectives["min_distance"], s.objectives["consecutive_distance"]]
                    for s in result.solutions
                ]
            )
        )
        lower_bound = result.lower_bound["makespan"]

    # 3. pymoo on the same encoding, operators, initial population and budget.
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize

    for seed in seeds:
        problem_pm, sampling, crossover, mutation = make_pymoo_problem(
            npv, instance.layer_sizes, args.airs, seed, initial
        )
        algorithm = NSGA2(
            pop_size=args.population,
            sampling=sampling,
            crossover=crossover,
            mutation=mutation,
            eliminate_duplicates=False,
        )
        t0 = time.perf_counter()
        res = minimize(problem_pm, algorithm, ("n_gen", args.generations + 1), seed=seed, verbose=False)
        wall_pm = time.perf_counter() - t0
        if seed == seeds[0]:
            rate_pm = res.algorithm.evaluator.n_eval / wall_pm
            print(
                f"pymoo run:  {wall_pm:6.1f} s wall, {rate_pm:,.0f} evaluations per second over its run (operators "
                f"and sorting included); fpjax's search is {wall_pm / search_seconds:.0f} x faster, "
                f"{result_rate / rate_pm:.0f} x its evaluations per second"
            )
        f_pm = np.atleast_2d(res.F)
        fronts_pm.append(f_pm[nondominated(f_pm)])

    # 4. Front quality on common bounds (minimised objectives), per seed and on average.
    union = np.concatenate(fronts_ours + fronts_pm)
    ideal, nadir = union.min(axis=0), union.max(axis=0)
    hv_ours = [normalised_hypervolume(f, ideal, nadir) for f in fronts_ours]
    hv_pm = [normalised_hypervolume(f, ideal, nadir) for f in fronts_pm]
    print(
        f"hypervolume (normalised on all fronts' bounds), seeds {seeds}: fpjax {np.round(hv_ours, 4).tolist()} "
        f"mean {np.mean(hv_ours):.4f}; pymoo {np.round(hv_pm, 4).tolist()} mean {np.mean(hv_pm):.4f}; "
        f"ratio {np.mean(hv_ours) / np.mean(hv_pm):.3f}"
    )
    best = lambda fronts, j: min(f[:, j].min() for f in fronts)  # noqa: E731
    print(
        f"best makespan: fpjax {best(fronts_ours, 0):.1f} s, pymoo {best(fronts_pm, 0):.1f} s; lower bound {lower_bound:.1f} s"
    )
    print(f"best min_distance: fpjax {-best(fronts_ours, 1):.3f} m, pymoo {-best(fronts_pm, 1):.3f} m")
    print(f"best consecutive_distance: fpjax {best(fronts_ours, 2):.2f} m, pymoo {best(fronts_pm, 2):.2f} m")


if __name__ == "__main__":
    main()
