"""Tests of the unit parser at the edge: strings with units to SI floats and back."""

from __future__ import annotations

import math
from typing import Any, cast

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pneumo.units import DIMENSIONS, OFFSETS, UnitError, format_quantity, parse_quantity, to_unit

P_AMB = 1.013e5

# (string, dimension, expected SI value)
CONVERSIONS = [
    # length
    ("80 mm", "length", 0.08),
    ("80mm", "length", 0.08),
    ("1.5 m", "length", 1.5),
    ("2 cm", "length", 0.02),
    ("25 um", "length", 25e-6),
    ("25 µm", "length", 25e-6),
    ("0.5 km", "length", 500.0),
    ("1 in", "length", 0.0254),
    ("2 ft", "length", 0.6096),
    ("1 in^2", "area", 0.0254**2),
    ("1 in2", "area", 0.0254**2),
    ("1 in^3", "volume", 0.0254**3),
    ("1 in3", "volume", 0.0254**3),
    ("1 ft^3", "volume", 0.3048**3),
    ("1 ft3", "volume", 0.3048**3),
    ("10 lb", "mass", 4.5359237),
    ("100 lbf", "force", 444.82216152605),
    ("10 in/s", "velocity", 0.254),
    ("3 ft/s", "velocity", 0.9144),
    ("1 lbf/in", "stiffness", 175.126835246476),
    ("1 ft lbf", "energy", 1.3558179483314004),
    # volume flow ANR (ISO 8778: 1 bar abs, 20 degC)
    ("2 m^3/s", "standard_flow", 2.0),
    ("2 m3/s", "standard_flow", 2.0),
    ("780 l/min", "standard_flow", 0.013),
    ("780 L/min", "standard_flow", 0.013),
    ("780 l/min ANR", "standard_flow", 0.013),
    ("780 L/min ANR", "standard_flow", 0.013),
    ("780 l/min(ANR)", "standard_flow", 0.013),
    ("780 l/min (ANR)", "standard_flow", 0.013),
    ("780 L/min(ANR)", "standard_flow", 0.013),
    ("13 l/s", "standard_flow", 0.013),
    ("13 L/s", "standard_flow", 0.013),
    ("13 dm^3/s", "standard_flow", 0.013),
    ("13 dm3/s", "standard_flow", 0.013),
    ("36 m^3/h", "standard_flow", 0.01),
    ("36 m3/h", "standard_flow", 0.01),
    ("0.6 m^3/min", "standard_flow", 0.01),
    ("0.6 m3/min", "standard_flow", 0.01),
    # 1 ft^3/min at 14.696 psia, 60 degF = 28.3168 l/min x 1.01325 x 293.15/288.706 ANR
    ("1 SCFM", "standard_flow", 0.028316846592 / 60 * 1.01325 * 293.15 / 288.7055555555556),
    ("1 scfm", "standard_flow", 0.028316846592 / 60 * 1.01325 * 293.15 / 288.7055555555556),
    (".5 m", "length", 0.5),
    ("-3 mm", "length", -0.003),
    # area
    ("2 m^2", "area", 2.0),
    ("2 m2", "area", 2.0),
    ("50 mm^2", "area", 50e-6),
    ("50 mm2", "area", 50e-6),
    ("3 cm^2", "area", 3e-4),
    ("3 cm2", "area", 3e-4),
    ("3 cm²", "area", 3e-4),
    ("3 cm ^ 2", "area", 3e-4),
    # volume
    ("2 L", "volume", 2e-3),
    ("2 l", "volume", 2e-3),
    ("2 dm^3", "volume", 2e-3),
    ("2 dm3", "volume", 2e-3),
    ("0.1 m^3", "volume", 0.1),
    ("0.1 m3", "volume", 0.1),
    ("250 cm^3", "volume", 250e-6),
    ("250 cm3", "volume", 250e-6),
    ("250 mL", "volume", 250e-6),
    ("250 ml", "volume", 250e-6),
    ("500 mm^3", "volume", 500e-9),
    ("500 mm3", "volume", 500e-9),
    # mass
    ("1.2 kg", "mass", 1.2),
    ("300 g", "mass", 0.3),
    ("2 t", "mass", 2000.0),
    # force
    ("500 N", "force", 500.0),
    ("2 kN", "force", 2000.0),
    ("40 mN", "force", 0.04),
    ("3 daN", "force", 30.0),
    # time
    ("2 s", "time", 2.0),
    ("20 ms", "time", 0.02),
    ("50 us", "time", 50e-6),
    ("1.5 min", "time", 90.0),
    ("2 h", "time", 7200.0),
    # temperature
    ("20 degC", "temperature", 293.15),
    ("20degC", "temperature", 293.15),
    ("20 °C", "temperature", 293.15),
    ("20 C", "temperature", 293.15),
    ("-40 degC", "temperature", 233.15),
    ("293.15 K", "temperature", 293.15),
    ("293.15", "temperature", 293.15),
    # pressure difference: no abs/gauge, bare number in Pa
    ("0.3 bar", "pressure_difference", 3e4),
    ("250 Pa", "pressure_difference", 250.0),
    ("30 kPa", "pressure_difference", 3e4),
    ("50 mbar", "pressure_difference", 5e3),
    ("1 psi", "pressure_difference", 6894.757293168361),
    ("1 atm", "pressure_difference", 101325.0),
    ("0.1 MPa", "pressure_difference", 1e5),
    ("250", "pressure_difference", 250.0),
    ("-20 kPa", "pressure_difference", -2e4),
    # conductance
    ("4 dm^3/(s bar)", "conductance", 4e-8),
    ("4 dm^3/(s*bar)", "conductance", 4e-8),
    ("4 dm^3 / ( s bar )", "conductance", 4e-8),
    ("4 dm3/(s bar)", "conductance", 4e-8),
    ("4 l/(s bar)", "conductance", 4e-8),
    ("4 L/(s bar)", "conductance", 4e-8),
    ("4e-8 m^3/(s Pa)", "conductance", 4e-8),
    ("4e-8 m3/(s Pa)", "conductance", 4e-8),
    ("4e-8 m3/(s*Pa)", "conductance", 4e-8),
    # ratio
    ("0.5", "ratio", 0.5),
    ("50 %", "ratio", 0.5),
    ("50%", "ratio", 0.5),
    # velocity
    ("0.5 m/s", "velocity", 0.5),
    ("500 mm/s", "velocity", 0.5),
    ("500 mm / s", "velocity", 0.5),
    # viscous damping
    ("50 N s/m", "viscous", 50.0),
    ("50 N*s/m", "viscous", 50.0),
    ("50 N * s / m", "viscous", 50.0),
    ("50 N·s/m", "viscous", 50.0),
    ("50 Ns/m", "viscous", 50.0),
    ("50 N/(m/s)", "viscous", 50.0),
    # stiffness
    ("200 N/m", "stiffness", 200.0),
    ("2 N/mm", "stiffness", 2000.0),
    ("2 kN/m", "stiffness", 2000.0),
    # stiffness per time (a controller's integral gain on a position error)
    ("5e5 N/(m s)", "stiffness_rate", 5e5),
    ("500 N/(mm s)", "stiffness_rate", 5e5),
    ("500 N / (mm*s)", "stiffness_rate", 5e5),
    ("250 N/s", "force_rate", 250.0),
    ("0.25 kN/s", "force_rate", 250.0),
    ("2 N/ms", "force_rate", 2000.0),
    # acceleration
    ("8 m/s^2", "acceleration", 8.0),
    ("8 m/s2", "acceleration", 8.0),
    ("8000 mm/s^2", "acceleration", 8.0),
    ("8000 mm/s2", "acceleration", 8.0),
    ("8 m/s²", "acceleration", 8.0),
    # a controller's gains per length, per length and time, per speed, per force, per pressure
    ("2 1/m", "per_length", 2.0),
    ("2 1/mm", "per_length", 2000.0),
    ("2 1/cm", "per_length", 200.0),
    ("2.54 1/in", "per_length", 100.0),
    ("3 1/(m s)", "per_length_time", 3.0),
    ("3 1/(mm s)", "per_length_time", 3000.0),
    ("0.5 s/m", "time_per_length", 0.5),
    ("0.5 s/mm", "time_per_length", 500.0),
    ("0.5 ms/mm", "time_per_length", 0.5),
    ("0.01 1/N", "per_force", 0.01),
    ("10 1/kN", "per_force", 0.01),
    ("4 1/Pa", "per_pressure", 4.0),
    ("0.2 1/bar", "per_pressure", 2e-6),
    ("0.2 1/kPa", "per_pressure", 2e-4),
    # a count: a bare number only
    ("3", "count", 3.0),
    # heat conductance
    ("0.5 W/K", "heat_conductance", 0.5),
    # density
    ("1.2 kg/m^3", "density", 1.2),
    ("1.2 kg/m3", "density", 1.2),
    ("1.2 g/L", "density", 1.2),
    # specific gas constant
    ("287 J/(kg K)", "gas_constant", 287.0),
    ("287 J/(kg*K)", "gas_constant", 287.0),
    ("287 J/kg/K", "gas_constant", 287.0),
    # mass flow
    ("0.002 kg/s", "mass_flow", 0.002),
    ("2 g/s", "mass_flow", 0.002),
    ("2e-6 kg/(s Pa)", "flow_gain", 2e-6),
    ("20 g/(s bar)", "flow_gain", 2e-7),
    ("2 kg/(s bar)", "flow_gain", 2e-5),
    # frequency
    ("10 Hz", "frequency", 10.0),
    ("10 1/s", "frequency", 10.0),
    # energy
    ("3 J", "energy", 3.0),
    ("1.5 kJ", "energy", 1500.0),
    # bare number strings are SI
    ("7e5", "force", 7e5),
    (" 0.08 ", "length", 0.08),
]


