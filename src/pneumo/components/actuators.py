"""Cylinders (double-acting, and single-acting with spring return) and the load they move."""

from __future__ import annotations

import math
from typing import Any, ClassVar, Literal, TypeVar

from pydantic import model_validator

from pneumo.components.base import Builder, Component, Params, PathSpec, PortKind, ScenarioContext
from pneumo.components.thermal import ThermalParams, thermal_of
from pneumo.components.valves import FlowPathParams, _check_complete, add_flow_path, add_leak
from pneumo.params.quantities import (
    Coefficient,
    Energy,
    Force,
    ForceOrZero,
    Length,
    LengthOrZero,
    Mass,
    Pressure,
    Stiffness,
    StiffnessOrZero,
    Temperature,
    VelocityOrZero,
    Viscous,
    Volume,
)
from pneumo.physics.catalogue import B_NOZZLE_DEFAULT, conductance_from_area
from pneumo.physics.constants import G_N
from pneumo.physics.flow import LAW_ISO6358


class CushionParams(Params):
    """An adjustable air cushion at one end of a cylinder.

    Over the last ``length`` [m] of the stroke the spear (or cushion sleeve) of
    ``diameter`` [m] enters the cushion bore and shuts it over its ``taper`` [m]:
    the gas left in the chamber (its dead volume plus the piston area times
    ``length``) can then leave only through the ``needle`` valve to the port.
    A ``check`` valve lets air from the port into the chamber when the stroke
    starts (default: one way through the bore's own conductance).  The port's own
    passage holds ``port_volume`` [m^3].
    """

    length: Length
    diameter: Length
    needle: FlowPathParams
    check: FlowPathParams | None = None
    taper: Length = 1e-3
    port_volume: Volume = 1e-6

    @model_validator(mode="after")
    def _complete(self) -> CushionParams:
        if self.taper > self.length:
            raise ValueError(f"taper ({self.taper * 1e3:g} mm) must not exceed the cushion "
                             f"length ({self.length * 1e3:g} mm)")
        _check_complete(self.needle, "needle")
        if self.check is not None:
            _check_complete(self.check, "check")
        return self


class BumperParams(Params):
    """An elastic bumper in front of an end stop: ``thickness`` [m], ``stiffness``
    [N/m], ``damping`` [N s/m]."""

    thickness: Length
    stiffness: Stiffness
    damping: Viscous = 0.0


class CylinderParams(ThermalParams):
    """Double-acting cylinder.

    ``bore`` D and ``rod`` d [m], ``stroke`` [m], the dead volume of each chamber
    at its own end of stroke [m^3], the initial position ``x0`` [m] (0 fully
    retracted) and the initial chamber pressures [Pa abs] and temperatures [K].
    ``allowable_kinetic_energy`` [J], as ISO 15552 cylinders' catalogues publish
    it per bore, is checked against each run's impacts (not used by the physics).
    ``piston_leak`` is the piston seal's leakage between the chambers, an ISO 6358
    path that is always open (``C`` and ``b``, or a catalogue form).
    """

    type: Literal["cylinder"]
    bore: Length
    rod: Length
    stroke: Length
    dead_volume_A: Volume
    dead_volume_B: Volume
    x0: LengthOrZero = 0.0
    pA0: Pressure | None = None
    pB0: Pressure | None = None
    TA0: Temperature | None = None
    TB0: Temperature | None = None
    allowable_kinetic_energy: Energy | None = None
    cushion_A: CushionParams | None = None
    cushion_B: CushionParams | None = None
    bumper_A: BumperParams | None = None
    bumper_B: BumperParams | None = None
    piston_leak: FlowPathParams | None = None

    @model_validator(mode="after")
    def _geometry(self) -> CylinderParams:
        _check_geometry(self.bore, self.rod, self.stroke, self.x0)
        for side in ("A", "B"):
            cushion = getattr(self, f"cushion_{side}")
            bumper = getattr(self, f"bumper_{side}")
            if cushion is not None:
                if cushion.length >= self.stroke:
                    raise ValueError(f"cushion_{side}.length ({cushion.length * 1e3:g} mm) "
                                     f"must be shorter than the stroke "
                                     f"({self.stroke * 1e3:g} mm)")
                low = self.rod if side == "B" else 0.0
                if not low < cushion.diameter < self.bore:
                    what = "between the rod and the bore" if side == "B" else "below the bore"
                    raise ValueError(f"cushion_{side}.diameter ({cushion.diameter * 1e3:g} mm) "
                                     f"must lie {what} ({low * 1e3:g} to "
                                     f"{self.bore * 1e3:g} mm)")
            if bumper is not None and bumper.thickness >= self.stroke:
                raise ValueError(f"bumper_{side}.thickness ({bumper.thickness * 1e3:g} mm) "
                                 f"must be smaller than the stroke ({self.stroke * 1e3:g} mm)")
        return self


