"""Argument types for the `fpjax` command: each rejects a bad value with one clear line."""

from __future__ import annotations

import argparse
from collections.abc import Callable

import numpy as np


def whole_number(minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {text!r}")
        if maximum is not None and value > maximum:
            raise argparse.ArgumentTypeError(f"must be at most {maximum}, got {text!r}")
        return value

    return parse


def number(positive: bool) -> Callable[[str], float]:
    """A finite number, > 0 when `positive`, else >= 0."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not np.isfinite(value) or value < 0 or (positive and value == 0):
            raise argparse.ArgumentTypeError(
                f"must be a {'positive number' if positive else 'number >= 0'}, got {text!r}"
            )
        return value

    return parse


positive_number = number(positive=True)
nonnegative_number = number(positive=False)


def degrees_list(example: str) -> Callable[[str], list[float]]:
    """Comma-separated finite numbers (at least one; empty items skipped); `example` goes in the error."""

    def parse(text: str) -> list[float]:
        problem = f"expected comma-separated degrees like {example}, got {text!r}"
        try:
            values = [float(a) for a in text.split(",") if a.strip()]
        except ValueError:
            raise argparse.ArgumentTypeError(problem) from None
        if not values or not all(np.isfinite(values)):
            raise argparse.ArgumentTypeError(problem)
        return values

    return parse
