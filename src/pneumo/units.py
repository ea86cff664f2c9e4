"""Quantities with units, parsed once at the edge and turned into SI floats.

Scenario files and ``--set`` options give physical quantities as strings such
as ``"80 mm"``, ``"20 degC"`` or ``"4 dm^3/(s bar)"``. :func:`parse_quantity`
turns them into plain SI floats (m, m^2, m^3, kg, N, s, K, Pa, ...), so that
nothing inside pneumo ever handles units. A number (``int`` or ``float``) is
taken as already SI.

Pressures are the one trap: a pressure must say whether it is absolute
(``"7 bar abs"``, ``"7 bara"``, ``"7 bar(a)"``) or gauge (``"6 bar gauge"``,
``"6 barg"``, ``"6 bar(g)"``). A gauge pressure is made absolute by adding the
ambient pressure. Pressure *differences* (a cracking pressure, a pressure drop)
use the dimension ``"pressure_difference"``, which takes pressure units
without abs/gauge and bare numbers in Pa.

Bad input raises :class:`UnitError`, whose message is one line that says what
is allowed; the caller adds the file, the key and the value.

:func:`to_unit` and :func:`format_quantity` go the other way, for display.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Mapping
from types import MappingProxyType

__all__ = [
    "DIMENSIONS",
    "OFFSETS",
    "UnitError",
    "format_quantity",
    "parse_quantity",
    "to_unit",
]


class UnitError(ValueError):
    """A quantity that cannot be read; the message says what is allowed.

    The message is a single line and never repeats the offending value or
    key: the caller knows both and adds them (with the file name).
    """


# --------------------------------------------------------------------------- tables

_PSI = 4.4482216152605 / 0.0254**2  # lbf / in^2 = 6894.757293168361 Pa

_PRESSURE_UNITS: dict[str, float] = {
    "Pa": 1.0,
    "kPa": 1e3,
    "MPa": 1e6,
    "bar": 1e5,
    "mbar": 1e2,
    "psi": _PSI,
    "atm": 101325.0,
}

_CELSIUS = 273.15

_INCH = 0.0254
_FOOT = 0.3048
_LBF = 4.4482216152605  # pound-force [N] (0.45359237 kg x 9.80665 m/s^2)
#: one standard cubic foot per minute as a volume flow ANR: 1 ft^3/min at 14.696 psia
#: and 60 degF (the SCFM of ANSI/NFPA and US catalogues) taken to ISO 8778's 100 kPa
#: and 20 degC by p V / T [m^3/s ANR]
_SCFM = _FOOT**3 / 60.0 * (101325.0 / 1.0e5) * (293.15 / (273.15 + (60.0 - 32.0) / 1.8))

_TABLES: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "um": 1e-6, "km": 1e3, "in": _INCH,
               "ft": _FOOT},
    "area": {"m^2": 1.0, "m2": 1.0, "mm^2": 1e-6, "mm2": 1e-6, "cm^2": 1e-4, "cm2": 1e-4,
             "in^2": _INCH**2, "in2": _INCH**2},
    "volume": {
        "m^3": 1.0,
        "m3": 1.0,
        "L": 1e-3,
        "l": 1e-3,
        "dm^3": 1e-3,
        "dm3": 1e-3,
        "cm^3": 1e-6,
        "cm3": 1e-6,
        "mL": 1e-6,
        "ml": 1e-6,
        "mm^3": 1e-9,
        "mm3": 1e-9,
        "in^3": _INCH**3,
        "in3": _INCH**3,
        "ft^3": _FOOT**3,
        "ft3": _FOOT**3,
    },
    "mass": {"kg": 1.0, "g": 1e-3, "t": 1e3, "lb": 0.45359237},
    "force": {"N": 1.0, "kN": 1e3, "mN": 1e-3, "daN": 10.0, "lbf": _LBF},
    "time": {"s": 1.0, "ms": 1e-3, "us": 1e-6, "min": 60.0, "h": 3600.0},
    "temperature": {"K": 1.0, "degC": 1.0, "°C": 1.0, "C": 1.0},
    "pressure": _PRESSURE_UNITS,
    "pressure_difference": _PRESSURE_UNITS,
    "conductance": {
        "m^3/(s Pa)": 1.0,
        "m3/(s Pa)": 1.0,
        "dm^3/(s bar)": 1e-8,
        "dm3/(s bar)": 1e-8,
        "l/(s bar)": 1e-8,
        "L/(s bar)": 1e-8,
    },
    "ratio": {"%": 1e-2},
    "velocity": {"m/s": 1.0, "mm/s": 1e-3},
    "viscous": {"N s/m": 1.0, "N*s/m": 1.0, "Ns/m": 1.0, "N/(m/s)": 1.0},
    "stiffness": {"N/m": 1.0, "N/mm": 1e3, "kN/m": 1e3},
    # a controller's integral gain on a position error: force per length per time
    "stiffness_rate": {"N/(m s)": 1.0, "N/(mm s)": 1e3},
    # how fast a force is ramped: a controller's break-away ramp
    "force_rate": {"N/s": 1.0, "kN/s": 1e3, "N/ms": 1e3},
    "acceleration": {"m/s^2": 1.0, "m/s2": 1.0, "mm/s^2": 1e-3, "mm/s2": 1e-3},
    # a controller's gains onto a command or a duty (no unit) from a position error, its
    # integral and its rate; from a force and a pressure
    "per_length": {"1/m": 1.0, "1/mm": 1e3, "1/cm": 1e2, "1/in": 1.0 / _INCH},
    "per_length_time": {"1/(m s)": 1.0, "1/(mm s)": 1e3},
    "time_per_length": {"s/m": 1.0, "s/mm": 1e3, "ms/mm": 1.0},
    "per_force": {"1/N": 1.0, "1/kN": 1e-3},
    "per_pressure": {"1/Pa": 1.0, "1/bar": 1e-5, "1/kPa": 1e-3},
    # a count or a flag: a bare number, no unit
    "count": {},
    "heat_conductance": {"W/K": 1.0},
    "density": {"kg/m^3": 1.0, "kg/m3": 1.0, "g/L": 1.0},
    "gas_constant": {"J/(kg K)": 1.0, "J/kg/K": 1.0},
    "mass_flow": {"kg/s": 1.0, "g/s": 1e-3},
    "flow_gain": {"kg/(s Pa)": 1.0, "g/(s bar)": 1e-8, "kg/(s bar)": 1e-5},
    "frequency": {"Hz": 1.0, "1/s": 1.0},
    "energy": {"J": 1.0, "kJ": 1e3, "ft lbf": _FOOT * _LBF},
    # volume flow of air as volume ANR (ISO 8778: 100 kPa, 20 degC, what "l/min (ANR)"
    # and a standard nominal flow Qn mean) per time
    "standard_flow": {
        "m^3/s": 1.0,
        "m3/s": 1.0,
        "l/min": 1e-3 / 60.0,
        "L/min": 1e-3 / 60.0,
        "l/min ANR": 1e-3 / 60.0,
        "L/min ANR": 1e-3 / 60.0,
        "l/min(ANR)": 1e-3 / 60.0,
        "L/min(ANR)": 1e-3 / 60.0,
        "l/s": 1e-3,
        "L/s": 1e-3,
        "dm^3/s": 1e-3,
        "dm3/s": 1e-3,
        "m^3/h": 1.0 / 3600.0,
        "m3/h": 1.0 / 3600.0,
        "m^3/min": 1.0 / 60.0,
        "m3/min": 1.0 / 60.0,
        "SCFM": _SCFM,
        "scfm": _SCFM,
    },
}

# the US datasheets' spellings of dimensions listed above without them
_TABLES["velocity"].update({"in/s": _INCH, "ft/s": _FOOT})
_TABLES["stiffness"].update({"lbf/in": _LBF / _INCH})

DIMENSIONS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {dim: MappingProxyType(dict(units)) for dim, units in _TABLES.items()}
)
"""Supported dimensions: for each, the accepted unit spellings and their SI factors.

