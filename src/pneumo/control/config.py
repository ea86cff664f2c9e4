"""The ``[control]`` table of a scenario: controller, scan period, set-points, sensors, valves.

It is validated by the io layer together with the rest of the scenario
(:func:`pneumo.io.scenario.build_scenario`), and every number in it is read into SI
here, once: the gains by the dimension their controller declares for each
(:attr:`~pneumo.control.interface.ControllerSpec.dimensions`, so ``t_lag = "3 ms"``
is 0.003 s and ``t_lag = "3 N"`` is refused), the set-points by the controller's
set-point dimension, the disturbances as forces.  A bare number is SI.  The names
of the cylinder and the valves are checked against the scenario's components when
the validation context holds them (``components``).  The control loop receives
floats and parses nothing.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Annotated, Any, Literal

from pydantic import (
    BeforeValidator,
    Field,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

from pneumo.components.actuators import Piston
from pneumo.components.base import Params
from pneumo.components.proportional import ProportionalValve53
from pneumo.components.regulator import Regulator
from pneumo.components.valves import Valve
from pneumo.control.interface import ControllerSpec
from pneumo.control.registry import ControllerNotFoundError, find_controller, resolve
from pneumo.params.quantities import (
    Duration,
    Force,
    LengthOrZero,
    PressureDrop,
    TimeOrZero,
    to_si,
)

#: scan periods a PLC task or an Arduino timer interrupt runs at [s]
SCAN_RANGE = (0.5e-3, 20e-3)

#: how to write a set-point of each dimension
SETPOINT_EXAMPLES = {"length": "'150 mm'", "velocity": "'0.3 m/s'", "force": "'500 N'"}


def invalid(title: str, errors: list[tuple[tuple[str | int, ...], Any, str]]) -> ValidationError:
    """A validation error of ``(loc, input, message)`` items, for a validator to raise.

    Raised inside a field validator its locations extend the field's, so the io
    layer's one conversion names the key (``control.gains.t_lag``).
    """
    return ValidationError.from_exception_data(title, [
        InitErrorDetails(type=PydanticCustomError("control", "{reason}", {"reason": reason}),
                         loc=loc, input=value)
        for loc, value, reason in errors])


def _setpoint_value(value: Any, info: ValidationInfo) -> float:
    context = info.context or {}
    dimension = context.get("setpoint_dimension")
    if dimension is None:
        raise ValueError("a set-point is read by its controller's dimension: validate the "
                         "whole [control] table")
    return to_si(value, dimension, context.get("p_ambient"))


class SetPoint(Params):
    """From time ``t`` [s] on, the set-point is ``value``, in SI (m, m/s or N: the
    controller's set-point dimension, read with its unit at validation)."""

    t: TimeOrZero
    value: Annotated[float, BeforeValidator(_setpoint_value)]


class Disturbance(Params):
    """From time ``t`` [s] on, ``value`` [N] adds to the load's own force."""

    t: TimeOrZero
    value: Force


_SETPOINTS = TypeAdapter(list[SetPoint])


class PositionSensor(Params):
    """Position sensor: ``resolution`` [m] (an encoder count or an ADC step), Gaussian
    ``noise`` [m] (standard deviation, before quantisation) and ``delay`` [s]."""

    resolution: LengthOrZero = 1e-5
    noise: LengthOrZero = 0.0
    delay: TimeOrZero = 0.0


class PressureSensor(Params):
    """Pressure sensors of both chambers and the supply: an ADC of ``bits`` over
    0 to ``full_scale`` [Pa gauge], ``noise`` [Pa] and ``delay`` [s]."""

    bits: int = Field(default=12, ge=1, le=24)
    full_scale: PressureDrop = 10e5
    noise: PressureDrop = 0.0
    delay: TimeOrZero = 0.0


class LimitSwitches(Params):
    """Reed switches: each closes within ``band`` [m] of its end of stroke."""

    band: LengthOrZero = 2e-3


class Sensors(Params):
    """The sensors the controller reads."""

    position: PositionSensor = PositionSensor()
    pressure: PressureSensor = PressureSensor()
    limits: LimitSwitches = LimitSwitches()


class Actuation(Params):
    """How the valve commands reach the valves: each solenoid moves its spool
    ``switching_delay`` [s] after the command (the spool's travel is the valve's own
    ``switching_time``); a command is held at least ``min_on_time`` [s]; PWM
    controllers switch within a ``pwm_period`` [s] in steps of ``pwm_resolution`` [s]."""

    switching_delay: TimeOrZero = 0.0
    min_on_time: TimeOrZero = 0.0
    pwm_period: Duration = 10e-3
    pwm_resolution: Duration = 0.1e-3


class ControlSettings(Params):
    """The ``[control]`` table (see docs/control.md), every number in SI."""

    controller: str
    scan: Duration = 1e-3
    #: seed of the sensors' noise (numpy's generators take 0 to 2**64 - 1)
    seed: int = Field(default=0, ge=0, lt=2**64)
    #: the controller's arithmetic: IEEE double (PC, PLC with LREAL) or single (Arduino Uno)
    precision: Literal["double", "single"] = "double"
    cylinder: str = "cylinder"
    #: the valve(s) commanded: one name, or one per chamber ``{A = ..., B = ...}``
    valve: str | None = None
    valves: dict[Literal["A", "B"], str] | None = None
    setpoint: list[SetPoint] = Field(default_factory=list, validate_default=True)
    sensors: Sensors = Sensors()
    actuation: Actuation = Actuation()
    #: the gains given (SI, by each parameter's dimension); the others keep their defaults
    gains: dict[str, float] = Field(default_factory=dict)
    #: load force steps for stiffness tests: ``value`` [N] from ``t`` [s] on
    disturbance: list[Disturbance] = Field(default_factory=list)

    @field_validator("controller")
    @classmethod
    def _known_controller(cls, name: str, info: ValidationInfo) -> str:
        """A built-in's name, or ``FILE.py:FUNCTION`` (made absolute, loaded and checked)."""
        try:
            return resolve(name, (info.context or {}).get("scenario_dir"))
        except ControllerNotFoundError as exc:
            raise ValueError(str(exc)) from None

    @property
    def spec(self) -> ControllerSpec:
        """The controller's spec (a built-in's, or the one of the file named)."""
        return find_controller(self.controller)

    @field_validator("cylinder")
    @classmethod
    def _a_cylinder(cls, name: str, info: ValidationInfo) -> str:
        components = (info.context or {}).get("components")
        if components is not None and not isinstance(components.get(name), Piston):
            raise ValueError("the name of a cylinder: " + ", ".join(
                n for n, c in components.items() if isinstance(c, Piston)))
        return name

    @field_validator("valve")
    @classmethod
    def _a_valve(cls, name: str | None, info: ValidationInfo) -> str | None:
        if name is not None:
            _check_valves({"valve": name}, info)
        return name

    @field_validator("valves")
    @classmethod
    def _valves(cls, names: dict[str, str] | None,
                info: ValidationInfo) -> dict[str, str] | None:
        if names is not None:
            _check_valves({chamber: name for chamber, name in sorted(names.items())}, info)
        return names

    @field_validator("setpoint", mode="before")
    @classmethod
    def _setpoints(cls, raw: Any, info: ValidationInfo) -> Any:
        spec = _spec_or_none(info)
        if spec is None:
            return raw  # the controller's own error is the one reported
        if spec.setpoint == "none":
            if raw:
                raise invalid("setpoint", [((), None, f"{spec.name} takes no set-point")])
            return []
        if not raw:
            raise invalid("setpoint", [((), None, f"{spec.name} needs set-points: setpoint = "
                                        f"[{{ t = \"0 s\", value = "
                                        f"{SETPOINT_EXAMPLES[spec.setpoint]} }}]")])
        context = {**(info.context or {}), "setpoint_dimension": spec.setpoint}
        points = _SETPOINTS.validate_python(raw, context=context)
        components = context.get("components")
        cylinder = components.get(info.data.get("cylinder")) if components else None
        if spec.setpoint == "length" and isinstance(cylinder, Piston):
            stroke = float(cylinder.params.stroke)
            outside = [k for k, sp in enumerate(points) if not 0.0 <= sp.value <= stroke]
            if outside:
                k = outside[0]
                written = raw[k].get("value") if isinstance(raw[k], dict) else points[k].value
                raise invalid("setpoint", [((k, "value"), written,
                                            f"a position within the stroke, 0 to "
                                            f"{stroke * 1e3:g} mm")])
        return points

    @field_validator("gains", mode="before")
    @classmethod
    def _gains(cls, raw: Any, info: ValidationInfo) -> Any:
        spec = _spec_or_none(info)
        if spec is None or not isinstance(raw, dict):
            return raw
        p_ambient = (info.context or {}).get("p_ambient")
        errors: list[tuple[tuple[str | int, ...], Any, str]] = []
        out = {}
        for name, value in raw.items():
            if name not in spec.dimensions:
                errors.append(((name,), value, f"a parameter of {spec.name}: "
                               + ", ".join(spec.params)))
                continue
            try:
                si = to_si(value, spec.dimensions[name], p_ambient)
            except ValueError as exc:
                errors.append(((name,), value, str(exc)))
                continue
            positive = name in spec.positive
            if si < 0.0 or (positive and si <= 0.0):
                errors.append(((name,), value, f"a finite number {'> 0' if positive else '>= 0'}"))
            out[name] = si
        if errors:
            raise invalid("gains", errors)
        return out

    @model_validator(mode="after")
    def _scan_and_valves(self, info: ValidationInfo) -> ControlSettings:
        lo, hi = SCAN_RANGE
        if not lo <= self.scan <= hi:
            raise ValueError(f"scan {self.scan * 1e3:g} ms: a PLC or Arduino scan period from "
                             f"{lo * 1e3:g} to {hi * 1e3:g} ms")
        if (self.valve is None) == (self.valves is None):
            raise ValueError("name the commanded valve: 'valve = NAME', or one per chamber "
                             "'valves = { A = NAME, B = NAME }'")
        spec = self.spec
        if spec.arrangement == "pair" and set(self.valves or {}) != {"A", "B"}:
            raise invalid("control", [(("valves",), self.valve, f"{spec.name} commands one "
                                       "valve per chamber: valves = { A = NAME, B = NAME }")])
        if spec.arrangement in ("single", "proportional") and self.valve is None:
            raise invalid("control", [(("valves",), self.valves, f"{spec.name} commands one "
                                       "valve: valve = NAME")])
        times = [s.t for s in self.setpoint]
        if times != sorted(times):
            raise ValueError("set-point times must increase")
        if self.actuation.pwm_period < self.scan:
            raise ValueError(f"pwm_period {self.actuation.pwm_period * 1e3:g} ms is shorter "
                             f"than the scan {self.scan * 1e3:g} ms")
        components = (info.context or {}).get("components")
        if components is not None:
            self._commandable(components)
        return self

    def _commandable(self, components: Mapping[str, Any]) -> None:
        """Each commanded valve has positions for the commands, and PWM can open it."""
        spec, actuation = self.spec, self.actuation
        for chamber, name in sorted(self.commanded().items()):
            loc: tuple[str, ...] = ("valve",) if self.valve is not None else ("valves", chamber)
            valve = components[name]
            regulator = _commanded_regulator(valve)
            if (spec.arrangement == "regulators") != regulator:
                wanted = ("a proportional pressure regulator (type regulator, mode "
                          "proportional) feeding the chamber" if not regulator else
                          "a valve: a proportional regulator is commanded by a controller "
                          "of arrangement 'regulators'")
                raise invalid("control", [(loc, name, f"{spec.name} commands {wanted}")])
            if regulator:
                continue
            proportional = isinstance(valve, ProportionalValve53)
            if spec.arrangement == "proportional" and not proportional:
                raise invalid("control", [(loc, name, f"{spec.name} meters with a proportional "
                                           "valve's spool: a valve_5_3_proportional (a "
                                           f"{valve.type_name} only switches)")])
            if proportional:
                if spec.pwm:
                    raise invalid("control", [(loc, name, f"{spec.name} pulses its valve: a "
                                               "switching 5/3 or 4/3 closed-centre valve (a "
                                               "proportional valve meters by its spool)")])
                continue
            codes = command_codes(valve)
            if codes is None:
                raise invalid("control", [(loc, name, f"a valve a controller can command (a "
                                           f"{valve.type_name} has positions "
                                           f"{', '.join(valve.positions)}); use a 5/2, 5/3 or "
                                           "4/3 valve, or one 3/2 or 3/3 valve per chamber")])
            if not spec.pwm:
                continue
            if 0 not in codes:
                raise invalid("control", [(loc, name, f"{spec.name} pulses the valve between a "
                                           "position and its closed centre: a 5/3 or 4/3 "
                                           "closed-centre valve")])
            travel = max(valve.switching_time_to(p) for p in codes.values())
            shortest = 2.0 * (travel + actuation.switching_delay)
            if actuation.pwm_period < shortest:
                raise invalid("control", [(("actuation", "pwm_period"), actuation.pwm_period,
                                           f"at least twice the valve's switching delay and "
                                           f"time ({shortest * 1e3:g} ms): a shorter pulse "
                                           "never opens the valve")])

    def commanded(self) -> dict[str, str]:
        """The commanded valves by chamber, A first: ``{"A": name}`` or ``{"A": ..., "B": ...}``."""
        if self.valve is not None:
            return {"A": self.valve}
        return {str(chamber): name for chamber, name in sorted((self.valves or {}).items())}


def _commanded_regulator(component: Any) -> bool:
    """Whether ``component`` is a pressure regulator a controller can command (mode
    ``proportional``)."""
    return isinstance(component, Regulator) and component.takes_commands()


def _spec_or_none(info: ValidationInfo) -> ControllerSpec | None:
    """The spec of the controller validated before (None when it was refused)."""
    name = info.data.get("controller")
    return find_controller(name) if isinstance(name, str) else None


def command_codes(valve: Valve[Any]) -> dict[int, str] | None:
    """The valve position each command code (+1, 0, -1) selects; None for a valve that
    has no pair of opposite positions for a controller to command.

    A two-position valve has no 0: a command 0 keeps its position (code 0 maps to
    nothing and the valve driver ignores it).
    """
    names = set(valve.positions)
    for plus, zero, minus in (("extend", "centre", "retract"), ("charge", "hold", "exhaust"),
                              ("open", None, "closed")):
        if plus in names and minus in names:
            out = {1: plus, -1: minus}
            if zero is not None and zero in names:
                out[0] = zero
            return out
    return None


def _check_valves(names: dict[str, str], info: ValidationInfo) -> None:
    """Each of ``names`` (by its key under ``valves``, or ``valve``) names a valve."""
    components = (info.context or {}).get("components")
    if components is None:
        return
    wrong = [(key, name) for key, name in names.items()
             if not (isinstance(components.get(name), Valve) or _commanded_regulator(
                 components.get(name)))]
    if wrong:
        key, name = wrong[0]
        allowed = "the name of a valve (or of a proportional regulator): " + ", ".join(
            n for n, c in components.items() if isinstance(c, Valve)
            or _commanded_regulator(c))
        raise invalid("valves", [(() if key == "valve" else (key,), name, allowed)])
