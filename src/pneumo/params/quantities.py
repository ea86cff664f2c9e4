"""Annotated float types for parameters: each accepts a number in SI or a string with a unit.

Pressures must say absolute or gauge; gauge values get the scenario's ambient
pressure, passed in the validation context as ``p_ambient``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Any

from pydantic import BeforeValidator, Field, ValidationInfo

from pneumo.units import UnitError, parse_quantity


@dataclass(frozen=True)
class QuantityValidator(BeforeValidator):
    """The converter of one quantity type, with what a form needs to know about it.

    Attributes
    ----------
    dimension : str
        A key of :data:`pneumo.units.DIMENSIONS`, e.g. ``"length"``.
    ceiling : float or None
        Largest value accepted, in SI, or None.
    example : str
        How to write such a value, e.g. ``"80 mm"``.
    floor : float or None
        Smallest value > 0 accepted, in SI, or None (0 itself may still be allowed).
    """

    dimension: str = ""
    ceiling: float | None = None
    example: str = ""
    floor: float | None = None


def to_si(value: Any, dimension: str, p_ambient: float | None = None) -> float:
    """``value`` as the user wrote it (an SI number or a string with a unit) in SI.

    Raises ValueError with a one-line message (no key, no value: the validation
    error around it names both) for anything but a finite number or a string with
    a unit of ``dimension``; a bool is not a number here.

    >>> to_si("3 ms", "time")
    0.003
    >>> to_si(0.003, "time")
    0.003
    """
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise ValueError(f"expected a number or a string with a unit for a {dimension}")
    try:
        return parse_quantity(value, dimension, p_ambient=p_ambient)
    except UnitError as exc:
        raise ValueError(str(exc)) from None


def _converter(dimension: str, ceiling: float | None = None,
               example: str = "", floor: float | None = None,
               floor_text: str = "") -> QuantityValidator:
    """Validator converting to SI; values above ``ceiling`` (SI) are refused as a likely unit
    slip, values above 0 but below ``floor`` (SI) as no physical size.

    A bare number is SI, so ``C = 4`` means 4 m^3/(s Pa), 10^8 times any valve:
    the ceiling catches such slips with a message that says how to write it.  The
    floor keeps the model's arithmetic meaningful: a pipe 1e-320 m across has a
    volume of exactly 0 in floating point, and the mass of air in it too.
    """

    def convert(value: Any, info: ValidationInfo) -> float:
        si = to_si(value, dimension, (info.context or {}).get("p_ambient"))
        if ceiling is not None and si > ceiling:
            raise ValueError(
                f"{si:g} (SI) is more than any pneumatic component has (at most {ceiling:g}); "
                f"a bare number is in SI units: write the unit, e.g. '{example}'"
            )
        if floor is not None and 0 < si < floor:
            what = dimension.replace("_", " ")
            raise ValueError(f"{si:g} (SI) is smaller than any {what} a model can use: at "
                             f"least {floor:g} ({floor_text})")
        return si

    return QuantityValidator(convert, dimension=dimension, ceiling=ceiling, example=example,
                             floor=floor)


#: the smallest sizes a model accepts [SI]: below them the arithmetic of volumes, masses
#: and rates underflows (a volume of exactly 0) or no longer describes a pneumatic part
MIN_LENGTH = 1e-6  # 1 µm
MIN_AREA = 1e-12  # 1 µm^2
MIN_VOLUME = 1e-12  # 0.001 mm^3
MIN_MASS = 1e-9  # 1 µg
MIN_TIME = 1e-9  # 1 ns
MIN_TEMPERATURE = 1.0  # 1 K
MIN_PRESSURE = 1.0  # 1 Pa abs


Length = Annotated[float, _converter("length", 10.0, "80 mm", MIN_LENGTH, "1 µm"),
                   Field(gt=0)]
#: lengths of lines, which run to tens of metres
LineLength = Annotated[float, _converter("length", 1000.0, "5 m", MIN_LENGTH, "1 µm"),
                       Field(gt=0)]
LengthOrZero = Annotated[float, _converter("length", 10.0, "200 mm"), Field(ge=0)]
Position = Annotated[float, _converter("length")]
Area = Annotated[float, _converter("area", 1.0, "20 mm^2", MIN_AREA, "1 µm^2"), Field(gt=0)]
Volume = Annotated[float, _converter("volume", 100.0, "2 L", MIN_VOLUME, "0.001 mm^3"),
                   Field(gt=0)]
Mass = Annotated[float, _converter("mass", None, "", MIN_MASS, "1 µg"), Field(gt=0)]
Force = Annotated[float, _converter("force")]
ForceOrZero = Annotated[float, _converter("force"), Field(ge=0)]
Duration = Annotated[float, _converter("time", None, "", MIN_TIME, "1 ns"), Field(gt=0)]
TimeOrZero = Annotated[float, _converter("time"), Field(ge=0)]
Temperature = Annotated[float, _converter("temperature", None, "", MIN_TEMPERATURE, "1 K"),
                        Field(gt=0)]
Pressure = Annotated[float, _converter("pressure", 1e8, "7 bar abs", MIN_PRESSURE,
                                       "1 Pa abs"), Field(gt=0)]
PressureDrop = Annotated[float, _converter("pressure_difference"), Field(ge=0)]
Conductance = Annotated[
    float, _converter("conductance", 1e-5, "4 dm^3/(s bar)"), Field(gt=0)
]
CriticalRatio = Annotated[float, _converter("ratio"), Field(ge=0, lt=1)]
#: a volume flow of air ANR, e.g. a valve's standard nominal flow Qn
StandardFlow = Annotated[float, _converter("standard_flow", 1.0, "780 l/min"), Field(gt=0)]
#: a catalogue flow coefficient Cv or Kv (a bare number)
FlowCoefficient = Annotated[float, _converter("ratio", 1000.0, "2.5"), Field(gt=0)]
SubsonicIndex = Annotated[float, _converter("ratio"), Field(gt=0, le=1)]
LaminarRatio = Annotated[float, _converter("ratio"), Field(gt=0.9, lt=1)]
Viscous = Annotated[float, _converter("viscous"), Field(ge=0)]
Velocity = Annotated[float, _converter("velocity"), Field(gt=0)]
VelocityOrZero = Annotated[float, _converter("velocity"), Field(ge=0)]
Stiffness = Annotated[float, _converter("stiffness"), Field(gt=0)]
StiffnessOrZero = Annotated[float, _converter("stiffness"), Field(ge=0)]
FlowGain = Annotated[float, _converter("flow_gain", 1e-3, "20 g/(s bar)"), Field(gt=0)]
Coefficient = Annotated[float, _converter("ratio"), Field(ge=0, le=5)]
Fraction = Annotated[float, _converter("ratio"), Field(gt=0, le=1)]
Energy = Annotated[float, _converter("energy"), Field(gt=0)]
HeatConductance = Annotated[float, _converter("heat_conductance"), Field(ge=0)]
GasConstant = Annotated[float, _converter("gas_constant"), Field(gt=0)]
Density = Annotated[float, _converter("density"), Field(gt=0)]
HeatCapacityRatio = Annotated[float, _converter("ratio"), Field(gt=1, le=2)]
#: the range of relative tolerances a run accepts [-]
RTOL_RANGE = (1e-12, 1e-2)
Tolerance = Annotated[
    float, _converter("ratio"), Field(ge=RTOL_RANGE[0], le=RTOL_RANGE[1])
]