@pytest.mark.parametrize(("text", "dimension", "expected"), CONVERSIONS)
def test_converts_to_si(text: str, dimension: str, expected: float) -> None:
    assert parse_quantity(text, dimension) == pytest.approx(expected, rel=1e-12, abs=0.0)


def test_every_dimension_and_unit_is_covered() -> None:
    tested = {(dim, text.split(" ", 1)[-1]) for text, dim, _ in CONVERSIONS if " " in text}
    for dim, units in DIMENSIONS.items():
        if dim == "pressure":
            continue  # tested below, with abs/gauge
        for unit in units:
            assert (dim, unit) in tested, (dim, unit)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("7 bar abs", 7e5),
        ("7 bara", 7e5),
        ("7 bar(a)", 7e5),
        ("7 bar (a)", 7e5),
        ("7 bar absolute", 7e5),
        ("700 kPa abs", 7e5),
        ("0.7 MPa abs", 7e5),
        ("7e5 Pa abs", 7e5),
        ("1 atm abs", 101325.0),
        ("14.5038 psia", 14.5038 * 6894.757293168361),
        ("0 bar abs", 0.0),
    ],
)
def test_absolute_pressure(text: str, expected: float) -> None:
    assert parse_quantity(text, "pressure") == pytest.approx(expected, rel=1e-12)
    # an absolute pressure ignores the ambient pressure
    assert parse_quantity(text, "pressure", p_ambient=P_AMB) == pytest.approx(expected, rel=1e-12)