def _check_geometry(bore: float, rod: float, stroke: float, x0: float) -> None:
    if rod >= bore:
        raise ValueError(f"rod ({rod * 1e3:g} mm) must be smaller than bore ({bore * 1e3:g} mm)")
    if x0 > stroke:
        raise ValueError(f"x0 ({x0 * 1e3:g} mm) must lie within the stroke "
                         f"(0 to {stroke * 1e3:g} mm)")


CP = TypeVar("CP", bound=Params)


class Piston(Component[CP]):
    """Base of the cylinders: a piston whose rod carries a load; ``index`` is its body."""

    index: int = -1


class Cylinder(Piston[CylinderParams]):
    """Double-acting cylinder; chamber A on the cap side, B on the rod side."""

    type_name = "cylinder"
    params_model = CylinderParams
    ports: ClassVar[dict[str, PortKind]] = {
        "A": PortKind.GAS_VOLUME,
        "B": PortKind.GAS_VOLUME,
        "rod": PortKind.ROD,
    }

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        self.index = b.add_cylinder(self.name, p.bore, p.rod, p.stroke, p.x0, ctx.p_ambient)
        nodes = {}
        for side, V0, p0, T0 in (
            ("A", p.dead_volume_A, p.pA0, p.TA0),
            ("B", p.dead_volume_B, p.pB0, p.TB0),
        ):
            T = T0 if T0 is not None else ctx.T_ambient
            code, hA, T_wall = thermal_of(p, ctx, T)
            nodes[side] = b.add_chamber(
                f"{self.name}.{side}", self.index, side == "A", V0,
                p0 if p0 is not None else ctx.p_ambient, T, code, hA, T_wall,
            )
        for side, bumper in (("A", p.bumper_A), ("B", p.bumper_B)):
            if bumper is not None:
                b.add_bumper(self.index, side == "B", bumper.thickness, bumper.stiffness,
                             bumper.damping)
        if p.piston_leak is not None:
            # across the piston seal, between the chambers themselves (not a cushion's port)
            add_leak(b, f"{self.name}.piston_leak", nodes["A"], nodes["B"], p.piston_leak,
                     ctx, f"components.{self.name}.piston_leak")
        for side, cushion in (("A", p.cushion_A), ("B", p.cushion_B)):
            if cushion is not None:
                nodes[side] = self._cushion(b, ctx, side, cushion, nodes[side])
        return nodes

    def _cushion(self, b: Builder, ctx: ScenarioContext, side: str, cushion: CushionParams,
                 chamber: int) -> int:
        """The cushion at the end of chamber ``side``: the port's volume, the bore the
        spear shuts, the needle valve and the check valve; returns the port's node."""
        p = self.params
        p0 = getattr(p, f"p{side}0")
        T0 = getattr(p, f"T{side}0")
        T = T0 if T0 is not None else ctx.T_ambient
        code, hA, T_wall = thermal_of(p, ctx, T)
        port = b.add_volume(f"{self.name}.{side}_port", cushion.port_volume,
                            p0 if p0 is not None else ctx.p_ambient, T, code, hA, T_wall)
        if side == "A":  # the cap end: the spear on the piston enters the cap's bore
            x_open, x_shut = cushion.length, cushion.length - cushion.taper
            bore = math.pi * cushion.diameter ** 2 / 4.0
        else:  # the rod end: the sleeve on the rod enters the bore around it
            x_open = p.stroke - cushion.length
            x_shut = x_open + cushion.taper
            bore = math.pi * (cushion.diameter ** 2 - p.rod ** 2) / 4.0
        spear = b.add_spear(self.index, x_open, x_shut)
        C_bore = conductance_from_area(bore)
        key = f"components.{self.name}.cushion_{side}"
        b.add_restriction(PathSpec(
            f"{self.name}.{side}_bore", chamber, port, LAW_ISO6358, C_bore, B_NOZZLE_DEFAULT, 0.5,
            0.0, bore, ctx.b_laminar, [], spear=spear))
        add_flow_path(b, f"{self.name}.{side}_needle", chamber, port, _iso(cushion.needle),
                      ctx, [], key=f"{key}.needle")
        if cushion.check is not None:
            add_flow_path(b, f"{self.name}.{side}_check", port, chamber, _iso(cushion.check),
                          ctx, [], one_way=True, key=f"{key}.check")
        else:
            b.add_restriction(PathSpec(
                f"{self.name}.{side}_check", port, chamber, LAW_ISO6358, C_bore, B_NOZZLE_DEFAULT,
                0.5, 0.0, bore, ctx.b_laminar, [], one_way=True))
        return port


