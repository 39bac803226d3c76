"""Every reader fuzzed at length: 2,000 mutations (tests/fuzzing.py, each invalid by construction) of each
file kind fpjax reads, and of the command's arguments; prints, per reader, how many were refused as they
must be (one line naming the file), accepted, crashed, or refused with a bad message, and examples of
any failure. Exit 1 on any failure.

    python benchmarks/fuzz_readers.py [--count 2000] [--seed 0]

The valid files are the dome patch's (tests/instances.py): its instance, an allocation of it, a plan of
the first 12 steps of that allocation (planned here: a minute on 2 cores), an airs file, the built-in
URDF and its sphere model (JSON and YAML).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the mutation engine lives with the tests

import numpy as np  # noqa: E402

import fpjax.kinematics  # noqa: E402, F401  (float64)
from fpjax.allocation_file import load_allocation, read_airs_file  # noqa: E402
from fpjax.cli import main as fpjax_main  # noqa: E402
from fpjax.config import identical_airs  # noqa: E402
from fpjax.instance_file import load_instance  # noqa: E402
from fpjax.kinematics.robots import load_robot  # noqa: E402
from fpjax.parts import Part  # noqa: E402
from fpjax.plan_file import load_plan  # noqa: E402
from fpjax.planning.planner import Planner, plan_data  # noqa: E402
from fpjax.planning.validate import resolve  # noqa: E402
from fpjax.surfaces import dome  # noqa: E402
from tests import fuzzing  # noqa: E402
from tests.instances import PATCH_SEQUENCES, patch_instance  # noqa: E402
from tests.test_fuzz import SPHERES, URDF, write_valid_files  # noqa: E402


def valid_files(folder: Path):
    """The valid files in `folder` (tests/test_fuzz.py), with a plan of the patch's first 12 steps planned
    here: (part, documents by kind)."""
    built = dome()
    part = Part(patch_instance(built), built[1], None)
    airs = identical_airs(2, transition_time=19.72)
    planner = Planner(part.instance, part.mesh, load_robot())
    plan = plan_data(planner.plan(airs, PATCH_SEQUENCES, max_steps=12), planner, airs, "dome-patch", None, "a#0")
    return part, write_valid_files(folder, part, airs, plan)


def arguments(folder: Path, docs: dict, tmp: Path, count: int, seed: int) -> fuzzing.Tally:
    tally = fuzzing.Tally()
    for argv, guard in fuzzing.argument_cases(folder, docs, tmp, np.random.default_rng(seed), count):
        guard.write_text("precious")
        err = io.StringIO()
        mutation = fuzzing.Mutation("argv", " ".join(argv[:1]), " ".join(argv).encode())
        tally.kinds[argv[0]] += 1
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = fpjax_main(argv)
        except Exception as exc:  # noqa: BLE001  (a traceback is what must never happen)
            tally.crashed.append((mutation, repr(exc)))
            continue
        text = err.getvalue()
        if code == 0:
            tally.accepted.append((mutation, "exit 0"))
        elif code != 2 or text.count("\n") != 1 or not text.startswith("fpjax") or guard.read_text() != "precious":
            tally.bad_message.append((mutation, f"exit {code}: {text!r}"))
        else:
            tally.refused += 1
    return tally


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=2000, help="mutations per reader (2000)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        folder = tmp / "valid"
        folder.mkdir()
        t0 = time.perf_counter()
        part, docs = valid_files(folder)
        print(f"valid files ready in {time.perf_counter() - t0:.1f} s")
        readers = {
            "allocation": (fuzzing.ALLOCATION, lambda p: load_allocation(p, part.instance), ".json"),
            "plan": (fuzzing.PLAN, lambda p: resolve(load_plan(p), part, str(p)), ".json"),
            "airs": (fuzzing.AIRS, read_airs_file, ".json"),
            "instance": (fuzzing.INSTANCE, load_instance, ".json"),
            "spheres (JSON)": (fuzzing.SPHERES, lambda p: load_robot(str(URDF), spheres=str(p)), ".json"),
            "spheres (YAML)": (fuzzing.SPHERES, lambda p: load_robot(str(URDF), spheres=str(p)), ".yml"),
        }
        failed = 0
        rows = []
        for name, (rules, read, suffix) in readers.items():
            doc = docs[name.split()[0]]
            t0 = time.perf_counter()
            tally = fuzzing.fuzz(
                read,
                tmp / f"mutated{suffix}",
                lambda rng, doc=doc, rules=rules: fuzzing.json_mutation(doc, rules, rng),
                args.count,
                args.seed,
            )
            rows.append((name, tally, time.perf_counter() - t0))
        text = URDF.read_text()
        t0 = time.perf_counter()
        tally = fuzzing.fuzz(
            lambda p: load_robot(str(p), spheres=str(SPHERES)),
            tmp / "mutated.urdf",
            lambda rng: fuzzing.urdf_mutation(text, rng),
            args.count,
            args.seed,
        )
        rows.append(("URDF", tally, time.perf_counter() - t0))
        t0 = time.perf_counter()
        rows.append(("arguments", arguments(folder, docs, tmp, args.count, args.seed), time.perf_counter() - t0))
        print(
            f"{'reader':<16} {'mutations':>9} {'refused':>8} {'accepted':>9} {'crashed':>8} {'bad message':>12}  seconds"
        )
        for name, tally, seconds in rows:
            n = sum(tally.kinds.values())
            print(
                f"{name:<16} {n:>9} {tally.refused:>8} {len(tally.accepted):>9} {len(tally.crashed):>8} "
                f"{len(tally.bad_message):>12}  {seconds:7.1f}"
            )
            failed += tally.failures
        for name, tally, _ in rows:
            if tally.failures:
                print(f"{name}: {tally.summary()}")
        for name, tally, _ in rows:
            print(f"{name}: " + ", ".join(f"{k} {v}" for k, v in sorted(tally.kinds.items())))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