def test_psi_absolute_is_about_one_bar() -> None:
    assert parse_quantity("14.5038 psi abs", "pressure") == pytest.approx(1e5, rel=1e-5)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("6 bar gauge", 7.013e5),
        ("6 barg", 7.013e5),
        ("6 bar(g)", 7.013e5),
        ("6 bar (g)", 7.013e5),
        ("6 bar gage", 7.013e5),
        ("600 kPa gauge", 7.013e5),
        ("0 psig", P_AMB),
        ("-0.5 bar gauge", 0.513e5),
        ("100 mbar gauge", 1.113e5),
    ],
)
def test_gauge_pressure_adds_ambient(text: str, expected: float) -> None:
    assert parse_quantity(text, "pressure", p_ambient=P_AMB) == pytest.approx(expected, rel=1e-12)


def test_gauge_pressure_needs_ambient() -> None:
    with pytest.raises(UnitError, match="ambient pressure"):
        parse_quantity("6 bar gauge", "pressure")


def test_gauge_pressure_below_vacuum_fails() -> None:
    with pytest.raises(UnitError, match="negative"):
        parse_quantity("-2 bar gauge", "pressure", p_ambient=P_AMB)


def test_bad_ambient_pressure_is_a_caller_error() -> None:
    with pytest.raises(ValueError, match="p_ambient") as info:
        parse_quantity("6 bar gauge", "pressure", p_ambient=math.nan)
    assert not isinstance(info.value, UnitError)


