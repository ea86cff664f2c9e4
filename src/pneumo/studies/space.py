"""The design space of a study: ``--vary`` options read into variables, and designs built from them.

A variable is one scenario key (as ``--set`` takes it) with either a range
``START:STOP[:N]`` or a list ``a,b,c`` of values; numbers may carry units
(``32mm:100mm:8``, ``5:7:3 bar abs``, ``32,50,63 mm``).  A design is a list of
points, each giving every variable a value; three kinds are built:

* ``grid``: the cartesian product of every variable's values (first variable
  slowest);
* ``lhs``: a Latin hypercube of ``n`` points (scipy's ``qmc.LatinHypercube``),
  one point in each of ``n`` equal strata of every range, list values taken
  in equal shares;
* ``random``: ``n`` independent uniform points.

Examples
--------
>>> doc = {"components": {"cylinder": {"type": "cylinder", "bore": "80 mm"}}}
>>> v = parse_vary("cylinder.bore=32mm:100mm:3", doc)
>>> v.key, v.values, v.unit
('components.cylinder.bore', ('32 mm', '66 mm', '100 mm'), 'mm')
>>> [round(x, 3) for x in v.si]
[0.032, 0.066, 0.1]
>>> [p["components.cylinder.bore"] for p in grid([v])]
['32 mm', '66 mm', '100 mm']
"""

from __future__ import annotations

import itertools
import math
import re
import tomllib
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from pneumo.budget import MAX_DESIGNS, check_designs
from pneumo.errors import InputError
from pneumo.io.scenario import SECTIONS
from pneumo.physics.constants import P_ANR
from pneumo.units import DIMENSIONS, UnitError, parse_quantity

_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*(.*?)\s*$")
_FORMS = ("KEY=START:STOP:N (N values from START to STOP, e.g. cylinder.bore=32mm:100mm:8), "
          "KEY=a,b,c (a list) or KEY=VALUE; KEY1,KEY2=... sets several keys alike")

#: one value of a variable: what goes into the scenario document
Value = float | int | str | bool


@dataclass(frozen=True)
class Display:
    """How a variable's SI value is shown: ``(si - offset) / factor`` in ``unit``."""

    unit: str
    factor: float = 1.0
    offset: float = 0.0

    def __call__(self, si: float) -> float:
        """The SI value ``si`` in the display unit."""
        return (si - self.offset) / self.factor


@dataclass(frozen=True)
class Variable:
    """One varied scenario key.

    Attributes
    ----------
    key : str
        Full dotted key, e.g. ``components.cylinder.bore``.
    text : str
        The ``--vary`` option as written.
    values : tuple
        The values of a grid, as they go into the scenario document.
    si : tuple
        The same values in SI (strings stay strings): the table's column.
    lo, hi : float or None
        The ends of a range, in ``unit``; ``None`` for a list.
    unit : str
        Unit the values were written in (``""`` for bare numbers or words).
    display : Display
        How the column is shown on plots.
    also : tuple of str
        Keys set to the same value (``supply.p,cylinder.pB0=5,6,7 bar abs``);
        the table's column is named after :attr:`key`.
    """

    key: str
    text: str
    values: tuple[Value, ...]
    si: tuple[float | str, ...]
    lo: float | None
    hi: float | None
    unit: str
    display: Display
    also: tuple[str, ...] = ()

    @property
    def keys(self) -> tuple[str, ...]:
        """Every key this variable sets: :attr:`key`, then the keys linked to it."""
        return (self.key, *self.also)

    def assign(self, point: dict[str, Value], value: Value) -> None:
        """Set ``value`` at every key of this variable in the design ``point``."""
        for k in self.keys:
            point[k] = value

    @property
    def is_range(self) -> bool:
        """True for ``START:STOP`` (continuous), False for a list."""
        return self.lo is not None

    def at(self, u: float) -> tuple[Value, float | str]:
        """The value at fraction ``u`` in [0, 1) of the range or of the list: (document, SI)."""
        if self.lo is not None and self.hi is not None:
            number = self.lo + u * (self.hi - self.lo)
            return self.value_at(number)
        i = min(int(u * len(self.values)), len(self.values) - 1)
        return self.values[i], self.si[i]

    def value_at(self, number: float) -> tuple[Value, float]:
        """The value ``number`` (in :attr:`unit`) as it goes into the document, and in SI."""
        if not self.unit:
            return number, number
        return _with_unit(number, self.unit), self.display.factor * number + self.display.offset


