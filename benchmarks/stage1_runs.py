"""Several Stage 1 runs: vmapped in one program, one after another in one program (lax.map), and one
after another with the one-run program (`run_nsga2` on a CPU), in the same run.

    python benchmarks/stage1_runs.py                       # the dome and the curved panel, 5 runs, 100 generations
    python benchmarks/stage1_runs.py --runs 3 --generations 200 --parts dome

`run_nsga2` (timed itself) runs several seeds one after another on a CPU, each with the program a
single run compiles, and vmapped elsewhere (`runs_sequential`). For each part (2 AIRs, population 200),
every way is compiled, then timed in alternating rounds (this machine's speed drifts); prints each way's
seconds, the ratios to the vmapped program per round, and whether all give the same final populations
and objectives, bit for bit.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from functools import partial

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import fpjax.allocation  # noqa: E402, F401
from fpjax.allocation.problem import build_problem  # noqa: E402
from fpjax.allocation.run import _chunk, _init, run_nsga2  # noqa: E402
from fpjax.config import Stage1Config, identical_airs  # noqa: E402
from fpjax.surfaces import PAPER_PARTS  # noqa: E402


@partial(jax.jit, static_argnames="config")
def _init_map(problem, keys, config):
    """_init's runs one after another in one program."""
    return jax.lax.map(lambda k: jax.tree.map(lambda x: x[0], _init(problem, k[None], config)), keys)


@partial(jax.jit, static_argnames="config")
def _chunk_map(state, problem, total, config):
    """_chunk's runs one after another in one program."""
    one = lambda s: jax.tree.map(lambda x: x[0], _chunk(jax.tree.map(lambda x: x[None], s), problem, total, config))  # noqa: E731
    return jax.lax.map(one, state)


WAYS = ("vmapped", "lax.map", "run_nsga2")  # run_nsga2: on a CPU in turn, each with the one-run program


def search(problem, runs: int, config: Stage1Config, way: str):
    """(final state, seconds) of `config.generations` generations of runs 0 .. runs - 1 (compiled already)."""
    t0 = time.perf_counter()
    if way == "run_nsga2":
        state, _, _ = run_nsga2(problem, config, tuple(range(runs)))
        return state, time.perf_counter() - t0
    static = config.compiled()
    init, chunk = (_init_map, _chunk_map) if way == "lax.map" else (_init, _chunk)
    state = init(problem, jnp.stack([jax.random.key(s) for s in range(runs)]), static)
    total = jnp.int32(config.generations)
    for _ in range(-(-config.generations // config.chunk)):
        state, _ = chunk(state, problem, total, static)
    state = jax.block_until_ready(state)
    return state, time.perf_counter() - t0


def plain(state) -> list[np.ndarray]:
    """The state's leaves as numpy arrays (a key as its raw data)."""
    leaves = jax.tree.leaves(state)
    return [np.asarray(jax.random.key_data(x) if jnp.issubdtype(x.dtype, jax.dtypes.prng_key) else x) for x in leaves]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parts", default="dome,curved")
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--generations", type=int, default=100)
    parser.add_argument("--rounds", type=int, default=2)
    args = parser.parse_args()
    print(f"{jax.default_backend()}, {os.cpu_count()} cores; {args.runs} runs of population 200")
    same = True
    for name in args.parts.split(","):
        paper = PAPER_PARTS[name]
        instance, _ = paper.build()
        problem = build_problem(instance, identical_airs(2, transition_time=paper.transition_time))
        config = Stage1Config(generations=args.generations)
        warm = dataclasses.replace(config, generations=config.chunk)
        for way in WAYS:  # compile each
            search(problem, args.runs, warm, way)
        for r in range(args.rounds):
            (ref, t_ref), *others = (search(problem, args.runs, config, way) for way in WAYS)
            times = ", ".join(f"{way} {t:.2f} s ({t_ref / t:.2f}x)" for way, (_, t) in zip(WAYS[1:], others))
            print(f"  {name}, {args.generations} generations, round {r + 1}: vmapped {t_ref:.2f} s, {times}")
            same &= all(np.array_equal(x, y) for other, _ in others for x, y in zip(plain(ref), plain(other)))
    print(f"the same states every way: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
