"""Stage 2 on parts fpjax has never seen: generated meshes (a 1 x 0.5 m doubly curved skin, a larger one, a
cylinder section, a saddle), their tool-paths from `fpjax toolpaths`, Stage 1 (`fpjax allocate PART.json
--airs N`), then `fpjax plan`, validated against the mesh, exactly as a user runs them. A built-in part
(dome, curved) is allocated by its name, for more AIRs than its case study's. Prints per part and AIR
count: tool-paths, steps, base moves, unreached waypoints, the verdict and the commands' times.

    python benchmarks/generated_parts.py [--parts skin,skin-large,cylinder,saddle] [--airs 2,3] [--out DIR]
    python benchmarks/generated_parts.py --parts dome,curved --airs 3,4
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh


def grid_mesh(xs, ys, height) -> trimesh.Trimesh:
    """The surface z = height(x, y) over the grid xs x ys, two triangles a cell, normals up."""
    x, y = np.meshgrid(xs, ys, indexing="ij")
    vertices = np.stack([x, y, height(x, y)], axis=-1).reshape(-1, 3)
    nx, ny = len(xs), len(ys)
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij")
    a, b, c, d = (i * ny + j), ((i + 1) * ny + j), ((i + 1) * ny + j + 1), (i * ny + j + 1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return trimesh.Trimesh(vertices, faces, process=False)


def cylinder_section(radius=0.6, half_angle_deg=60.0, length=0.8, axis_z=0.1) -> trimesh.Trimesh:
    """The outside of a cylinder (axis along x at height axis_z), +-half_angle from the top."""
    xs = np.linspace(-length / 2, length / 2, 41)
    angles = np.radians(np.linspace(-half_angle_deg, half_angle_deg, 61))
    x, a = np.meshgrid(xs, angles, indexing="ij")
    vertices = np.stack([x, radius * np.sin(a), axis_z + radius * np.cos(a)], axis=-1).reshape(-1, 3)
    nx, na = x.shape
    i, j = np.meshgrid(np.arange(nx - 1), np.arange(na - 1), indexing="ij")
    a0, b0, c0, d0 = (i * na + j), ((i + 1) * na + j), ((i + 1) * na + j + 1), (i * na + j + 1)
    faces = np.concatenate([np.stack([a0, b0, c0], -1).reshape(-1, 3), np.stack([a0, c0, d0], -1).reshape(-1, 3)])
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    if mesh.face_normals[:, 2].mean() < 0:
        mesh.invert()
    return mesh


PARTS = {
    # z = 0.6 m less the sag of radii 2 m along x and 1 m along y: doubly curved, 1 x 0.5 m
    "skin": lambda: grid_mesh(
        np.linspace(-0.5, 0.5, 51), np.linspace(-0.25, 0.25, 26), lambda x, y: 0.6 - x**2 / 4 - y**2 / 2
    ),
    "skin-large": lambda: grid_mesh(
        np.linspace(-0.8, 0.8, 81), np.linspace(-0.4, 0.4, 41), lambda x, y: 0.6 - x**2 / 6 - y**2 / 3
    ),
    "cylinder": cylinder_section,
    # a saddle 0.8 x 0.8 m: up along x, down along y, radius 1.5 m
    "saddle": lambda: grid_mesh(
        np.linspace(-0.4, 0.4, 41), np.linspace(-0.4, 0.4, 41), lambda x, y: 0.5 + (x**2 - y**2) / 3
    ),
}


BUILT_IN = ("dome", "curved")


def run(command: list[str]) -> tuple[int, str, float]:
    t = time.perf_counter()
    done = subprocess.run(command, capture_output=True, text=True)
    return done.returncode, done.stdout + done.stderr, time.perf_counter() - t


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", default=",".join(PARTS), help=f"of {', '.join([*PARTS, *BUILT_IN])}")
    ap.add_argument("--airs", default="2,3")
    ap.add_argument("--out", help="folder for the meshes, instances, allocations and plans (default: temporary)")
    args = ap.parse_args(argv)
    unknown = [p for p in args.parts.split(",") if p not in PARTS and p not in BUILT_IN]
    if unknown:
        ap.error(f"--parts: unknown part: {', '.join(unknown)}")
    fpjax = str(Path(sys.executable).parent / "fpjax")
    out = Path(args.out or tempfile.mkdtemp(prefix="fpjax-parts-"))
    out.mkdir(parents=True, exist_ok=True)
    failed = 0
    for name in args.parts.split(","):
        if name in BUILT_IN:
            part = name
        else:
            stl, part = out / f"{name}.stl", str(out / f"{name}.json")
            PARTS[name]().export(stl)
            code, text, _ = run([fpjax, "toolpaths", str(stl), "-o", part])
            if code:
                print(f"{name}: toolpaths failed: {text.strip().splitlines()[-1]}")
                failed += 1
                continue
        for n in (int(v) for v in args.airs.split(",")):
            alloc, plan = out / f"{name}.{n}.alloc.json", out / f"{name}.{n}.plan.json"
            code, text, t_alloc = run([fpjax, "allocate", part, "--airs", str(n), "-o", str(alloc)])
            if code:
                print(f"{name}, {n} AIRs: allocate failed: {text.strip().splitlines()[-1]}")
                failed += 1
                continue
            code, text, t_plan = run([fpjax, "plan", str(alloc), "-o", str(plan)])
            head = next((line for line in text.splitlines() if " steps, " in line), "")
            found = re.search(r"(\d+) tool-paths, (\d+) steps, (\d+) base moves", head)
            unreached = text.count("unreached: AIR")
            verdict = "feasible" if code == 0 else f"exit {code}"
            failed += code != 0
            print(
                f"{name}, {n} mobile AIRs: "
                + (f"{found[1]} tool-paths, {found[2]} steps, {found[3]} base moves" if found else head)
                + f", {unreached} unreached waypoints; {verdict}; "
                f"allocate {t_alloc:.0f} s, plan {t_plan:.0f} s (first run, compiling included)"
            )
    print(f"files in {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