def _with_unit(number: float, unit: str) -> str:
    text = repr(float(number))
    return f"{text.removesuffix('.0')} {unit}"


def resolve_key(key: str, doc: Mapping[str, Any], option: str, item: str) -> str:
    """The full dotted key: ``cylinder.bore`` names ``components.cylinder.bore``."""
    parts = key.split(".")
    if not key or any(not p for p in parts):
        raise InputError(option, item, "a dotted KEY such as components.cylinder.bore")
    if parts[0] in SECTIONS:
        return key
    components = doc.get("components", {})
    if isinstance(components, dict) and parts[0] in components:
        return "components." + key
    names = ", ".join(components) if isinstance(components, dict) else ""
    raise InputError(option, item, f"a KEY starting with a section ({', '.join(SECTIONS)}) or a "
                     f"component ({names})")


def _scalar(text: str) -> Value:
    """A value as ``--set`` reads it: TOML when it is TOML, else the plain string."""
    try:
        value = tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text
    if isinstance(value, bool | int | float | str):
        return value
    return text


def _p_ambient(doc: Mapping[str, Any]) -> float:
    ambient = doc.get("ambient", {})
    raw = ambient.get("p") if isinstance(ambient, dict) else None
    if raw is None:
        return P_ANR
    try:
        return parse_quantity(raw, "pressure", p_ambient=P_ANR)
    except (UnitError, TypeError):
        return P_ANR


def _display(unit: str, p_amb: float) -> Display | None:
    """Factor and offset of ``unit`` from the first dimension that accepts it; None if none does."""
    if not unit:
        return Display("")
    for dim in DIMENSIONS:
        try:
            zero = parse_quantity(f"0 {unit}", dim, p_ambient=p_amb)
            one = parse_quantity(f"1 {unit}", dim, p_ambient=p_amb)
        except (UnitError, ValueError):
            continue
        if one != zero:
            return Display(unit, one - zero, zero)
    return None


def _split_number(text: str, option: str, item: str, what: str) -> tuple[float, str]:
    match = _NUMBER.match(text)
    if not match:
        raise InputError(option, item, f"{what} must be a number with an optional unit; "
                         f"allowed: {_FORMS}")
    return float(match.group(1)), match.group(2)


def _common_unit(units: Iterable[str], option: str, item: str) -> str:
    given = sorted({u for u in units if u})
    if len(given) > 1:
        raise InputError(option, item, "one unit for the whole range; got " + ", ".join(given))
    return given[0] if given else ""


