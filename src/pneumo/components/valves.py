"""Directional control valves: each flow path a restriction whose opening follows the spool.

A valve is described by its paths (pairs of ports) and, for each named
position, the set of open paths.  A switch moves every path's opening
linearly from its old to its new value over the switching time (instant when
zero), the usual actuator model of Simscape's "Multiposition Valve Actuator".
"""

from __future__ import annotations

from typing import ClassVar, Literal

from pydantic import Field, model_validator

from pneumo.circuit.builder import Breakpoints, NetworkBuilder, opening_at
from pneumo.components.base import Component, Params, PortKind, ScenarioContext, Schedule
from pneumo.errors import InputError
from pneumo.params.quantities import (
    Area,
    Conductance,
    CriticalRatio,
    LaminarRatio,
    PressureDrop,
    SubsonicIndex,
    TimeOrZero,
)
from pneumo.physics.flow import LAW_ISO6358, LAW_NOZZLE, LAW_SEED

_LAWS = {"iso6358": LAW_ISO6358, "nozzle": LAW_NOZZLE, "seed": LAW_SEED}


class FlowPathParams(Params):
    """Flow characteristic of one path.

    ``iso6358`` (default) needs ``C`` and ``b`` (``m`` and ``cracking`` optional);
    ``nozzle`` and ``seed`` need the effective or flow ``area``.
    """

    law: Literal["iso6358", "nozzle", "seed"] | None = None
    C: Conductance | None = None
    b: CriticalRatio | None = None
    m: SubsonicIndex | None = None
    cracking: PressureDrop | None = None
    area: Area | None = None
    b_laminar: LaminarRatio | None = None


def _merged(default: FlowPathParams, override: FlowPathParams | None) -> FlowPathParams:
    if override is None:
        return default
    data = default.model_dump()
    data.update({k: getattr(override, k) for k in override.model_fields_set})
    return FlowPathParams.model_construct(**data)


def _check_complete(flow: FlowPathParams, where: str) -> None:
    law = flow.law or "iso6358"
    if law == "iso6358":
        for key in ("C", "b"):
            if getattr(flow, key) is None:
                raise ValueError(f"{where}: an iso6358 path needs '{key}'")
    elif flow.area is None:
        raise ValueError(f"{where}: a {law} path needs 'area'")


class ValveParams(Params):
    """A directional valve: flow of each path, switching time, and per-path overrides."""

    type: Literal["valve_5_2", "valve_5_3_closed"]
    switching_time: TimeOrZero = 0.0
    flow: FlowPathParams
    paths: dict[str, FlowPathParams] = Field(default_factory=dict)

    @model_validator(mode="after")
    def _paths_known_and_complete(self) -> ValveParams:
        valve = VALVES[self.type]
        for name in self.paths:
            if name not in valve.paths:
                raise ValueError(
                    f"unknown path '{name}' in 'paths'; a {self.type} has "
                    + ", ".join(valve.paths)
                )
        for name in valve.paths:
            _check_complete(_merged(self.flow, self.paths.get(name)), f"path {name}")
        return self


class Valve(Component[ValveParams]):
    """Base of the directional valves; subclasses list their paths and positions."""

    params_model = ValveParams
    paths: ClassVar[dict[str, tuple[str, str]]]
    positions: ClassVar[dict[str, frozenset[str]]]

    def path_flow(self, path: str) -> FlowPathParams:
        """Flow parameters of one path, the valve's ``flow`` with the path's overrides."""
        p = self.params
        return _merged(p.flow, p.paths.get(path))

    def openings(self, schedule: Schedule | None, source: str = "") -> dict[str, Breakpoints]:
        """Opening breakpoints of every path from the valve's schedule."""
        p = self.params
        if schedule is None:
            raise InputError(f"schedule.{self.name}", None,
                             f"valve '{self.name}' needs a schedule (initial position and "
                             f"switches); positions: {', '.join(self.positions)}", source)
        for key, pos in [("initial", schedule.initial)] + [
            (f"switch[{i}].position", s.position) for i, s in enumerate(schedule.switch)
        ]:
            if pos not in self.positions:
                raise InputError(f"schedule.{self.name}.{key}", pos,
                                 f"a position of a {p.type}: {', '.join(self.positions)}",
                                 source)
        times = [s.t for s in schedule.switch]
        if times != sorted(times):
            raise InputError(f"schedule.{self.name}.switch", times,
                             "switch times in increasing order", source)
        tau = p.switching_time
        result: dict[str, Breakpoints] = {}
        for path in self.paths:
            def is_open(pos: str, path: str = path) -> float:
                return 1.0 if path in self.positions[pos] else 0.0

            bp: Breakpoints = [(0.0, is_open(schedule.initial))]
            for sw in schedule.switch:
                current = opening_at(bp, sw.t, left=False)
                bp = [pt for pt in bp if pt[0] < sw.t] + [(sw.t, current)]
                bp.append((sw.t + tau, is_open(sw.position)))
            result[path] = bp
        return result

    def build_paths(
        self, b: NetworkBuilder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        openings = self.openings(schedule)
        for path, (port_a, port_b) in self.paths.items():
            f = self.path_flow(path)
            b.add_restriction(
                f"{self.name}.{path}", node_of[port_a], node_of[port_b],
                _LAWS[f.law or "iso6358"], f.C or 0.0, f.b or 0.0,
                f.m if f.m is not None else 0.5, f.cracking or 0.0, f.area or 0.0,
                f.b_laminar if f.b_laminar is not None else ctx.b_laminar, openings[path],
            )


_FIVE_PORTS: dict[str, PortKind] = {
    "P": PortKind.GAS_PATH,
    "A": PortKind.GAS_PATH,
    "B": PortKind.GAS_PATH,
    "RA": PortKind.GAS_PATH,
    "RB": PortKind.GAS_PATH,
}
_FIVE_PATHS = {"P_A": ("P", "A"), "B_RB": ("B", "RB"), "P_B": ("P", "B"), "A_RA": ("A", "RA")}
_EXTEND = frozenset({"P_A", "B_RB"})
_RETRACT = frozenset({"P_B", "A_RA"})


class Valve52(Valve):
    """5/2 valve: ``extend`` connects P to A and B to RB; ``retract`` P to B and A to RA."""

    type_name = "valve_5_2"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[dict[str, frozenset[str]]] = {"extend": _EXTEND, "retract": _RETRACT}


class Valve53Closed(Valve):
    """5/3 closed-centre valve: as the 5/2 plus ``centre`` with all ports blocked."""

    type_name = "valve_5_3_closed"
    ports = _FIVE_PORTS
    paths = _FIVE_PATHS
    positions: ClassVar[dict[str, frozenset[str]]] = {
        "extend": _EXTEND,
        "centre": frozenset(),
        "retract": _RETRACT,
    }


VALVES: dict[str, type[Valve]] = {v.type_name: v for v in (Valve52, Valve53Closed)}
