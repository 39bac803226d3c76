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


TRACED = """
import sys, jax, jax.numpy as jnp, numpy as np
from fpjax.compile_cache import Traced, enable, traced_folder
enable()
traces = []
def f(x, p):
    traces.append(1)  # runs only while f is traced
    return {"y": jnp.sin(x) * p[0], "z": (x.sum(), p[1] + 1)}
g = Traced(f, sys.argv[1])
out = g(np.arange(4.0), (2.0, jnp.int32(3)))
inner = jax.jit(lambda x: g(x, (2.0, jnp.int32(3)))["y"])(np.arange(4.0))  # inside a trace: traced into it
folder = traced_folder()
print(len(traces), np.asarray(out["y"]).tobytes().hex(), float(out["z"][0]), int(out["z"][1]),
      bool(np.array_equal(inner, out["y"])), len(list(folder.iterdir())) if folder else -1)
"""


def traced(env_extra, key="a"):
    env = {**os.environ, "PYTHONPATH": str(ROOT), **env_extra}
    env.pop("JAX_COMPILATION_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", TRACED, key], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr[-2000:]
    return out.stdout.split()


def test_a_traced_program_is_read_back_by_the_next_process(tmp_path):
    env = {"FPJAX_COMPILATION_CACHE": str(tmp_path / "cache")}
    first = traced(env)
    assert first[0] == "2" and first[2:] == ["6.0", "4", "True", "1"]  # traced to export it, and inside the jit
    second = traced(env)
    assert second[0] == "1" and second[1:] == first[1:]  # only inside the jit: the same numbers, bit for bit
    other = traced(env, key="b")  # another key is another program
    assert other[0] == "2" and other[1] == first[1] and other[-1] == "2"


def test_a_torn_traced_file_is_traced_again_and_replaced(tmp_path):
    env = {"FPJAX_COMPILATION_CACHE": str(tmp_path / "cache")}
    first = traced(env)
    (kept,) = (tmp_path / "cache-traced").iterdir()
    kept.write_bytes(kept.read_bytes()[:100])
    assert traced(env)[:2] == first[:2]  # traced again, the same numbers
    assert traced(env)[0] == "1"  # and read back from the file written in its place


def test_traced_programs_run_with_the_cache_off(tmp_path):
    off = traced({"FPJAX_COMPILATION_CACHE": "off", "XDG_CACHE_HOME": str(tmp_path)})
    on = traced({"FPJAX_COMPILATION_CACHE": str(tmp_path / "cache")})
    assert off[0] == "2" and off[-1] == "-1" and off[1:-1] == on[1:-1]  # nothing kept; the same numbers


def test_a_program_jax_export_cannot_keep_runs_as_plain_jit(monkeypatch):
    # On a backend whose custom calls jax.export does not guarantee, exporting fails after the trace:
    # that signature runs as jax.jit, and an error of fn's own still reaches the caller.
    import jax
    import jax.numpy as jnp
    import numpy as np
    import pytest

    from fpjax.compile_cache import Traced

    def refuse(fn):
        def lowered(*args):
            jax.jit(fn).trace(*args)  # traced as export traces it, then refused
            raise ValueError("custom call not guaranteed stable")

        return lowered

    monkeypatch.setattr(jax.export, "export", refuse)
    traced = Traced(lambda x: {"y": jnp.cos(x) + 1.0}, "test.unexportable")
    x = np.linspace(0.0, 1.0, 5)
    expected = jax.jit(lambda x: jnp.cos(x) + 1.0)(x)  # in this process's precision
    np.testing.assert_allclose(expected, np.cos(x) + 1.0, rtol=1e-6)
    np.testing.assert_array_equal(traced(x)["y"], expected)
    np.testing.assert_array_equal(traced(x)["y"], expected)  # the kept jit, called again
    broken = Traced(lambda x: x @ jnp.ones(3), "test.broken")  # [5] @ [3]: fn's own error
    with pytest.raises(TypeError):
        broken(x)


def test_a_kept_array_is_read_back_bit_for_bit_and_a_torn_one_rebuilt(tmp_path, monkeypatch):
    import numpy as np

    from fpjax import compile_cache

    builds = []

    def build():
        builds.append(1)
        return np.random.default_rng(len(builds)).normal(size=(3, 4, 5))

    monkeypatch.setattr(compile_cache, "arrays_folder", lambda: tmp_path)
    first = compile_cache.kept_array("a field", build)
    np.testing.assert_array_equal(compile_cache.kept_array("a field", build), first)  # read back, not built
    assert len(builds) == 1 and len(list(tmp_path.glob("*.npy"))) == 1
    (kept,) = tmp_path.glob("*.npy")
    kept.write_bytes(kept.read_bytes()[:60])  # torn
    again = compile_cache.kept_array("a field", build)
    assert len(builds) == 2 and again.shape == (3, 4, 5)  # built again (the second draw)
    np.testing.assert_array_equal(compile_cache.kept_array("a field", build), again)  # and kept in its place
    assert compile_cache.kept_array("another", build).shape == (3, 4, 5) and len(builds) == 3
    monkeypatch.setattr(compile_cache, "arrays_folder", lambda: None)  # the cache off: built every time
    compile_cache.kept_array("a field", build)
    assert len(builds) == 4
