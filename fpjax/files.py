"""Reading JSON with errors that name the file; writing files atomically, JSON compactly."""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from fpjax.errors import InputError


def read_text(path: str | os.PathLike) -> str:
    """A UTF-8 file's text; a missing or unreadable file is an InputError naming it."""
    path = Path(path)
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), None, "no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(str(path), None, f"cannot read: {err}") from None


def parse_json(text: str, file: str) -> Any:
    try:
        return json.loads(text)
    except json.JSONDecodeError as err:
        raise InputError(file, None, f"invalid JSON at line {err.lineno} column {err.colno}: {err.msg}") from None


def read_json(path: str | os.PathLike) -> Any:
    """Parse a JSON file; a missing file or invalid JSON is an InputError naming the file."""
    return parse_json(read_text(path), str(path))


def read_data(path: str | os.PathLike) -> Any:
    """Parse a JSON file, or a YAML one by its suffix (.yml, .yaml); errors are InputErrors naming the file."""
    text = read_text(path)
    if Path(path).suffix.lower() not in (".yml", ".yaml"):
        return parse_json(text, str(path))
    import yaml

    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise InputError(str(path), None, f"invalid YAML: {' '.join(str(err).split())}") from None


def check_keys(obj: Any, file: str, where: str, required: Iterable[str], optional: Iterable[str] = ()) -> dict:
    """`obj` must be an object holding every required key and nothing unknown; returns it."""
    if not isinstance(obj, dict):
        raise InputError(file, where or "top level", "expected an object", obj)
    required = tuple(required)
    known = set(required) | set(optional)
    for key in obj:
        if key not in known:
            sub = f"{where}.{key}" if where else key
            raise InputError(file, sub, f"unknown key (known: {', '.join(sorted(known))})")
    for key in required:
        if key not in obj:
            raise InputError(file, where or "top level", f"missing key '{key}'")
    return obj


def is_number(value: Any) -> bool:
    """A JSON number: int or float, not bool (True is an int in Python, not a number in a file)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(value: Any, file: str, where: str, minimum: float | None = None, positive: bool = False) -> float:
    """A finite number (at least `minimum`; above 0 when `positive`), else an InputError naming it."""
    if not is_number(value) or not math.isfinite(value):
        raise InputError(file, where, "expected a finite number", value)
    if positive and not value > 0:
        raise InputError(file, where, "must be a positive number", value)
    if minimum is not None and value < minimum:
        raise InputError(file, where, f"must be a number >= {minimum:g}", value)
    return float(value)


def numbers(value: Any, count: int, file: str, where: str) -> list[float]:
    """A list of exactly `count` finite numbers."""
    if not (isinstance(value, list) and len(value) == count and all(is_number(v) and math.isfinite(v) for v in value)):
        raise InputError(file, where, f"expected {count} finite numbers", value)
    return [float(v) for v in value]


def integer(value: Any, file: str, where: str, lo: int = 0, hi: int | None = None) -> int:
    """A whole number in [lo, hi]."""
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        span = f"{lo} .. {hi}" if hi is not None else f">= {lo}"
        raise InputError(file, where, f"expected a whole number {span}", value)
    return value


def text(value: Any, file: str, where: str) -> str:
    """A non-empty string."""
    if not isinstance(value, str) or not value:
        raise InputError(file, where, "expected a non-empty string", value)
    return value


def _is_flat(value: Any) -> bool:
    return isinstance(value, list) and all(not isinstance(v, (list, dict)) for v in value)


def _dump(value: Any, indent: int, level: int) -> str:
    """JSON with nested containers indented but flat lists (a waypoint, an id list) on one line."""
    pad = " " * (indent * (level + 1))
    end = " " * (indent * level)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{pad}{json.dumps(str(k))}: {_dump(v, indent, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + end + "}"
    if isinstance(value, list):
        if _is_flat(value):
            return "[" + ", ".join(_dump(v, indent, level + 1) for v in value) + "]"
        if all(_is_flat(v) for v in value):  # a list of points: one point per line
            return "[" + (",\n" + pad).join(_dump(v, indent, level + 1) for v in value) + "]"
        items = [pad + _dump(v, indent, level + 1) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + end + "]"
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"cannot write a non-finite number: {value}")
    return json.dumps(value)


def dumps(value: Any, indent: int = 1) -> str:
    """Compact, diff-friendly JSON text; floats round-trip exactly (Python's shortest repr)."""
    return _dump(value, indent, 0) + "\n"


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Write to a temporary file beside `path`, then rename: a crash leaves the old or the new file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a result file is meant to be shared
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json_atomic(path: str | os.PathLike, value: Any) -> None:
    """Serialise first (a value that cannot be written leaves no file behind), then write atomically."""
    write_bytes_atomic(path, dumps(value).encode("utf-8"))


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """A UTF-8 text file, written atomically (a report, a log)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def save_figure(fig, path: str | os.PathLike, dpi: int = 110) -> None:
    """A matplotlib figure as an image file (its format from the suffix), written atomically."""
    import io

    buffer = io.BytesIO()
    fig.savefig(buffer, dpi=dpi, format=Path(path).suffix.lstrip(".").lower() or "png")
    write_bytes_atomic(path, buffer.getvalue())
