"""Seconds JAX spends tracing and compiling, from its own monitoring events (so cached calls count 0)."""

from __future__ import annotations

import jax

_BACKEND = "/jax/core/compile/backend_compile_duration"
_totals = {"seconds": 0.0, "compiles": 0}


def _listener(event: str, duration: float, **_) -> None:
    if event.startswith("/jax/core/compile/"):
        _totals["seconds"] += duration
        _totals["compiles"] += event == _BACKEND


jax.monitoring.register_event_duration_secs_listener(_listener)


class CompileTimer:
    """`with CompileTimer() as t: ...` then t.seconds (tracing + compiling) and t.compiles (XLA compiles)."""

    def __enter__(self):
        self._start = dict(_totals)
        return self

    def __exit__(self, *exc):
        self.seconds = _totals["seconds"] - self._start["seconds"]
        self.compiles = _totals["compiles"] - self._start["compiles"]
        return False
