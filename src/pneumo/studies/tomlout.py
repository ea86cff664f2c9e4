"""Writing a scenario document back to TOML (the standard library reads TOML but does not write it).

Sections and components become ``[tables]``; tables inside a component (a
valve's ``flow``) and arrays of tables (a schedule's ``switch``) are written
inline, as the presets write them.  ``tomllib.loads(dumps(doc)) == doc``.

Examples
--------
>>> import tomllib
>>> doc = {"scenario": {"name": "a"}, "components": {"v": {"flow": {"C": "4 dm^3/(s bar)"}}}}
>>> print(dumps(doc))
[scenario]
name = "a"
<BLANKLINE>
[components.v]
flow = { C = "4 dm^3/(s bar)" }
<BLANKLINE>
>>> tomllib.loads(dumps(doc)) == doc
True
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping
from typing import Any

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(key: str) -> str:
    return key if _BARE.match(key) else json.dumps(key)


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "nan"
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, Mapping):
        inner = ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items())
        return "{ " + inner + " }" if inner else "{}"
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def _table(path: list[str], table: Mapping[str, Any], depth: int, out: list[str]) -> None:
    values = {k: v for k, v in table.items() if not (isinstance(v, Mapping) and depth < 2)}
    tables = {k: v for k, v in table.items() if isinstance(v, Mapping) and depth < 2}
    if values or not tables:
        if path:
            out.append(f"[{'.'.join(_key(p) for p in path)}]")
        for k, v in values.items():
            if isinstance(v, list) and v and all(isinstance(x, list) for x in v):
                out.append(f"{_key(k)} = [")
                out.extend(f"    {_value(x)}," for x in v)
                out.append("]")
            else:
                out.append(f"{_key(k)} = {_value(v)}")
        out.append("")
    for k, v in tables.items():
        _table([*path, k], v, depth + 1, out)


def dumps(doc: Mapping[str, Any], header: str = "") -> str:
    """The scenario document ``doc`` as TOML text, after ``header`` comment lines."""
    out: list[str] = [f"# {line}".rstrip() for line in header.splitlines()]
    if out:
        out.append("")
    _table([], doc, 0, out)
    return "\n".join(out).rstrip("\n") + "\n"


_HEADER = re.compile(r"^\s*\[([^\[\]]+)\]\s*(?:#.*)?$")


def _header_name(line: str) -> str | None:
    """The table a ``[a.b]`` header line opens (spaces removed), or None for any other line."""
    match = _HEADER.match(line)
    return None if match is None else match.group(1).replace(" ", "")


def set_in_table(text: str, table: str, values: Mapping[str, Any], comment: str = "",
                 marker: str = "") -> str:
    """``text`` (a TOML file) with ``values`` set in ``[table]``, every other line kept.

    Keys the table has get their line replaced; the others are added after its
    last line.  A table the file lacks is added after its parent table's lines
    (after the last line when the parent is missing too).  ``comment`` lines go
    just above the table's header; a comment block written earlier between
    ``# >>> marker`` and ``# <<< marker`` is removed first.  Values must be on
    one line each.  A table not written as a ``[table]`` header of its own (an
    inline table, dotted keys under its parent) gives a wrong file: read the
    result back and compare it with what was meant.

    >>> text = "[a]\\nx = 1\\n\\n[a.b]\\n# the gain\\nk = 2\\n\\n[c]\\ny = 3\\n"
    >>> print(set_in_table(text, "a.b", {"k": 5, "m": "1 ms"}, "tuned", "t"))
    [a]
    x = 1
    <BLANKLINE>
    # >>> t
    # tuned
    # <<< t
    [a.b]
    # the gain
    k = 5
    m = "1 ms"
    <BLANKLINE>
    [c]
    y = 3
    <BLANKLINE>
    """
    lines = text.splitlines()
    if marker:
        begin, end = f"# >>> {marker}", f"# <<< {marker}"
        starts = [i for i, line in enumerate(lines) if line.strip() == begin]
        ends = [i for i, line in enumerate(lines) if line.strip() == end]
        if starts and ends and starts[0] < ends[0]:
            del lines[starts[0]:ends[0] + 1]
    block = [f"# {line}".rstrip() for line in comment.splitlines()]
    if marker and block:
        block = [f"# >>> {marker}", *block, f"# <<< {marker}"]
    headers = [i for i, line in enumerate(lines) if _header_name(line) is not None]
    here = [i for i in headers if _header_name(lines[i]) == table]
    body = [f"{_key(k)} = {_value(v)}" for k, v in values.items()]
    if here:
        start = here[0]
        stop = next((i for i in headers if i > start), len(lines))
        assigned = re.compile(r"^\s*(" + "|".join(re.escape(k) for k in values) + r")\s*=")
        last = start
        todo = dict(zip(values, body, strict=True))
        for i in range(start + 1, stop):
            match = assigned.match(lines[i]) if values else None
            if match and match.group(1) in todo:
                lines[i] = todo.pop(match.group(1))
            if lines[i].strip() and not lines[i].lstrip().startswith("#"):
                last = i
        lines[last + 1:last + 1] = list(todo.values())
        lines[start:start] = block
    else:
        parent = table.rpartition(".")[0]
        top = [i for i in headers if _header_name(lines[i]) == parent]
        stop = len(lines)
        if top:
            stop = next((i for i in headers if i > top[0]), len(lines))
        while stop > 0 and not lines[stop - 1].strip():
            stop -= 1
        lines[stop:stop] = ["", *block, f"[{table}]", *body]
    return "\n".join(lines).rstrip("\n") + "\n"
