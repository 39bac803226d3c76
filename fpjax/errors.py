"""The one error type for bad input: a single line that names the file, the key path and the value."""

from __future__ import annotations

import json
from typing import Any

_NO_VALUE = object()
_MAX_VALUE_CHARS = 120


def key_path(*parts: str | int) -> str:
    """`("layers", 1, "toolpaths", 3)` -> `layers[1].toolpaths[3]` (indices 0-based)."""
    out = ""
    for part in parts:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else part
    return out


def show_value(value: Any) -> str:
    """A short one-line rendering of a bad value (JSON-like; NaN and Infinity as JSON writes them)."""
    try:
        text = json.dumps(value, allow_nan=True)
    except (TypeError, ValueError):
        text = repr(value)
    text = " ".join(text.split())
    if len(text) > _MAX_VALUE_CHARS:
        text = text[: _MAX_VALUE_CHARS - 3] + "..."
    return text


class InputError(ValueError):
    """Bad input. `str(err)` is one line: `FILE: KEY: PROBLEM: VALUE` (key and value when known)."""

    def __init__(self, file: str, key: str | None, problem: str, value: Any = _NO_VALUE):
        self.file = str(file)
        self.key = key
        self.problem = problem
        self.value = None if value is _NO_VALUE else value
        self._value = value
        line = self.file
        if key:
            line += f": {key}"
        line += f": {problem}"
        if value is not _NO_VALUE:
            line += f": {show_value(value)}"
        super().__init__(line)

    def renamed(self, key: str | None) -> InputError:
        """The same error at another key path (a reader's parts used inside another file's layout)."""
        return InputError(self.file, key, self.problem, self._value)
