"""Directional control valves: each flow path a restriction whose opening follows the spool.

A valve is described by its paths (pairs of ports) and, for each named
position, the set of open paths.  A switch moves every path's opening
linearly from its old to its new value over the switching time (instant when
zero), the usual actuator model of Simscape's "Multiposition Valve Actuator".

A *monostable* valve (solenoid against a spring) has a rest position it takes
when the solenoid is off; its schedule may say ``on`` and ``off`` besides the
position names, and a switch into the rest position (the spring return) may
take its own ``switching_time_off``.  The concrete valves are in
:mod:`pneumo.components.valve_types`.
"""

from __future__ import annotations

from typing import Any, ClassVar, Literal, TypeVar

from pydantic import Field, field_validator, model_validator

from pneumo.components.base import (
    Breakpoints,
    Builder,
    Component,
    Params,
    PathSpec,
    ScenarioContext,
    Schedule,
    opening_at,
)
from pneumo.errors import InputError
from pneumo.params.quantities import (
    Area,
    Conductance,
    CriticalRatio,
    FlowCoefficient,
    Fraction,
    LaminarRatio,
    Length,
    PressureDrop,
    StandardFlow,
    SubsonicIndex,
    TimeOrZero,
)
from pneumo.physics.catalogue import FORMS, conductance_from_form
from pneumo.physics.flow import LAW_ISO6358, LAW_NOZZLE, LAW_SEED

_LAWS = {"iso6358": LAW_ISO6358, "nozzle": LAW_NOZZLE, "seed": LAW_SEED}

#: the middle positions a spring centres a three-position valve in
_CENTRES = ("centre", "hold")


#: every concrete valve by its scenario ``type``; :mod:`pneumo.components.valve_types`
#: registers them (the package imports it), so this module needs none of them
VALVE_TYPES: dict[str, type[Valve[Any]]] = {}


def _catalogue() -> dict[str, type[Valve[Any]]]:
    return VALVE_TYPES


class FlowPathParams(Params):
    """Flow characteristic of one path.

    ``iso6358`` (default) needs ``C`` and ``b`` (``m`` and ``cracking`` optional);
    ``nozzle`` and ``seed`` need the effective or flow ``area``.  Instead of ``C``
    the path may give what a datasheet prints, converted here, once, to ``C`` and
    ``b`` (:mod:`pneumo.physics.catalogue`): the standard nominal flow ``Qn``, the
    flow coefficient ``Cv`` or ``Kv``, the effective area ``S``, or an orifice
    ``diameter`` with its discharge coefficient ``Cd``; ``b`` from the datasheet,
    or the default of that form.
    """

    law: Literal["iso6358", "nozzle", "seed"] | None = None
    C: Conductance | None = None
    b: CriticalRatio | None = None
    m: SubsonicIndex | None = None
    cracking: PressureDrop | None = None
    area: Area | None = None
    b_laminar: LaminarRatio | None = None
    Qn: StandardFlow | None = None
    Cv: FlowCoefficient | None = None
    Kv: FlowCoefficient | None = None
    S: Area | None = None
    diameter: Length | None = None
    Cd: Fraction | None = None

    @model_validator(mode="after")
    def _from_catalogue(self) -> FlowPathParams:
        """Set ``C`` (and ``b`` when not given) from the one catalogue form given."""
        given = [k for k in ("C", *FORMS) if getattr(self, k) is not None]
        if self.Cd is not None and self.diameter is None:
            raise ValueError("'Cd' is the discharge coefficient of an orifice 'diameter', "
                             "which is not given")
        if len(given) > 1:
            raise ValueError(f"give the size of the path once: {' and '.join(given)} are "
                             f"both given (one of C, {', '.join(FORMS)})")
        if not given or given[0] == "C":
            return self
        if self.law in ("nozzle", "seed"):
            raise ValueError(f"'{given[0]}' is converted to the ISO 6358 C and b; the "
                             f"{self.law} law takes 'area'")
        C, b = conductance_from_form(given[0], getattr(self, given[0]), self.b,
                                     0.5 if self.m is None else self.m, self.Cd)
        # the model is frozen: the conversion is its one write, at validation
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "b", b)
        self.__pydantic_fields_set__.update(("C", "b"))
        return self

    def size_form(self) -> str:
        """The key the path's size was given by: ``C`` or a catalogue form, or ``""``."""
        for key in FORMS:
            if getattr(self, key) is not None:
                return key
        return "C" if self.C is not None else ""


