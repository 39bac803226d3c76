"""Seconds JAX spends tracing and compiling, from its own monitoring events (so cached calls count 0),
per thread: what another thread compiles meanwhile (experiments warm Stage 2 up while Stage 1 runs) is
not counted. A program read from the persistent compilation cache counts as a compile (it was not reused
in memory), its reading time as its seconds: JAX's backend-compile event covers the read (the cache's own
retrieval event times a part of the same interval, so it is not added again)."""

from __future__ import annotations

import threading
from collections import defaultdict

import jax

_BACKEND = "/jax/core/compile/backend_compile_duration"  # an XLA compile or a persistent-cache read
_totals = defaultdict(lambda: {"seconds": 0.0, "compiles": 0})  # thread id -> totals


def _listener(event: str, duration: float, **_) -> None:
    if event.startswith("/jax/core/compile/"):
        totals = _totals[threading.get_ident()]
        totals["seconds"] += duration
        totals["compiles"] += event == _BACKEND


jax.monitoring.register_event_duration_secs_listener(_listener)


class CompileTimer:
    """`with CompileTimer() as t: ...` then t.seconds (tracing + compiling) and t.compiles (XLA compiles and
    persistent-cache reads)."""

    def __enter__(self):
        self._totals = _totals[threading.get_ident()]
        self._start = dict(self._totals)
        return self

    def __exit__(self, *exc):
        self.seconds = self._totals["seconds"] - self._start["seconds"]
        self.compiles = self._totals["compiles"] - self._start["compiles"]
        return False
