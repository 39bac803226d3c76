"""JAX's persistent compilation cache for the command line: what one run compiled (a search, a planner's
kernels) is read from disk by the next run with the same shapes, instead of compiled again;
Stage 2's kernels kept traced beside it (`Traced`), read back instead of traced again; and arrays that
take seconds to build (`kept_array`: a part's distance field)."""

from __future__ import annotations

import hashlib
import os
import pickle
from pathlib import Path

import jax
import jaxlib
import numpy as np

ENV = "FPJAX_COMPILATION_CACHE"  # a folder, or "off"


def default_folder() -> Path:
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "fpjax" / "jax"


def enable() -> str | None:
    """Turn the cache on (call it before the first compilation) in $FPJAX_COMPILATION_CACHE, else
    ~/.cache/fpjax/jax; "off" leaves it off, and JAX's own JAX_COMPILATION_CACHE_DIR is left to JAX.
    Returns the folder in use, or None."""
    if os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return os.environ["JAX_COMPILATION_CACHE_DIR"]
    folder = os.environ.get(ENV) or str(default_folder())
    if folder.lower() == "off":
        return None
    jax.config.update("jax_compilation_cache_dir", folder)
    # Every program, not only those that took a second to compile: a plan's eager steps compile some
    # ninety small ones (a tenth to a quarter of a second each here), as many as its big kernels take.
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    return folder


# Traced programs kept too: JAX's cache above saves the compile, but every process still traces and
# lowers each program to find its key (docs/model.md weighs what that cost Stage 2). A
# `Traced` function keeps its programs exported (jax.export) beside JAX's cache folder, and a later
# process with the same code, settings and shapes reads them back instead of tracing them.
FORMAT = 1  # of the files below: a change makes every old one a miss
_source: str | None = None


def source_digest() -> str:
    """A digest of fpjax's own code (every .py file of the package), JAX's version and the settings a
    trace depends on: a program kept by other code is never read back."""
    global _source
    if _source is None:
        h = hashlib.sha256(f"{FORMAT} {jax.__version__} {jaxlib.__version__}".encode())
        root = Path(__file__).resolve().parent
        for path in sorted(root.rglob("*.py")):
            h.update(str(path.relative_to(root)).encode())
            h.update(path.read_bytes())
        _source = h.hexdigest()
    return hashlib.sha256(
        f"{_source} {jax.config.jax_enable_x64} {jax.default_backend()} {jax.devices()[0].device_kind}".encode()
    ).hexdigest()


def fingerprint(*values) -> str:
    """A digest of pytrees of arrays and plain values (their structure, shapes, dtypes and numbers): what a
    program closes over as constants, for a `Traced` key."""
    h = hashlib.sha256()
    for value in values:
        leaves, tree = jax.tree_util.tree_flatten(value)
        h.update(str(tree).encode())
        for leaf in leaves:
            a = np.asarray(leaf)
            h.update(f"{a.shape} {a.dtype.str}".encode())
            h.update(np.ascontiguousarray(a).tobytes() if a.dtype != object else repr(leaf).encode())
    return h.hexdigest()


def traced_folder() -> Path | None:
    """Where `Traced` programs are kept: beside JAX's compilation cache folder (FOLDER-traced), or nowhere
    while that cache is off."""
    folder = jax.config.jax_compilation_cache_dir
    return Path(f"{folder}-traced") if folder else None


FILES_KEPT = 16  # arrays kept by `kept_array`: the oldest beyond it are removed


def arrays_folder() -> Path | None:
    """Where `kept_array` keeps arrays: FOLDER-arrays beside JAX's compilation cache folder, or nowhere while
    that cache is off."""
    folder = jax.config.jax_compilation_cache_dir
    return Path(f"{folder}-arrays") if folder else None


