"""The package's one TOML writer: tables of scalars, lists, inline tables, subtables and
arrays of tables (case files, sweep specs, manifests).

Reading uses the standard library's ``tomllib``.  Floats are written with
Python's ``repr``, the shortest decimal string that reads back as the same
float, so a written file reloads bit for bit; keys that are not bare TOML
keys are quoted.
"""

from __future__ import annotations

import math
import re
from typing import Any

_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+\Z")
_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
            "\r": "\\r"}


class Inline(dict):
    """A mapping written as an inline table ``{a = 1, b = 2}`` rather than a subtable."""


def _string(text: str) -> str:
    out = []
    for ch in text:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def key(name: str) -> str:
    """A TOML key: bare when it can be, else a quoted basic string."""
    return name if _BARE_KEY.match(name) else _string(name)


def scalar(value: Any) -> str:
    """A TOML value: bool, int, float, str, list/tuple or :class:`Inline` table."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = repr(value)
        return text if any(ch in text for ch in ".eE") else text + ".0"
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(scalar(v) for v in value) + "]"
    if isinstance(value, Inline):
        return "{" + ", ".join(f"{key(k)} = {scalar(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _array_of_tables(value: Any) -> bool:
    return isinstance(value, (list, tuple)) and bool(value) and \
        all(isinstance(v, dict) and not isinstance(v, Inline) for v in value)


def dumps(document: dict[str, Any], comments: dict[str, str] | None = None,
          header: str = "") -> str:
    """Serialise a mapping {table: {key: value or {key: value}}} to TOML.

    The package's one TOML writer (case files, sweep specs, measured campaigns' manifests).
    ``comments`` maps "table.key" to a comment placed after the value, and "table" to a
    comment after the table's header; ``header`` is written first as ``#`` comment lines.
    ``None`` values are omitted; plain dicts become subtables, :class:`Inline` dicts inline
    tables, and a list of plain dicts an array of tables (``[[table]]``).  A table that
    holds only subtables gets no header line of its own.  A NaN is written ``nan`` and an
    infinity ``inf``, as TOML spells them.

    >>> print(dumps({"run": [{"id": "a", "speed": 10.0}, {"id": "b", "speed": float("nan")}]}))
    [[run]]
    id = "a"
    speed = 10.0
    <BLANKLINE>
    [[run]]
    id = "b"
    speed = nan
    <BLANKLINE>
    """
    comments = comments or {}
    lines: list[str] = [f"# {line}" if line else "#" for line in header.splitlines()]
    if lines:
        lines.append("")

    def note(line: str, path: str) -> str:
        text = comments.get(path)
        return f"{line}  # {text}" if text else line

    def table(path: list[str], body: dict[str, Any], array: bool = False) -> None:
        dotted = ".".join(path)
        name = ".".join(key(p) for p in path)
        nested, arrays, scalars = [], [], []
        for k, value in body.items():
            if value is None:
                continue
            if isinstance(value, dict) and not isinstance(value, Inline):
                nested.append((k, value))
            elif _array_of_tables(value):
                arrays.append((k, value))
            else:
                scalars.append(note(f"{key(k)} = {scalar(value)}", f"{dotted}.{k}"))
        if array or scalars or not (nested or arrays):
            lines.append(note(f"[[{name}]]" if array else f"[{name}]", dotted))
            lines.extend(scalars)
            lines.append("")
        for k, value in nested:
            table(path + [k], value)
        for k, items in arrays:
            for item in items:
                table(path + [k], item, array=True)

    for name, body in document.items():
        if _array_of_tables(body):
            for item in body:
                table([name], item, array=True)
        else:
            table([name], body)
    return "\n".join(lines).rstrip() + "\n"
