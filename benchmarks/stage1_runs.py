"""Several Stage 1 runs in one program: vmapped against one after another (lax.map), in the same run.

    python benchmarks/stage1_runs.py                       # the dome and the curved panel, 5 runs, 100 generations
    python benchmarks/stage1_runs.py --runs 3 --generations 200 --parts dome

`run_nsga2` runs several seeds one after another on a CPU and vmapped elsewhere (`runs_sequential`).
For each part (2 AIRs, population 200), both ways are compiled, then timed in alternating pairs (this
machine's speed drifts); prints each way's seconds, their ratio per pair, and whether both give the same
final populations and objectives, bit for bit.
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
from fpjax.allocation.problem import build_problem  # noqa: E402
from fpjax.allocation.run import _chunk, _init  # noqa: E402
from fpjax.config import Stage1Config, identical_airs  # noqa: E402
from fpjax.surfaces import PAPER_PARTS  # noqa: E402


def search(problem, keys, config: Stage1Config, sequential: bool):
    """(final state, seconds) of `config.generations` generations of every run (compiled already)."""
    static = config.compiled()
    t0 = time.perf_counter()
    state = _init(problem, keys, static, sequential)
    total = jnp.int32(config.generations)
    for _ in range(-(-config.generations // config.chunk)):
        state, _ = _chunk(state, problem, total, static, sequential)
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
    parser.add_argument("--pairs", type=int, default=2)
    args = parser.parse_args()
    print(f"{jax.default_backend()}, {os.cpu_count()} cores; {args.runs} runs of population 200")
    same = True
    for name in args.parts.split(","):
        paper = PAPER_PARTS[name]
        instance, _ = paper.build()
        problem = build_problem(instance, identical_airs(2, transition_time=paper.transition_time))
        config = Stage1Config(generations=args.generations)
        keys = jnp.stack([jax.random.key(s) for s in range(args.runs)])
        warm = dataclasses.replace(config, generations=config.chunk)
        for sequential in (False, True):  # compile both
            search(problem, keys, warm, sequential)
        for pair in range(args.pairs):
            (a, t_vmap), (b, t_seq) = (search(problem, keys, config, s) for s in (False, True))
            print(
                f"  {name}, {args.generations} generations, pair {pair + 1}: vmapped {t_vmap:.2f} s, "
                f"one after another {t_seq:.2f} s: {t_vmap / t_seq:.2f}x"
            )
            same &= all(np.array_equal(x, y) for x, y in zip(plain(a), plain(b)))
    print(f"the same states both ways: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