def _iso(flow: FlowPathParams) -> FlowPathParams:
    """A cushion's valve with no law of its own follows ISO 6358, whatever the scenario's."""
    return flow if flow.law is not None else flow.model_copy(update={"law": "iso6358"})


class SingleActingParams(ThermalParams):
    """Single-acting cylinder with spring return.

    Chamber A on the cap side drives the piston out; the rod side breathes to
    the ambient; a spring of ``spring_rate`` [N/m] with ``spring_preload`` [N]
    at x = 0 pushes it back.  Geometry as the double-acting cylinder.
    """

    type: Literal["cylinder_single"]
    bore: Length
    rod: Length
    stroke: Length
    dead_volume_A: Volume
    spring_rate: StiffnessOrZero = 0.0
    spring_preload: ForceOrZero = 0.0
    x0: LengthOrZero = 0.0
    pA0: Pressure | None = None
    TA0: Temperature | None = None

    @model_validator(mode="after")
    def _geometry(self) -> SingleActingParams:
        _check_geometry(self.bore, self.rod, self.stroke, self.x0)
        return self


class SingleActingCylinder(Piston[SingleActingParams]):
    """Single-acting cylinder: chamber A and a return spring; no chamber B."""

    type_name = "cylinder_single"
    params_model = SingleActingParams
    ports: ClassVar[dict[str, PortKind]] = {"A": PortKind.GAS_VOLUME, "rod": PortKind.ROD}

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        self.index = b.add_cylinder(self.name, p.bore, p.rod, p.stroke, p.x0, ctx.p_ambient)
        b.add_return_spring(self.index, p.spring_rate, p.spring_preload)
        T = p.TA0 if p.TA0 is not None else ctx.T_ambient
        code, hA, T_wall = thermal_of(p, ctx, T)
        node = b.add_chamber(f"{self.name}.A", self.index, True, p.dead_volume_A,
                             p.pA0 if p.pA0 is not None else ctx.p_ambient, T, code, hA,
                             T_wall)
        return {"A": node}


class LoadParams(Params):
    """Load on the rod.

    ``mass``: moving mass (piston and load) [kg]; ``force``: external force [N],
    positive against extension; friction: ``coulomb`` and ``static`` [N],
    ``viscous`` [N s/m], ``stribeck_velocity`` [m/s] (0: none), and the seed's
    mechanism friction ``mechanism_friction`` mu_mech, adding mu_mech m g to the
    Coulomb and static friction; the seed's load spring of ``spring_stiffness``
    Cs [N/m] that engages beyond ``spring_engage`` s_Cs [m].
    """

    type: Literal["load"]
    mass: Mass
    force: Force = 0.0
    coulomb: ForceOrZero = 0.0
    static: ForceOrZero | None = None
    viscous: Viscous = 0.0
    stribeck_velocity: VelocityOrZero = 0.0
    mechanism_friction: Coefficient = 0.0
    spring_stiffness: StiffnessOrZero = 0.0
    spring_engage: LengthOrZero = 0.0

    @model_validator(mode="after")
    def _static_not_below_coulomb(self) -> LoadParams:
        if self.static is not None and self.static < self.coulomb:
            raise ValueError(
                f"static friction ({self.static:g} N) must be at least the Coulomb friction "
                f"({self.coulomb:g} N)"
            )
        return self


class Load(Component[LoadParams]):
    """Moving mass, external force and friction acting on a cylinder's rod."""

    type_name = "load"
    params_model = LoadParams
    ports: ClassVar[dict[str, PortKind]] = {"rod": PortKind.ROD}

    def attach(self, b: Builder, cylinder: Piston[Any]) -> None:
        """Put this load on ``cylinder``'s rod."""
        p = self.params
        mechanism = p.mechanism_friction * p.mass * G_N
        static = p.static if p.static is not None else p.coulomb
        b.attach_load(cylinder.index, p.mass, p.coulomb + mechanism, static + mechanism,
                      p.viscous, p.force, p.stribeck_velocity, p.spring_stiffness,
                      p.spring_engage)
