"""JAX's persistent compilation cache for the command line: what one run compiled (a search, a planner's
kernels) is read from disk by the next run with the same shapes, instead of compiled again."""

from __future__ import annotations

import os
from pathlib import Path

import jax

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