@pytest.mark.parametrize("value", ["7 bar", "700 kPa", "7e5 Pa", "7e5", 7e5, 700000])
def test_pressure_must_say_abs_or_gauge(value: str | float) -> None:
    with pytest.raises(UnitError) as info:
        parse_quantity(value, "pressure", p_ambient=P_AMB)
    message = str(info.value)
    assert "absolute or gauge" in message
    assert "'7 bar abs'" in message
    assert "'6 bar gauge'" in message


@pytest.mark.parametrize("text", ["0.3 bar abs", "0.3 barg", "0.3 bar(g)"])
def test_pressure_difference_takes_no_abs_or_gauge(text: str) -> None:
    with pytest.raises(UnitError, match="no abs or gauge"):
        parse_quantity(text, "pressure_difference", p_ambient=P_AMB)


@pytest.mark.parametrize(
    ("value", "dimension"),
    [(0.08, "length"), (3, "force"), (293.15, "temperature"), (250.0, "pressure_difference")],
)
def test_numbers_pass_through_as_si(value: float, dimension: str) -> None:
    result = parse_quantity(value, dimension)
    assert result == value
    assert type(result) is float


def test_unknown_unit_names_the_allowed_units() -> None:
    with pytest.raises(UnitError) as info:
        parse_quantity("123.25 mmm", "length")
    message = str(info.value)
    assert message == "unknown unit 'mmm' for a length; use one of m, mm, cm, um, km, in, ft"
    assert "123.25" not in message


def test_unknown_pressure_unit_names_the_allowed_units() -> None:
    with pytest.raises(UnitError) as info:
        parse_quantity("7 bra abs", "pressure")
    message = str(info.value)
    assert "'bra abs'" in message
    for unit in DIMENSIONS["pressure"]:
        assert unit in message
    assert "abs or gauge" in message


@pytest.mark.parametrize(
    ("text", "dimension", "other"),
    [
        ("3 mm", "pressure", "a length"),
        ("3 mm", "pressure_difference", "a length"),
        ("7 bar abs", "length", "a pressure"),
        ("2 L", "area", "a volume"),
        ("10 s", "frequency", "a time"),
        ("5 N", "stiffness", "a force"),
        ("5 m", "ratio", "a length"),
        ("3 ms", "count", "a time"),
        ("5 N/m", "stiffness_rate", "a stiffness"),
        ("8 m/s", "acceleration", "a velocity"),
    ],
)
def test_wrong_dimension_fails(text: str, dimension: str, other: str) -> None:
    with pytest.raises(UnitError, match=f"is for {other}, not ") as info:
        parse_quantity(text, dimension)
    assert "use " in str(info.value)


@pytest.mark.parametrize(
    "value",
    [math.nan, math.inf, -math.inf, "nan", "nan mm", "inf m", "1e999 m", "1e308 km", 10**400],
)
def test_non_finite_fails(value: str | float) -> None:
    with pytest.raises(UnitError, match=r"finite|number"):
        parse_quantity(value, "length")


@pytest.mark.parametrize("value", ["", "   ", "mm", "abc", "7,5 mm", "7 5 mm", "1..2 mm", "--3 mm"])
def test_unparseable_fails(value: str) -> None:
    with pytest.raises(UnitError, match="expected a number and a unit, such as '80 mm'"):
        parse_quantity(value, "length")


