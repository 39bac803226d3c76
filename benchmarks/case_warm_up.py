"""A case study with and without Stage 2's warm-up thread (CaseConfig.warm_up), in the same run.

    python benchmarks/case_warm_up.py                          # case study 2, quick preset, 1 pair
    python benchmarks/case_warm_up.py --study case_study_1 --preset default --pairs 2

Each run is a fresh process with a fresh compilation cache (a first run: everything compiled), the
two settings alternating pair by pair (this machine's speed drifts). Prints each run's wall and CPU
seconds (the process's user + system time), the ratios with/without per pair, and whether both
settings wrote the same allocation and plan files.
"""

from __future__ import annotations

import argparse
import filecmp
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

SCRIPT = """
import dataclasses, importlib, sys
from fpjax.compile_cache import enable
enable()
study = importlib.import_module("experiments." + sys.argv[1])
config = dataclasses.replace(study.CONFIGS[sys.argv[2]], out=sys.argv[3], warm_up=sys.argv[4] == "1")
study.main(config)
"""


def run(study: str, preset: str, out: Path, warm_up: bool) -> tuple[float, float]:
    """(wall s, CPU s) of one study run in a fresh process with an empty compilation cache."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "FPJAX_COMPILATION_CACHE": cache, "PYTHONPATH": str(ROOT)}
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        args = [sys.executable, "-c", SCRIPT, study, preset, str(out), "1" if warm_up else "0"]
        subprocess.run(args, env=env, cwd=ROOT, check=True, capture_output=True)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", default="case_study_2", choices=["case_study_1", "case_study_2"])
    parser.add_argument("--preset", default="quick", choices=["quick", "default"])
    parser.add_argument("--pairs", type=int, default=1)
    args = parser.parse_args()
    print(f"{args.study} --{args.preset}, {os.cpu_count()} cores: fresh process and compilation cache each run")
    with tempfile.TemporaryDirectory() as tmp:
        same = True
        for pair in range(args.pairs):
            times = {}
            for warm_up in (False, True):
                out = Path(tmp) / f"{pair}-{int(warm_up)}"
                times[warm_up] = run(args.study, args.preset, out, warm_up)
                print(
                    f"  pair {pair + 1}, warm-up {'on ' if warm_up else 'off'}: "
                    f"{times[warm_up][0]:6.1f} s wall, {times[warm_up][1]:6.1f} s CPU"
                )
            (w0, c0), (w1, c1) = times[False], times[True]
            print(f"  pair {pair + 1}: with the warm-up / without: wall {w1 / w0:.2f}x, CPU {c1 / c0:.2f}x")
            for name in ("allocation.json", "plan.json"):
                a, b = Path(tmp) / f"{pair}-0" / name, Path(tmp) / f"{pair}-1" / name
                same &= filecmp.cmp(a, b, shallow=False)
        print(f"same allocation and plan files both ways: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
