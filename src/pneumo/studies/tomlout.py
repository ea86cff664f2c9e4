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
