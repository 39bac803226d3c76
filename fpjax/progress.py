"""A one-line progress bar on stderr (nothing when disabled): generations of Stage 1, tool-paths of Stage 2."""

from __future__ import annotations

import sys
import time


class Progress:
    def __init__(self, total: int, enabled: bool, label: str = "generation"):
        self.total, self.enabled, self.label, self.t0 = total, enabled, label, time.perf_counter()

    def show(self, done: int) -> None:
        if not self.enabled:
            return
        width = 30
        filled = int(width * done / max(self.total, 1))
        elapsed = time.perf_counter() - self.t0
        sys.stderr.write(
            f"\r{self.label} {done:>6}/{self.total} [{'#' * filled}{'.' * (width - filled)}] {elapsed:6.1f} s"
        )
        if done >= self.total:
            sys.stderr.write("\n")
        sys.stderr.flush()