def _merged(default: FlowPathParams, override: FlowPathParams | None) -> FlowPathParams:
    if override is None:
        return default
    data = default.model_dump()
    if override.size_form():  # a path's own size replaces the valve's, in any form
        data.update(dict.fromkeys(("C", *FORMS, "Cd")))
    data.update({k: getattr(override, k) for k in override.model_fields_set})
    return FlowPathParams.model_construct(**data)


def _check_complete(flow: FlowPathParams, where: str) -> None:
    """A path that names its law has that law's parameters; one that names none has
    the parameters of at least one law (the scenario's law is checked at assembly)."""
    if flow.law is None:
        if flow.area is None and (flow.C is None or flow.b is None):
            raise ValueError(f"{where}: a path needs 'C' and 'b' (iso6358) or 'area' "
                             "(nozzle, seed)")
        return
    if flow.law == "iso6358":
        for key in ("C", "b"):
            if getattr(flow, key) is None:
                raise ValueError(f"{where}: an iso6358 path needs '{key}'")
    elif flow.area is None:
        raise ValueError(f"{where}: a {flow.law} path needs 'area'")


def add_flow_path(b: Builder, name: str, node_a: int, node_b: int,
                  flow: FlowPathParams, ctx: ScenarioContext, opening: Breakpoints,
                  one_way: bool = False, key: str = "", spool: int = -1,
                  spool_side: int = 0) -> int:
    """A restriction from ``node_a`` to ``node_b`` with the flow law of ``flow``, or the
    scenario's (``[flow_reference].law``) when the path names none; ``spool`` and
    ``spool_side`` give it to a proportional valve's spool (see :meth:`Builder.add_spool`)."""
    law = flow.law or ctx.law
    if law == "iso6358" and (flow.C is None or flow.b is None):
        raise InputError(key, None, "the flow law here is iso6358 ([flow_reference].law): "
                         "give 'C' and 'b'")
    if law != "iso6358" and flow.area is None:
        raise InputError(key, None, f"the flow law here is {law} ([flow_reference].law): "
                         "give 'area'")
    if law != "iso6358" and flow.cracking:
        raise InputError(key, flow.cracking, f"a cracking pressure belongs to the iso6358 "
                         f"law (ISO 6358-1:2013); the {law} law has none")
    return b.add_restriction(PathSpec(
        name, node_a, node_b, _LAWS[law], flow.C or 0.0, flow.b or 0.0,
        flow.m if flow.m is not None else 0.5, flow.cracking or 0.0, flow.area or 0.0,
        flow.b_laminar if flow.b_laminar is not None else ctx.b_laminar, opening,
        one_way=one_way, spool=spool, spool_side=spool_side,
    ))


class ValveParams(Params):
    """A directional valve: flow of each path, switching time [s], and per-path overrides.

    ``leak`` is the leakage of every path, an ISO 6358 path of its own in parallel to
    it (``C`` and ``b``, or a catalogue form): a closed path passes it, an open one its
    flow and the leak's (a spool's clearance leaks whether or not the land is open).
    """

    type: str
    switching_time: TimeOrZero = 0.0
    flow: FlowPathParams
    paths: dict[str, FlowPathParams] = Field(default_factory=dict)
    leak: FlowPathParams | None = None

    @field_validator("type")
    @classmethod
    def _known_type(cls, value: str) -> str:
        valves = _catalogue()
        if value not in valves:
            raise ValueError(f"a valve type: {', '.join(valves)}")
        if valves[value].params_model is not cls:
            raise ValueError(f"a {value} is validated by "
                             f"{valves[value].params_model.__name__}, not {cls.__name__}")
        return value

    @model_validator(mode="after")
    def _paths_known_and_complete(self) -> ValveParams:
        valve = _catalogue()[self.type]
        for name in self.paths:
            if name not in valve.paths:
                raise ValueError(
                    f"unknown path '{name}' in 'paths'; a {self.type} has "
                    + ", ".join(valve.paths)
                )
        for name in valve.paths:
            _check_complete(_merged(self.flow, self.paths.get(name)), f"path {name}")
        return self