def _parse_range(text: str, option: str, item: str, p_amb: float, need_n: bool,
                 max_designs: int = MAX_DESIGNS
                 ) -> tuple[tuple[Value, ...], float, float, str, Display]:
    parts = text.split(":")
    if len(parts) not in (2, 3):
        raise InputError(option, item, f"START:STOP:N; allowed: {_FORMS}")
    start, u0 = _split_number(parts[0], option, item, "START")
    stop, u1 = _split_number(parts[1], option, item, "STOP")
    n = 0
    un = ""
    if len(parts) == 3:
        match = re.match(r"^\s*([+-]?\d+)\s*(.*?)\s*$", parts[2])
        if not match:
            raise InputError(option, item, "N (the number of values) must be a whole number >= 1")
        n, un = int(match.group(1)), match.group(2)
        if n < 1:
            raise InputError(option, item, "N (the number of values) must be a whole number >= 1")
        check_designs(n, option, item, "the N values of one range", max_designs, "N")
    elif need_n:
        raise InputError(option, item, "START:STOP:N: give N, the number of values, for a grid")
    unit = _common_unit((u0, u1, un), option, item)
    display = _display(unit, p_amb)
    if display is None:
        raise InputError(option, item, f"'{unit}' is not a unit pneumo knows (e.g. mm, bar abs, "
                         "bar gauge, dm^3/(s bar), kg, N, ms)")
    if not (math.isfinite(start) and math.isfinite(stop)):
        raise InputError(option, item, "finite START and STOP")
    if n > 1 and start == stop:
        raise InputError(option, item, "STOP different from START when N > 1")
    if n == 1:
        numbers = [start]
    else:
        numbers = [start + (stop - start) * i / (n - 1) for i in range(n)]
        if numbers:
            numbers[-1] = stop
    values: tuple[Value, ...] = tuple(_with_unit(x, unit) if unit else x for x in numbers)
    return values, start, stop, unit, display


def _unit_of(value: Value) -> str:
    match = _NUMBER.match(value) if isinstance(value, str) else None
    return match.group(2) if match else ""


def _column_value(value: Value, p_amb: float) -> float | str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, int | float):
        return float(value)
    number = _NUMBER.match(value)
    if number:
        display = _display(number.group(2), p_amb)
        if display is not None:
            return display.factor * float(number.group(1)) + display.offset
    return value


def parse_vary(item: str, doc: Mapping[str, Any], option: str = "--vary",
               need_n: bool = True, max_designs: int = MAX_DESIGNS) -> Variable:
    """Read one ``KEY=SPEC`` option against the scenario document ``doc``.

    Parameters
    ----------
    item : str
        The option, e.g. ``"components.cylinder.bore=32mm:100mm:8"``.
    doc : dict
        The scenario document (to resolve short keys and the ambient pressure).
    option : str
        The option's name, for error messages.
    need_n : bool
        Whether a range must say how many values (grid designs) or may be
        ``START:STOP`` (sampled designs, optimisation).
    max_designs : int
        The most values a range may have (``--max-designs``).

    Returns
    -------
    Variable
    """
    if "=" not in item:
        raise InputError(option, item, _FORMS)
    raw_key, _, text = item.partition("=")
    keys = [resolve_key(k.strip(), doc, option, item) for k in raw_key.split(",")]
    key, also = keys[0], tuple(keys[1:])
    text = text.strip()
    if not text:
        raise InputError(option, item, _FORMS)
    p_amb = _p_ambient(doc)
    if ":" in text:
        values, lo, hi, unit, display = _parse_range(text, option, item, p_amb, need_n,
                                                       max_designs)
        si = tuple(_column_value(v, p_amb) for v in values)
        return Variable(key, item, values, si, lo, hi, unit, display, also)
    pieces = [p.strip() for p in text.split(",")]
    if any(not p for p in pieces):
        raise InputError(option, item, f"a list without empty items; allowed: {_FORMS}")
    # '32,50,63 mm': a unit on the last item only applies to every item
    last = _NUMBER.match(pieces[-1])
    unit = last.group(2) if last else ""
    if (unit and len(pieces) > 1 and
            all((m := _NUMBER.match(p)) is not None and not m.group(2) for p in pieces[:-1])):
        pieces = [f"{p} {unit}" for p in pieces[:-1]] + [pieces[-1]]
    values = tuple(_scalar(p) for p in pieces)
    si = tuple(_column_value(v, p_amb) for v in values)
    units = {_unit_of(v) for v in values}
    shown = units.pop() if len(units) == 1 else ""
    display = _display(shown, p_amb) or Display("")
    if len(set(map(repr, values))) != len(values):
        raise InputError(option, item, "a list of distinct values")
    return Variable(key, item, values, si, None, None, shown, display, also)