@pytest.mark.parametrize("value", [True, False, None, [1.0], {"value": 1.0}])
def test_wrong_type_fails(value: object) -> None:
    with pytest.raises(UnitError, match="expected a number or a string"):
        parse_quantity(cast(Any, value), "length")


@pytest.mark.parametrize("value", ["-300 degC", "0 K", "-1 K", 0.0, -5.0, "-273.15 degC"])
def test_temperature_must_be_above_absolute_zero(value: str | float) -> None:
    with pytest.raises(UnitError, match="absolute zero"):
        parse_quantity(value, "temperature")


def test_unknown_dimension_is_a_caller_error() -> None:
    with pytest.raises(ValueError, match="unknown dimension") as info:
        parse_quantity("80 mm", "lenght")
    assert not isinstance(info.value, UnitError)


@pytest.mark.parametrize(
    ("text", "dimension"),
    [
        ("123.25 bar", "pressure"),
        ("123.25", "pressure"),
        ("123.25 mmm", "length"),
        ("123.25 mm", "pressure"),
        ("123,25 mm", "length"),
        ("123.25 barg", "pressure"),
        ("123.25 bar abs", "pressure_difference"),
        ("-1234.25 degC", "temperature"),
        ("1e999 m", "length"),
    ],
)
def test_messages_are_one_line_without_the_value(text: str, dimension: str) -> None:
    with pytest.raises(UnitError) as info:
        parse_quantity(text, dimension)
    message = str(info.value)
    assert message
    assert "\n" not in message
    assert text.split()[0] not in message


def test_unit_error_is_a_value_error() -> None:
    assert issubclass(UnitError, ValueError)


@pytest.mark.parametrize(
    ("text", "dimension", "unit"),
    [
        ("80 mm", "length", "mm"),
        ("20 degC", "temperature", "degC"),
        ("-40 °C", "temperature", "°C"),
        ("300 K", "temperature", "K"),
        ("4 dm^3/(s bar)", "conductance", "dm^3/(s bar)"),
        ("4 dm^3/(s bar)", "conductance", "L/(s bar)"),
        ("2 L", "volume", "L"),
        ("2 L", "volume", "mm^3"),
        ("50 %", "ratio", "%"),
        ("1.5 kJ", "energy", "kJ"),
        ("2 N/mm", "stiffness", "N/mm"),
        ("0.3 bar", "pressure_difference", "bar"),
        ("14.5 psi", "pressure_difference", "psi"),
    ],
)
def test_round_trip(text: str, dimension: str, unit: str) -> None:
    si = parse_quantity(text, dimension)
    back = to_unit(si, dimension, unit)
    assert parse_quantity(f"{back!r} {unit}", dimension) == pytest.approx(si, rel=1e-12)
    if text.endswith(" " + unit):
        assert back == pytest.approx(float(text.split()[0]), rel=1e-12)


def test_to_unit_pressure_is_number_only() -> None:
    assert to_unit(7e5, "pressure", "bar") == pytest.approx(7.0)
    assert to_unit(
        parse_quantity("6 bar gauge", "pressure", p_ambient=P_AMB), "pressure", "bar"
    ) == (pytest.approx(7.013))
    with pytest.raises(UnitError, match="without abs or gauge"):
        to_unit(7e5, "pressure", "bar abs")


def test_to_unit_ratio_bare() -> None:
    assert to_unit(0.5, "ratio", "") == 0.5
    assert to_unit(0.5, "ratio", "%") == pytest.approx(50.0)


def test_to_unit_unknown_unit_fails() -> None:
    with pytest.raises(UnitError, match="unknown unit 'mmm' for a length"):
        to_unit(1.0, "length", "mmm")
    with pytest.raises(UnitError, match="is for a time, not a length"):
        to_unit(1.0, "length", "s")