def kept_array(key: str, build) -> np.ndarray:
    """The array `build()` returns, kept on disk beside JAX's compilation cache folder (FOLDER-arrays) by
    `key` and fpjax's code (`source_digest`), read back by a later process instead of built again (a
    part's distance field: seconds of k-d tree queries). Byte for byte what build() gave; built every
    time while that cache is off. The FILES_KEPT arrays last used are kept."""
    folder = arrays_folder()
    if folder is None:
        return build()
    path = folder / f"{hashlib.sha256(f'{key} {source_digest()}'.encode()).hexdigest()}.npy"
    try:
        out = np.load(path, allow_pickle=False)
        os.utime(path)
        return out
    except (OSError, ValueError):  # missing, torn or foreign: built again and replaced
        pass
    out = np.asarray(build())
    try:
        folder.mkdir(parents=True, exist_ok=True)
        part = path.with_suffix(f".{os.getpid()}.tmp")
        with open(part, "wb") as f:
            np.save(f, out, allow_pickle=False)
        os.replace(part, path)  # whole or not at all: other processes may be reading
        for old in sorted(folder.glob("*.npy"), key=lambda p: p.stat().st_mtime)[:-FILES_KEPT]:
            old.unlink(missing_ok=True)
    except OSError:
        pass
    return out


def _signature(leaves) -> tuple:
    return tuple(
        (type(x).__name__, np.shape(x), str(getattr(x, "dtype", "")), bool(getattr(x, "weak_type", False)))
        for x in leaves
    )


class Traced:
    """`jax.jit(fn)` whose programs run exported: traced once per signature (the arguments' tree, shapes
    and dtypes) and kept on disk (`traced_folder`), so that a later process calls them without tracing.
    `key`: everything fn depends on besides its arguments and fpjax's code (a function's name, what it
    closes over: `fingerprint`); the same key must mean the same program. Cache on or off, the same
    exported program runs: the results do not depend on the cache. Called inside another function's
    trace, it is `jax.jit(fn)`, traced into that one; a program jax.export cannot keep runs as
    `jax.jit(fn)` too."""

    def __init__(self, fn, key: str):
        self.fn, self.key = fn, key
        self.__name__ = getattr(fn, "__name__", None) or getattr(getattr(fn, "func", None), "__name__", "traced")
        self._programs: dict[tuple, tuple] = {}  # (tree, signature) -> (jitted call, output tree)
        self._inline = jax.jit(fn)

    def __call__(self, *args):
        leaves, tree = jax.tree_util.tree_flatten(args)
        if any(isinstance(x, jax.core.Tracer) for x in leaves):  # called inside another trace: part of it
            return self._inline(*args)
        sig = (tree, _signature(leaves))
        program = self._programs.get(sig)
        if program is None:
            program = self._programs[sig] = self._load(leaves, tree, sig[1])
        call, out_tree = program
        return jax.tree_util.tree_unflatten(out_tree, call(*leaves))

    def _load(self, leaves, tree, signature):
        name = hashlib.sha256(f"{self.key} {source_digest()} {tree} {signature}".encode()).hexdigest()
        folder = traced_folder()
        path = folder / f"{name}.bin" if folder else None
        if path is not None and path.exists():
            try:
                data = path.read_bytes()
                size = int.from_bytes(data[:8], "little")
                out_tree = pickle.loads(data[8 : 8 + size])
                return jax.jit(jax.export.deserialize(bytearray(data[8 + size :])).call), out_tree
            except Exception:  # noqa: BLE001 (a torn or foreign file: traced again and replaced)
                pass
        trees = []

        def flat(*xs):
            out, out_tree = jax.tree_util.tree_flatten(self.fn(*jax.tree_util.tree_unflatten(tree, xs)))
            trees.append(out_tree)
            return out

        try:
            blob = jax.export.export(jax.jit(flat))(*leaves).serialize()
        except Exception:  # noqa: BLE001
            if not trees:  # fn itself fails to trace: its own error
                raise
            # Traced, but not exportable (say, a custom call jax.export does not guarantee on this
            # backend): this signature runs as plain `jax.jit`, traced in every process.
            return jax.jit(flat), trees[0]
        if path is not None:
            head = pickle.dumps(trees[0])
            data = len(head).to_bytes(8, "little") + head + blob
            try:
                folder.mkdir(parents=True, exist_ok=True)
                part = path.with_suffix(f".{os.getpid()}.tmp")
                part.write_bytes(data)
                os.replace(part, path)  # whole or not at all: other processes may be reading
            except OSError:
                pass
        return jax.jit(jax.export.deserialize(bytearray(blob)).call), trees[0]  # as a later process reads it
