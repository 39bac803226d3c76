"""The command line's persistent compilation cache (fpjax/compile_cache.py), in fresh processes."""

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = """
import jax, jax.numpy as jnp
from fpjax.compile_cache import enable
hits = []
jax.monitoring.register_event_listener(lambda e, **_: hits.append(e) if e.endswith("cache_hits") else None)
print(enable())
print(float(jax.jit(lambda x: jnp.sin(x) * 2.0)(1.0)), len(hits))
"""


def run(env_extra):
    env = {**os.environ, "PYTHONPATH": str(ROOT), "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0", **env_extra}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.split()


def test_the_second_run_reads_what_the_first_compiled(tmp_path):
    folder = tmp_path / "cache"
    first = run({"FPJAX_COMPILATION_CACHE": str(folder)})
    assert first[0] == str(folder) and first[2] == "0" and any(folder.iterdir())
    second = run({"FPJAX_COMPILATION_CACHE": str(folder)})
    assert second[1] == first[1] and second[2] == "1"  # the same value, read from the cache


def test_off_leaves_the_cache_off(tmp_path):
    assert run({"FPJAX_COMPILATION_CACHE": "off", "XDG_CACHE_HOME": str(tmp_path)})[::2] == ["None", "0"]
    assert not (tmp_path / "fpjax").exists()


TIMED = """
import time, jax, jax.numpy as jnp, numpy as np
from fpjax.compile_cache import enable
from fpjax.compile_timer import CompileTimer
enable()
t0 = time.perf_counter()
with CompileTimer() as compiling:
    for n in range(3):  # three programs (three shapes)
        jax.block_until_ready(jax.jit(lambda x: jnp.sin(x) @ jnp.cos(x).T)(np.ones((n + 2, 40))))
print(compiling.compiles, compiling.seconds, time.perf_counter() - t0)
"""


def test_compile_timer_counts_a_cached_program_once(tmp_path):
    # Cold, then read back from the cache: three compiles each time, and never more seconds than the
    # calls took (a read was counted twice, giving negative run times: "-0.2 s" of searching).
    env = {**os.environ, "PYTHONPATH": str(ROOT), "FPJAX_COMPILATION_CACHE": str(tmp_path / "cache")}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", TIMED], env=env, capture_output=True, text=True, cwd=ROOT)
        assert out.returncode == 0, out.stderr[-2000:]
        compiles, seconds, wall = out.stdout.split()
        assert int(compiles) == 3 and 0.0 < float(seconds) <= float(wall)
