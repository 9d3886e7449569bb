"""The one error of the scenario package and how it shows a wrong value.

Every check of a scenario raises :class:`ScenarioError` with one message,
``<file>: <field.path>: expected <what>, found <what>``, short whatever the
value's size (a huge string, a list repeated by YAML aliases).
"""
from __future__ import annotations

from typing import Any

__all__ = ["ScenarioError", "Verbatim", "MISSING", "short_repr", "describe_found", "MAX_SHOWN"]

#: Longest ``found`` value and field path shown in a message (characters).
MAX_SHOWN = 60


def short_repr(value: Any, limit: int = MAX_SHOWN, _depth: int = 0) -> str:
    """``repr(value)`` cut to about ``limit`` characters, built piece by piece: a
    value's size (a huge string, a list repeated by YAML aliases) never matters."""
    if isinstance(value, str):
        text = repr(value[:limit])
        return text if len(value) <= limit else text[:-1] + "..." + text[-1]
    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int):
        if value.bit_length() > 3 * limit:  # str() of a huge int is slow (and refused past 4300 digits)
            return f"<a whole number of about {int(value.bit_length() * 0.30103) + 1} digits>"
        text = repr(value)
        return text if len(text) <= limit else text[:limit - 3] + "..."
    if isinstance(value, (list, tuple, dict)):
        return _container_repr(value, limit, _depth)
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _container_repr(value: list | tuple | dict, limit: int, depth: int) -> str:
    if depth >= 4:
        return "[...]" if not isinstance(value, dict) else "{...}"
    items = value.items() if isinstance(value, dict) else value
    opener, closer = ("{", "}") if isinstance(value, dict) else (("[", "]") if isinstance(value, list) else ("(", ")"))
    parts, used = [], 1
    for item in items:
        if used > limit:
            parts.append("...")
            break
        if isinstance(value, dict):
            k, v = item
            piece = f"{short_repr(k, limit, depth + 1)}: {short_repr(v, limit, depth + 1)}"
        else:
            piece = short_repr(item, limit, depth + 1)
        parts.append(piece)
        used += len(piece) + 2
    text = opener + ", ".join(parts) + closer
    return text if len(text) <= limit + 5 else text[:limit] + "..." + closer


def _cut(text: str, limit: int) -> str:
    return text if len(text) <= limit else text[:limit - 3] + "..."


class Verbatim(str):
    """A ``found`` value shown as is (no quotes) in a :class:`ScenarioError` message."""

    def __repr__(self) -> str:
        return str(self)


MISSING = Verbatim("nothing (the field is missing)")


class ScenarioError(ValueError):
    """A scenario file is malformed.  ``str(err)`` is the whole user-facing message:
    ``<file>: <field.path>: expected <what>, found <what>``.  A long field path or
    value is shortened before it is formatted (the message stays a line or two)."""

    def __init__(self, source: str, field_path: str, expected: str, found: Any):
        self.source, self.field_path, self.expected, self.found = source, field_path, expected, found
        shown = _cut(str(found), 16 * MAX_SHOWN) if isinstance(found, Verbatim) else short_repr(found)
        super().__init__(f"{_cut(str(source), 4 * MAX_SHOWN)}: {_cut(field_path, 4 * MAX_SHOWN)}: "
                         f"expected {_cut(expected, 8 * MAX_SHOWN)}, found {shown}")


def describe_found(value: Any) -> Verbatim:
    """Describe a wrong value: its short repr and its YAML type."""
    kinds = {str: "a string", bool: "a boolean", int: "an integer", float: "a number", list: "a list",
             dict: "a mapping", type(None): "null"}
    text = short_repr(value)
    kind = kinds.get(type(value), type(value).__name__)
    hint = ""
    if isinstance(value, str) and len(value) <= 100:
        try:
            float(value)
            hint = "; write numbers unquoted, and exponents with a dot (1.0e3, not 1e3)"
        except ValueError:
            pass
    return Verbatim(f"{text} ({kind}{hint})")