class TwoPositionParams(ValveParams):
    """A 4/2 or 5/2 valve: ``actuation`` bistable (default) or monostable.

    A monostable valve springs back to ``rest`` (default ``retract``) when its
    solenoid is off; a switch into ``rest`` takes ``switching_time_off`` [s]
    (default ``switching_time``).
    """

    actuation: Literal["bistable", "monostable"] = "bistable"
    rest: str | None = None
    switching_time_off: TimeOrZero | None = None

    @model_validator(mode="after")
    def _rest_of_a_monostable(self) -> TwoPositionParams:
        if self.actuation == "bistable":
            given = [k for k in ("rest", "switching_time_off") if k in self.model_fields_set]
            if given:
                raise ValueError(f"'{given[0]}' needs actuation = \"monostable\" (a bistable "
                                 "valve has no spring)")
        positions = _catalogue()[self.type].positions
        if self.rest is not None and self.rest not in positions:
            raise ValueError(f"rest = {self.rest!r}: a position of a {self.type}: "
                             + ", ".join(positions))
        return self


class Valve32Params(ValveParams):
    """A 3/2 valve, always monostable: ``normally`` closed (default) or open at rest.

    A switch into the rest position takes ``switching_time_off`` [s] (default
    ``switching_time``).
    """

    actuation: Literal["monostable"] = "monostable"
    normally: Literal["closed", "open"] = "closed"
    switching_time_off: TimeOrZero | None = None


VP = TypeVar("VP", bound=ValveParams)