def parse_space(items: Sequence[str], doc: Mapping[str, Any], option: str = "--vary",
                need_n: bool = True, max_designs: int = MAX_DESIGNS) -> list[Variable]:
    """Read every ``--vary`` option; a key varied twice is an error, and so is a range of
    more than ``max_designs`` values."""
    if not items:
        raise InputError(option, None, f"give at least one {option} {_FORMS}")
    out = [parse_vary(item, doc, option, need_n, max_designs) for item in items]
    seen: dict[str, str] = {}
    for v in out:
        for k in v.keys:
            if k in seen:
                raise InputError(option, v.text, f"{k} is already varied by '{seen[k]}'")
            seen[k] = v.text
    return out


#: a design point: the document value of every varied key
Point = dict[str, Value]


def grid_size(variables: Sequence[Variable]) -> int:
    """The number of points of :func:`grid`: the product of the variables' counts."""
    return math.prod(len(v.values) for v in variables)


def check_grid(variables: Sequence[Variable], max_designs: int = MAX_DESIGNS,
               option: str = "--vary") -> None:
    """Refuse, before it is built, a grid of more than ``max_designs`` points."""
    count = grid_size(variables)
    counts = " x ".join(str(len(v.values)) for v in variables)
    check_designs(count, option, " ".join(v.text for v in variables),
                  f"the grid of the {option} values, {counts}", max_designs,
                  "the values' counts N")


def grid(variables: Sequence[Variable]) -> list[Point]:
    """Every combination of the variables' values, the first variable slowest."""
    points = []
    for combo in itertools.product(*(v.values for v in variables)):
        point: Point = {}
        for v, value in zip(variables, combo, strict=True):
            v.assign(point, value)
        points.append(point)
    return points


def grid_columns(variables: Sequence[Variable]) -> list[dict[str, float | str]]:
    """The SI column values of :func:`grid`, point for point."""
    keys = [v.key for v in variables]
    return [dict(zip(keys, combo, strict=True))
            for combo in itertools.product(*(v.si for v in variables))]


def unit_samples(kind: str, n: int, d: int, seed: int | None) -> list[list[float]]:
    """``n`` points in the unit cube of dimension ``d``: ``lhs`` or ``random``."""
    import numpy as np

    if kind == "lhs":
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=d, seed=np.random.default_rng(seed)).random(n)
    else:
        u = np.random.default_rng(seed).random((n, d))
    return [[float(x) for x in row] for row in u]


def sampled(variables: Sequence[Variable], kind: str, n: int, seed: int | None
            ) -> tuple[list[Point], list[dict[str, float | str]]]:
    """``n`` points of a Latin hypercube (``kind="lhs"``) or uniform random (``"random"``).

    Returns the document values and the SI column values, point for point.
    """
    if n < 1:
        raise InputError(f"--{kind}", n, "a number of designs >= 1")
    points: list[Point] = []
    columns: list[dict[str, float | str]] = []
    for row in unit_samples(kind, n, len(variables), seed):
        point: Point = {}
        column: dict[str, float | str] = {}
        for v, u in zip(variables, row, strict=True):
            value, column[v.key] = v.at(u)
            v.assign(point, value)
        points.append(point)
        columns.append(column)
    return points, columns


def build_design(variables: Sequence[Variable], kind: str = "grid", n: int | None = None,
                 seed: int | None = None, max_designs: int = MAX_DESIGNS
                 ) -> tuple[list[Point], list[dict[str, float | str]]]:
    """The points of a design of ``kind`` (``grid``, ``lhs``, ``random``) and their SI columns;
    a design of more than ``max_designs`` points is refused before it is built."""
    if kind == "grid":
        check_grid(variables, max_designs)
        return grid(variables), grid_columns(variables)
    if kind not in ("lhs", "random"):
        raise InputError("design", kind, "grid, lhs or random")
    if n is None:
        raise InputError(f"--{kind}", None, "give the number of designs, e.g. --lhs 200")
    check_designs(n, f"--{kind}", n, f"the --{kind} points", max_designs, f"--{kind}")
    return sampled(variables, kind, n, seed)