@pytest.mark.parametrize(
    ("value", "dimension", "unit", "expected"),
    [
        (7e5, "pressure", "bar", "7 bar"),
        (0.08, "length", "mm", "80 mm"),
        (293.15, "temperature", "degC", "20 degC"),
        (4e-8, "conductance", "dm^3/(s bar)", "4 dm^3/(s bar)"),
        (0.5, "ratio", "%", "50 %"),
        (0.5, "ratio", "", "0.5"),
        (-0.0, "length", "mm", "0 mm"),
        (1.0 / 3.0, "length", "m", "0.333333 m"),
    ],
)
def test_format_quantity(value: float, dimension: str, unit: str, expected: str) -> None:
    assert format_quantity(value, dimension, unit) == expected


def test_format_quantity_digits() -> None:
    assert format_quantity(1.0 / 3.0, "length", "mm", digits=3) == "333 mm"


def test_format_parses_back() -> None:
    for dim, units in DIMENSIONS.items():
        for unit in units:
            text = format_quantity(123.456, dim, unit)
            if dim == "pressure":
                text += " abs"
            assert parse_quantity(text, dim) == pytest.approx(123.456, rel=1e-5), text


def test_tables_are_read_only() -> None:
    with pytest.raises(TypeError):
        cast(Any, DIMENSIONS["length"])["ft"] = 0.3048
    with pytest.raises(TypeError):
        cast(Any, DIMENSIONS)["foo"] = {}


# ------------------------------------------------------------------ property tests

_PLAIN = [
    (dim, unit, factor)
    for dim, units in DIMENSIONS.items()
    if dim not in ("pressure", "temperature")
    for unit, factor in units.items()
]
_FINITE = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)


def _close(a: float, b: float) -> bool:
    return math.isclose(a, b, rel_tol=1e-12, abs_tol=0.0)


@pytest.mark.parametrize(("dimension", "unit", "factor"), _PLAIN)
@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=_FINITE)
def test_property_number_times_factor(dimension: str, unit: str, factor: float, x: float) -> None:
    assert _close(parse_quantity(f"{x!r} {unit}", dimension), x * factor)
    if unit[0].isalpha() or unit[0] in "%°":
        assert _close(parse_quantity(f"{x!r}{unit}", dimension), x * factor)


@pytest.mark.parametrize(("unit", "factor"), DIMENSIONS["pressure"].items())
@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=st.floats(min_value=0.0, max_value=1e300), qualifier=st.sampled_from(["abs", "(a)"]))
def test_property_absolute_pressure(unit: str, factor: float, x: float, qualifier: str) -> None:
    assert _close(parse_quantity(f"{x!r} {unit} {qualifier}", "pressure"), x * factor)


@pytest.mark.parametrize(("unit", "factor"), DIMENSIONS["pressure"].items())
@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=st.floats(min_value=-0.9, max_value=1e6))
def test_property_gauge_pressure(unit: str, factor: float, x: float) -> None:
    # x in bar-ish magnitudes scaled so that the result stays above vacuum
    x = x * 1e5 / factor
    result = parse_quantity(f"{x!r} {unit} gauge", "pressure", p_ambient=P_AMB)
    assert _close(result, x * factor + P_AMB)


@pytest.mark.parametrize(("unit", "factor"), DIMENSIONS["temperature"].items())
@settings(max_examples=60, deadline=None, derandomize=True)
@given(x=st.floats(min_value=-273.0, max_value=1e300))
def test_property_temperature(unit: str, factor: float, x: float) -> None:
    offset = OFFSETS.get("temperature", {}).get(unit, 0.0)
    expected = x * factor + offset
    if expected > 0.0:
        assert _close(parse_quantity(f"{x!r} {unit}", "temperature"), expected)
    else:
        with pytest.raises(UnitError):
            parse_quantity(f"{x!r} {unit}", "temperature")


@pytest.mark.parametrize(("dimension", "unit", "factor"), _PLAIN)
@settings(max_examples=30, deadline=None, derandomize=True)
@given(x=st.floats(allow_nan=False, allow_infinity=False, min_value=-1e250, max_value=1e250))
def test_property_round_trip(dimension: str, unit: str, factor: float, x: float) -> None:
    assert _close(to_unit(parse_quantity(f"{x!r} {unit}", dimension), dimension, unit), x) or (
        abs(x) < 1e-290  # subnormal products lose digits; not a unit question
    )