class Valve(Component[VP]):
    """Base of the directional valves; subclasses list their paths and positions."""

    params_model: ClassVar[type[Params]] = ValveParams
    paths: ClassVar[dict[str, tuple[str, str]]]
    positions: ClassVar[dict[str, frozenset[str]]]

    def rest(self) -> str | None:
        """The rest (spring) position of a monostable valve; None when it has none."""
        return None

    def position_named(self, name: str) -> str:
        """The position a schedule's ``name`` stands for (see :meth:`schedule_names`)."""
        return self.schedule_names()[name]

    def switching_time_to(self, position: str) -> float:
        """Duration [s] of the opening ramps of a switch into ``position``."""
        return self.params.switching_time

    def schedule_names(self) -> dict[str, str]:
        """Every name a schedule may use, with the position it stands for.

        A monostable valve adds ``on`` (solenoid energised) and ``off`` (rest).
        """
        names = {pos: pos for pos in self.positions}
        rest = self.rest()
        if rest is not None:
            names["on"] = next(pos for pos in self.positions if pos != rest)
            names["off"] = rest
        return names

    def solenoids(self) -> dict[str, str]:
        """Every solenoid of the valve, with the position it selects when energised alone.

        A monostable valve has one, ``solenoid``; a spring-centred three-position valve
        and a bistable valve have one per outer position (``solenoid_extend``, ...).
        """
        rest = self.rest()
        if rest is not None:
            return {"solenoid": self.schedule_names()["on"]}
        return {f"solenoid_{pos}": pos for pos in self.positions
                if pos not in _CENTRES}

    def position_of(self, energised: set[str], current: str) -> str:
        """The position the valve takes with the solenoids in ``energised`` on.

        One solenoid on selects its position.  With none (or several) on, a monostable
        valve springs to its rest position, a spring-centred valve to its centre and a
        bistable valve stays where it is.
        """
        selected = [pos for name, pos in self.solenoids().items() if name in energised]
        if len(selected) == 1:
            return selected[0]
        rest = self.rest()
        if rest is not None:
            return rest
        centre = next((pos for pos in self.positions if pos in _CENTRES), None)
        return centre if centre is not None else current

    def _allowed(self, given: str | None = None) -> str:
        names = self.schedule_names()
        if self.rest() is None:
            text = f"a position of a {self.params.type}: {', '.join(names)}"
            if given in ("on", "off") and isinstance(self.params, TwoPositionParams):
                text += ' (on and off need actuation = "monostable")'
            return text
        listed = [n if n == pos else f"{n} (= {pos})" for n, pos in names.items()]
        return f"a position of a monostable {self.params.type}: {', '.join(listed)}"

    def path_flow(self, path: str) -> FlowPathParams:
        """Flow parameters of one path, the valve's ``flow`` with the path's overrides."""
        p = self.params
        return _merged(p.flow, p.paths.get(path))

    def openings(self, schedule: Schedule | None, source: str = "") -> dict[str, Breakpoints]:
        """Opening breakpoints of every path from the valve's schedule."""
        if schedule is None:
            raise InputError(f"schedule.{self.name}", None,
                             f"valve '{self.name}' needs a schedule (initial position and "
                             f"switches); positions: {', '.join(self.schedule_names())}",
                             source)
        names = self.schedule_names()
        for key, pos in [("initial", schedule.initial)] + [
            (f"switch[{i}].position", s.position) for i, s in enumerate(schedule.switch)
        ]:
            if pos not in names:
                raise InputError(f"schedule.{self.name}.{key}", pos, self._allowed(pos), source)
        times = [s.t for s in schedule.switch]
        if times != sorted(times):
            raise InputError(f"schedule.{self.name}.switch", times,
                             "switch times in increasing order", source)
        result: dict[str, Breakpoints] = {}
        for path in self.paths:
            def is_open(pos: str, path: str = path) -> float:
                return 1.0 if path in self.positions[pos] else 0.0

            bp: Breakpoints = [(0.0, is_open(names[schedule.initial]))]
            for sw in schedule.switch:
                target = names[sw.position]
                current = opening_at(bp, sw.t, left=False)
                bp = [pt for pt in bp if pt[0] < sw.t] + [(sw.t, current)]
                bp.append((sw.t + self.switching_time_to(target), is_open(target)))
            result[path] = bp
        return result

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        openings = self.openings(schedule)
        for path, (port_a, port_b) in self.paths.items():
            key = (f"components.{self.name}.paths.{path}" if path in self.params.paths
                   else f"components.{self.name}.flow")
            add_flow_path(b, f"{self.name}.{path}", node_of[port_a], node_of[port_b],
                          self.path_flow(path), ctx, openings[path], key=key)
        leak = self.params.leak
        if leak is not None:
            for path, (port_a, port_b) in self.paths.items():
                add_leak(b, f"{self.name}.{path}.leak", node_of[port_a], node_of[port_b],
                         leak, ctx, f"components.{self.name}.leak")


def add_leak(b: Builder, name: str, node_a: int, node_b: int, leak: FlowPathParams,
             ctx: ScenarioContext, key: str) -> int:
    """A leakage path, always open, between two nodes: ISO 6358 with the leak's ``C``
    and ``b`` (whatever the scenario's flow law: a clearance is no orifice of the seed's
    law)."""
    iso = leak if leak.law is not None else leak.model_copy(update={"law": "iso6358"})
    return add_flow_path(b, name, node_a, node_b, iso, ctx, [], key=key)


SP = TypeVar("SP", TwoPositionParams, Valve32Params)


class SpringValve(Valve[SP]):
    """A valve that may have a spring: a switch into its rest position takes
    ``switching_time_off`` [s] when that is given."""

    def switching_time_to(self, position: str) -> float:
        p = self.params
        if position == self.rest() and p.switching_time_off is not None:
            return p.switching_time_off
        return p.switching_time


class TwoPositionValve(SpringValve[TwoPositionParams]):
    """A 4/2 or 5/2 valve, bistable or monostable (spring return to ``rest``)."""

    params_model = TwoPositionParams

    def rest(self) -> str | None:
        p = self.params
        if p.actuation == "bistable":
            return None
        return p.rest or "retract"