A number ``x`` in unit ``u`` is ``x * DIMENSIONS[dim][u] + OFFSETS[dim].get(u, 0)``
in SI. Besides these spellings, spaces around ``/``, ``*``, ``^`` and inside
parentheses are free, ``*`` or ``·`` may stand for a space, ``µ`` for ``u`` and
``²``/``³`` for ``^2``/``^3``. ``"pressure"`` additionally needs abs or gauge.
"""

OFFSETS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {"temperature": MappingProxyType({"degC": _CELSIUS, "°C": _CELSIUS, "C": _CELSIUS})}
)
"""SI offsets added after the factor (only degrees Celsius have one)."""

_NAMES: dict[str, str] = {
    "length": "a length",
    "area": "an area",
    "volume": "a volume",
    "mass": "a mass",
    "force": "a force",
    "time": "a time",
    "temperature": "a temperature",
    "pressure": "a pressure",
    "pressure_difference": "a pressure difference",
    "conductance": "a sonic conductance",
    "ratio": "a ratio",
    "velocity": "a velocity",
    "viscous": "a viscous damping coefficient",
    "stiffness": "a stiffness",
    "stiffness_rate": "a stiffness per time (force per length per time)",
    "force_rate": "a force per time",
    "acceleration": "an acceleration",
    "per_length": "a gain per length",
    "per_length_time": "a gain per length per time",
    "time_per_length": "a gain per speed (time per length)",
    "per_force": "a gain per force",
    "per_pressure": "a gain per pressure",
    "count": "a plain number",
    "heat_conductance": "a heat conductance",
    "density": "a density",
    "gas_constant": "a specific gas constant",
    "mass_flow": "a mass flow",
    "flow_gain": "a flow gain (mass flow per pressure difference)",
    "frequency": "a frequency",
    "energy": "an energy",
    "standard_flow": "a volume flow of air ANR (l/min at 1 bar abs, 20 degC)",
}

_EXAMPLES: dict[str, str] = {
    "length": "'80 mm'",
    "area": "'2 cm^2'",
    "volume": "'0.5 L'",
    "mass": "'1.2 kg'",
    "force": "'500 N'",
    "time": "'20 ms'",
    "temperature": "'20 degC'",
    "pressure": "'7 bar abs' or '6 bar gauge'",
    "pressure_difference": "'0.3 bar'",
    "conductance": "'4 dm^3/(s bar)'",
    "ratio": "'0.5' or '50 %'",
    "velocity": "'0.5 m/s'",
    "viscous": "'50 N s/m'",
    "stiffness": "'2 N/mm'",
    "stiffness_rate": "'500 N/(mm s)'",
    "force_rate": "'500 N/s'",
    "acceleration": "'8 m/s^2'",
    "per_length": "'2 1/mm'",
    "per_length_time": "'50 1/(m s)'",
    "time_per_length": "'0.5 s/m'",
    "per_force": "'0.001 1/N'",
    "per_pressure": "'0.2 1/bar'",
    "count": "'3'",
    "heat_conductance": "'0.5 W/K'",
    "density": "'1.2 kg/m^3'",
    "gas_constant": "'287 J/(kg K)'",
    "mass_flow": "'2 g/s'",
    "flow_gain": "'20 g/(s bar)'",
    "frequency": "'10 Hz'",
    "energy": "'3 J'",
    "standard_flow": "'780 l/min' or '27 SCFM'",
}

_PRESSURES = ("pressure", "pressure_difference")
_ABS_WORDS = frozenset({"a", "abs", "absolute"})
_GAUGE_WORDS = frozenset({"g", "gauge", "gage"})

_NEED_ABS_OR_GAUGE = "a pressure must say absolute or gauge, e.g. '7 bar abs' or '6 bar gauge'"

# ------------------------------------------------------------------- normalisation

_VARIANTS = str.maketrans(
    {
        "µ": "u",  # micro sign
        "μ": "u",  # Greek mu
        "·": "*",
        "⋅": "*",
        "×": "*",
        "²": "^2",
        "³": "^3",
        "º": "°",
        "℃": "°C",
    }
)
_TIGHT = re.compile(r"\s*([/^()])\s*")
_PRODUCT = re.compile(r"\s*\*\s*|\s+")
_QUANTITY = re.compile(
    r"\s*(?P<number>[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)(?P<unit>.*?)\s*",
    re.DOTALL,
)
_QUALIFIED = re.compile(r"(?P<base>.+?)(?:\((?P<paren>[A-Za-z]+)\)| (?P<word>[A-Za-z]+))")


def dimension_named(text: str) -> str | None:
    """The dimension ``text`` names: a key of :data:`DIMENSIONS`, or its SI unit (``"1/m"``
    is ``per_length``, ``"N/m"`` ``stiffness``); None if it names none.

    >>> dimension_named("length"), dimension_named("1/m"), dimension_named("N s/m")
    ('length', 'per_length', 'viscous')
    """
    if text in DIMENSIONS:
        return text
    key = _canonical(text)
    found = [dim for dim in _OWNERS.get(key, []) if _LOOKUP[dim][key] == (1.0, 0.0)
             and dim != "pressure_difference"]
    return found[0] if len(found) == 1 else None


def si_unit_of(unit: str) -> str | None:
    """The SI unit a value written in ``unit`` is stored in: ``"m"`` for ``"mm"``, ``"Pa
    abs"`` for ``"bar gauge"`` (a gauge pressure is made absolute), ``"-"`` for ``"%"``;
    None for no unit or an unknown one.

    >>> si_unit_of("mm"), si_unit_of("bar gauge"), si_unit_of("dm^3/(s bar)"), si_unit_of("")
    ('m', 'Pa abs', 'm^3/(s Pa)', None)
    """
    key = _canonical(unit) if unit else ""
    if not key:
        return None
    _, qualifier = _split_qualifier(key)
    if qualifier is not None:
        return "Pa abs"
    dims = [d for d in _OWNERS.get(key, []) if d != "pressure_difference"]
    if not dims:
        return None
    return "Pa" if dims[0] == "pressure" else si_unit(dims[0])


def si_unit(dimension: str) -> str:
    """The SI unit of a dimension as :mod:`pneumo.units` spells it (``-`` for a ratio).

    >>> si_unit("length"), si_unit("pressure"), si_unit("ratio")
    ('m', 'Pa', '-')
    """
    for unit, factor in DIMENSIONS.get(dimension, {}).items():
        if factor == 1.0:
            return unit
    return "-"


def _canonical(unit: str) -> str:
    """Return ``unit`` with the tolerated variations (spaces, ``*``, µ, ²) removed."""
    text = unit.translate(_VARIANTS).strip()
    text = _TIGHT.sub(r"\1", text)
    return _PRODUCT.sub(" ", text)


def _build_lookup() -> dict[str, dict[str, tuple[float, float]]]:
    lookup: dict[str, dict[str, tuple[float, float]]] = {}
    for dim, units in _TABLES.items():
        offsets = OFFSETS.get(dim, {})
        entries: dict[str, tuple[float, float]] = {}
        for spelling, factor in units.items():
            entry = (factor, offsets.get(spelling, 0.0))
            key = _canonical(spelling)
            if entries.setdefault(key, entry) != entry:  # pragma: no cover - table bug
                raise RuntimeError(f"conflicting spellings of {key!r} for {dim}")
        lookup[dim] = entries
    return lookup


_LOOKUP = _build_lookup()


def _build_owners() -> dict[str, list[str]]:
    owners: dict[str, list[str]] = {}
    for dim, entries in _LOOKUP.items():
        for key in entries:
            owners.setdefault(key, []).append(dim)
    return owners


_OWNERS = _build_owners()


# ------------------------------------------------------------------------ helpers


def _entries(dimension: str) -> dict[str, tuple[float, float]]:
    """Return the canonical unit table of ``dimension``; a bad name is a programming error."""
    try:
        return _LOOKUP[dimension]
    except (KeyError, TypeError):
        known = ", ".join(_LOOKUP)
        raise ValueError(f"unknown dimension {dimension!r}; use one of {known}") from None


def _allowed(dimension: str) -> str:
    """Say which units ``dimension`` accepts, for error messages."""
    units = ", ".join(_TABLES[dimension])
    if dimension == "ratio":
        return f"a bare number or {units}"
    if not units:
        return "a bare number, without a unit"
    if dimension == "pressure":
        return f"one of {units}, followed by abs or gauge (e.g. '7 bar abs')"
    return f"one of {units}"


def _split_qualifier(unit: str) -> tuple[str, str | None]:
    """Split a canonical pressure unit into the unit and ``"abs"``, ``"gauge"`` or None."""
    known = _LOOKUP["pressure"]
    if unit in known:
        return unit, None
    match = _QUALIFIED.fullmatch(unit)
    if match is not None and match["base"] in known:
        word = (match["paren"] or match["word"]).lower()
        if word in _ABS_WORDS:
            return match["base"], "abs"
        if word in _GAUGE_WORDS:
            return match["base"], "gauge"
    if unit[-1:] in ("a", "g") and unit[:-1] in known:  # "bara", "psig", "kPag"
        return unit[:-1], "abs" if unit.endswith("a") else "gauge"
    return unit, None


def _unknown_unit(unit: str, dimension: str) -> UnitError:
    """Build the error for a unit that ``dimension`` does not accept."""
    key = _canonical(unit)
    owners = _OWNERS.get(key) or _OWNERS.get(_split_qualifier(key)[0], [])
    others = [d for d in owners if d != dimension and not {d, dimension} <= set(_PRESSURES)]
    shown = unit.strip()
    if others:
        return UnitError(
            f"unit '{shown}' is for {_NAMES[others[0]]}, not {_NAMES[dimension]}; "
            f"use {_allowed(dimension)}"
        )
    return UnitError(f"unknown unit '{shown}' for {_NAMES[dimension]}; use {_allowed(dimension)}")


def _finite(number: float, dimension: str) -> float:
    """Return ``number`` if it is finite, else raise :class:`UnitError`."""
    if not math.isfinite(number):
        raise UnitError(f"expected a finite number, such as {_EXAMPLES[dimension]}")
    return number


def _bare(number: float, dimension: str) -> float:
    """Interpret a number without a unit as SI (kelvin, Pa, 1, ...)."""
    _finite(number, dimension)
    if dimension == "pressure":
        raise UnitError(_NEED_ABS_OR_GAUGE)
    if dimension == "temperature":
        _above_absolute_zero(number)
    return number


def _above_absolute_zero(kelvin: float) -> None:
    if not kelvin > 0.0:
        raise UnitError("a temperature must be above absolute zero (0 K, -273.15 degC)")


# --------------------------------------------------------------------------- API


def parse_quantity(
    value: str | float,
    dimension: str,
    *,
    p_ambient: float | None = None,
) -> float:
    """Convert a quantity as the user wrote it to an SI float.

    Parameters
    ----------
    value : str or float
        A number, taken as already SI (kelvin for a temperature; not allowed
        for an absolute/gauge ``"pressure"``), or a string ``"<number> <unit>"``
        such as ``"80 mm"``, ``"80mm"``, ``"7e5 Pa abs"`` or ``"4 dm^3/(s bar)"``.
        A string holding only a number is treated like the number.
    dimension : str
        One of the keys of :data:`DIMENSIONS`, e.g. ``"length"``.
    p_ambient : float, optional
        Ambient pressure [Pa, absolute], added to gauge pressures. Needed only
        when ``value`` is a gauge pressure.

    Returns
    -------
    float
        The value in SI units (absolute pressure in Pa, temperature in K).

    Raises
    ------
    UnitError
        If ``value`` cannot be read, has an unknown unit or a unit of another
        dimension, is not finite, is a temperature at or below 0 K, is an
        absolute pressure below 0 Pa, or is a pressure that does not say abs
        or gauge. The message is one line saying what is allowed.
    ValueError
        If ``dimension`` is unknown, or ``p_ambient`` is needed but is not a
        finite pressure > 0 Pa (both are mistakes of the caller, not the user).

    Examples
    --------
    >>> parse_quantity("80 mm", "length")
    0.08
    >>> parse_quantity("20 degC", "temperature")
    293.15
    >>> parse_quantity("4 dm^3/(s bar)", "conductance")
    4e-08
    >>> parse_quantity("6 bar gauge", "pressure", p_ambient=101325.0)
    701325.0
    >>> try:
    ...     parse_quantity("7 bar", "pressure")
    ... except UnitError as error:
    ...     print(error)
    a pressure must say absolute or gauge, e.g. '7 bar abs' or '6 bar gauge'
    """
    entries = _entries(dimension)

    if isinstance(value, str):
        match = _QUANTITY.fullmatch(value)
        unit = match["unit"].strip() if match is not None else ""
        if match is None or (unit[:1] in tuple("0123456789.,+-") and not unit.startswith("1/")):
            raise UnitError(f"expected a number and a unit, such as {_EXAMPLES[dimension]}")
        number = float(match["number"])  # may overflow to inf, caught below
        if not unit:
            return _bare(number, dimension)
    elif isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise UnitError(
            f"expected a number or a string with a unit, such as {_EXAMPLES[dimension]}"
        )
    else:
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        return _bare(number, dimension)

    _finite(number, dimension)
    if dimension not in _PRESSURES:
        entry = entries.get(_canonical(unit))
        if entry is None:
            raise _unknown_unit(unit, dimension)
        factor, offset = entry
        result = _finite(number * factor + offset if offset else number * factor, dimension)
        if dimension == "temperature":
            _above_absolute_zero(result)
        return result

    base, qualifier = _split_qualifier(_canonical(unit))
    if base not in entries:
        raise _unknown_unit(unit, dimension)
    factor = entries[base][0]
    if dimension == "pressure_difference":
        if qualifier is not None:
            raise UnitError("a pressure difference takes no abs or gauge; write e.g. '0.3 bar'")
        return _finite(number * factor, dimension)
    if qualifier is None:
        raise UnitError(_NEED_ABS_OR_GAUGE)
    result = number * factor
    if qualifier == "gauge":
        if p_ambient is None:
            raise UnitError(
                "a gauge pressure needs the ambient pressure, which is not known here; "
                "write an absolute pressure, e.g. '7 bar abs'"
            )
        if not (math.isfinite(p_ambient) and p_ambient > 0.0):
            raise ValueError("p_ambient must be a finite absolute pressure > 0 Pa")
        result += p_ambient
    _finite(result, dimension)
    if result < 0.0:
        raise UnitError(
            "an absolute pressure cannot be negative (a gauge pressure cannot be below "
            "minus the ambient pressure)"
        )
    return result


def _output_unit(dimension: str, unit: str) -> tuple[float, float]:
    """Return ``(factor, offset)`` of ``unit`` for :func:`to_unit`."""
    entries = _entries(dimension)
    key = _canonical(unit)
    if dimension == "ratio" and key == "":
        return 1.0, 0.0
    entry = entries.get(key)
    if entry is not None:
        return entry
    if dimension in _PRESSURES and _split_qualifier(key)[1] is not None:
        raise UnitError("give the unit without abs or gauge, e.g. 'bar'; the caller handles those")
    raise _unknown_unit(unit, dimension)


def to_unit(value_si: float, dimension: str, unit: str) -> float:
    """Convert an SI value to ``unit`` (the inverse of :func:`parse_quantity`).

    Parameters
    ----------
    value_si : float
        Value in SI units (kelvin for a temperature, Pa for a pressure).
    dimension : str
        One of the keys of :data:`DIMENSIONS`.
    unit : str
        Target unit, any spelling :func:`parse_quantity` accepts, without abs or
        gauge (the conversion is of the number only; the caller knows whether
        a pressure is absolute). For ``"ratio"``, ``""`` means a bare number.

    Returns
    -------
    float
        ``value_si`` expressed in ``unit``.

    Raises
    ------
    UnitError
        If ``unit`` is not a unit of ``dimension``.
    ValueError
        If ``dimension`` is unknown.

    Examples
    --------
    >>> to_unit(293.15, "temperature", "degC")
    20.0
    >>> to_unit(7e5, "pressure", "bar")
    7.0
    """
    factor, offset = _output_unit(dimension, unit)
    return (value_si - offset) / factor


def format_quantity(value_si: float, dimension: str, unit: str, *, digits: int = 6) -> str:
    """Format an SI value in ``unit`` for display, e.g. ``"7 bar"``.

    Parameters
    ----------
    value_si : float
        Value in SI units.
    dimension : str
        One of the keys of :data:`DIMENSIONS`.
    unit : str
        Display unit, see :func:`to_unit`.
    digits : int, optional
        Significant digits (``%g`` style), default 6.

    Returns
    -------
    str
        The number followed by a space and ``unit`` (just the number for a
        ratio with ``unit=""``).

    Examples
    --------
    >>> format_quantity(7e5, "pressure", "bar")
    '7 bar'
    >>> format_quantity(0.08, "length", "mm")
    '80 mm'
    """
    number = to_unit(value_si, dimension, unit)
    if number == 0.0:
        number = 0.0  # no "-0"
    text = f"{number:.{digits}g}"
    shown = unit.strip()
    return f"{text} {shown}" if shown else text
