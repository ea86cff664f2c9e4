"""The pressure reducing valve (regulator) with its own dynamics, as the seed models it.

A direct-acting, non-relieving regulator: a poppet opens the seat between the
inlet and the working chamber; the set spring pushes it open, the working
chamber's pressure on the diaphragm pushes it closed.  Its states are the gas
in the working chamber (mass and energy, so its pressure and temperature) and
the poppet's lift and velocity; the flow through the seat is the isentropic
nozzle's, choked where the pressure ratio demands.  At zero flow the poppet
closes with the outlet at the set pressure; under flow it must open, and the
outlet droops by ``spring_rate * lift / A_diaphragm``.

A relieving regulator (the default, and the common kind) vents its outlet when
it rises above the set pressure: the outlet pressure presses the poppet into its
seat, and that penetration opens a relief orifice to the atmosphere, fully once
it reaches ``relief_travel``.  So an outlet pushed above p_set (an overshoot
while filling, a load pushing air back) returns to p_set.
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

from pydantic import model_validator

from pneumo.components.base import (
    Breakpoints,
    Builder,
    Component,
    PathSpec,
    PortKind,
    ScenarioContext,
    Schedule,
    opening_at,
)
from pneumo.components.proportional import VOLTS, DampingRatio, Frequency
from pneumo.components.thermal import ThermalParams, thermal_of
from pneumo.errors import InputError
from pneumo.params.quantities import (
    Fraction,
    Length,
    Mass,
    Pressure,
    Stiffness,
    Viscous,
    Volume,
    to_si,
)
from pneumo.physics.flow import LAW_LINEAR, LAW_NOZZLE


class RegulatorParams(ThermalParams):
    """Pressure reducing valve.

    Defaults describe a 1/4" direct-acting regulator: 6 mm seat, 40 mm diaphragm,
    20 N/mm springs (0.16 bar droop per mm of lift), a 30 g moving element and a
    30 cm^3 working chamber.  The damping, 300 N s/m, overdamps the poppet (time
    constant c/k = 15 ms): at 60 N s/m the regulator hums at about 200 Hz when it
    feeds a volume as small as its own chamber.
    ``mode = "fixed"`` is the seed's ``p_set_fix`` switch: the outlet is an ideal
    source at ``p_set`` and the dynamics are off.

    ``mode = "proportional"`` is a proportional pressure regulator: a command of 0 to
    10 V sets the pressure from the ambient (0 V) to ``p_set`` (10 V), the set point
    following the command as a second-order system of natural frequency
    ``bandwidth`` [Hz] and damping ratio ``setpoint_damping`` [-]; its schedule gives
    the commands (``"7.5 V"`` or a pressure, ``"3 bar gauge"``).  Its chamber starts at
    ``p_initial``, default the ambient.
    """

    type: Literal["regulator"]
    p_set: Pressure
    mode: Literal["dynamic", "fixed", "proportional"] = "dynamic"
    bandwidth: Frequency | None = None
    setpoint_damping: DampingRatio = 1.0
    seat_diameter: Length = 6e-3
    discharge_coefficient: Fraction = 0.8
    lift_max: Length | None = None
    diaphragm_diameter: Length = 40e-3
    spring_rate: Stiffness = 20e3
    moving_mass: Mass = 0.03
    damping: Viscous = 300.0
    chamber_volume: Volume = 30e-6
    contact_stiffness: Stiffness = 1e7
    contact_damping: Viscous = 500.0
    relieving: bool = True
    relief_diameter: Length = 1.5e-3
    relief_travel: Length = 2e-6
    p_initial: Pressure | None = None

    @model_validator(mode="after")
    def _bandwidth_of_a_proportional_one(self) -> RegulatorParams:
        if self.mode == "proportional" and self.bandwidth is None:
            raise ValueError('mode = "proportional" needs \'bandwidth\' (the set point\'s '
                             'natural frequency, e.g. "20 Hz")')
        if self.mode != "proportional" and self.bandwidth is not None:
            raise ValueError('\'bandwidth\' belongs to mode = "proportional"')
        return self

    @model_validator(mode="after")
    def _seat_inside_diaphragm(self) -> RegulatorParams:
        if self.seat_diameter >= self.diaphragm_diameter:
            raise ValueError(
                f"seat_diameter ({self.seat_diameter * 1e3:g} mm) must be smaller than "
                f"diaphragm_diameter ({self.diaphragm_diameter * 1e3:g} mm)"
            )
        return self


def setpoint_of(text: str, p_set: float, p0: float) -> float:
    """The command channel's opening o = U/10 V [-] a regulator's schedule text gives:
    ``"7.5 V"`` (0 to 10 V) or a set pressure from the ambient ``p0`` to ``p_set`` [Pa];
    ValueError for anything else."""
    volts = VOLTS.match(text)
    if volts:
        value = float(volts.group(1))
        if not 0.0 <= value <= 10.0:
            raise ValueError(text)
        return value / 10.0
    o = (to_si(text, "pressure", p0) - p0) / (p_set - p0)
    if not -1e-12 <= o <= 1.0 + 1e-12:
        raise ValueError(text)
    return min(1.0, max(0.0, o))


def full_lift(seat_diameter: float) -> float:
    r"""Lift at which the curtain area :math:`\pi d y` equals the seat area :math:`\pi d^2/4`.

    Parameters
    ----------
    seat_diameter : float
        Seat bore [m]

    Returns
    -------
    float
        Lift [m]

    Examples
    --------
    >>> full_lift(6e-3)
    0.0015
    """
    return 0.25 * seat_diameter


class Regulator(Component[RegulatorParams]):
    """Pressure reducing valve: ``in`` from the supply, ``out`` its working chamber."""

    type_name = "regulator"
    params_model = RegulatorParams
    ports: ClassVar[dict[str, PortKind]] = {"in": PortKind.GAS_PATH, "out": PortKind.GAS_VOLUME}
    body: int = -1
    vent: int = -1

    def build_volumes(self, b: Builder, ctx: ScenarioContext) -> dict[str, int]:
        p = self.params
        if p.mode == "fixed":
            return {"out": b.add_reservoir(self.name, p.p_set, ctx.T_ambient)}
        code, hA, T_wall = thermal_of(p, ctx, ctx.T_ambient)
        p_start = p.p_initial if p.p_initial is not None else (
            ctx.p_ambient if p.mode == "proportional" else p.p_set)
        if p.relieving:
            self.vent = b.add_reservoir(f"{self.name}.vent", ctx.p_ambient, ctx.T_ambient)
        return {"out": b.add_volume(self.name, p.chamber_volume, p_start, ctx.T_ambient, code,
                                    hA, T_wall)}

    def takes_commands(self) -> bool:
        """A proportional regulator's schedule gives its commands."""
        return self.params.mode == "proportional"

    def command_breakpoints(self, schedule: Schedule | None, p0: float) -> Breakpoints:
        """The command channel's input opening U/10 V over time [-]: a step at every switch;
        0 V (the ambient) without a schedule."""
        if schedule is None:
            return [(0.0, 0.0)]
        allowed = (f'a command from 0 to 10 V, e.g. "7.5 V", or a set pressure from the '
                   f'ambient to p_set ({self.params.p_set / 1e5:g} bar abs), e.g. "3 bar gauge"')

        def level(key: str, text: str) -> float:
            try:
                return setpoint_of(text, self.params.p_set, p0)
            except ValueError:
                raise InputError(f"schedule.{self.name}.{key}", text, allowed) from None

        if schedule.reverse is not None:
            raise InputError(f"schedule.{self.name}.reverse", schedule.reverse.cylinder,
                             "no reversal for a regulator: schedule its commands")
        times = [s.t for s in schedule.switch]
        if times != sorted(times):
            raise InputError(f"schedule.{self.name}.switch", times,
                             "switch times in increasing order")
        bp: Breakpoints = [(0.0, level("initial", schedule.initial))]
        for i, sw in enumerate(schedule.switch):
            target = level(f"switch[{i}].position", sw.position)
            bp = [pt for pt in bp if pt[0] < sw.t] + [(sw.t, opening_at(bp, sw.t, left=False)),
                                                       (sw.t, target)]
        return bp

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        p = self.params
        if p.mode == "fixed":
            return
        diaphragm = 0.25 * math.pi * p.diaphragm_diameter**2
        lift_open = full_lift(p.seat_diameter)
        lift_max = p.lift_max if p.lift_max is not None else lift_open
        # closed exactly at the set pressure: F_set = (p_set - p0) A_diaphragm
        F_set = (p.p_set - ctx.p_ambient) * diaphragm
        setpoint = -1
        if p.mode == "proportional":
            # the command channel (a path from the inlet to itself that passes no gas)
            # carries o = U/10 V; the set point s follows u = 2 o - 1, the set force
            # F_set (s + 1)/2
            bp = self.command_breakpoints(schedule, ctx.p_ambient)
            command = b.add_restriction(PathSpec(
                f"{self.name}.command", node_of["in"], node_of["in"], LAW_LINEAR, 0.0, 0.0, 0.5,
                0.0, 0.0, ctx.b_laminar, bp, gain=0.0))
            assert p.bandwidth is not None
            setpoint = b.add_spool(f"{self.name}.setpoint", command,
                                   2.0 * math.pi * p.bandwidth, p.setpoint_damping, 0.0, 0.0,
                                   s0=2.0 * bp[0][1] - 1.0)
        elif schedule is not None:
            raise InputError(f"schedule.{self.name}", None, 'a schedule of commands belongs '
                             'to a regulator of mode = "proportional"')
        self.body = b.add_poppet(
            f"{self.name}.poppet", node_of["out"], node_of["in"], p.moving_mass, p.damping,
            diaphragm, F_set, p.spring_rate, lift_max, p.contact_stiffness, p.contact_damping,
            ctx.p_ambient, setpoint=setpoint,
        )
        seat = 0.25 * math.pi * p.seat_diameter**2
        b.add_restriction(PathSpec(
            f"{self.name}.seat", node_of["in"], node_of["out"], LAW_NOZZLE, 0.0, 0.0, 0.5, 0.0,
            p.discharge_coefficient * seat, ctx.b_laminar, [], driver=self.body,
            full_lift=lift_open,
        ))
        if p.relieving:
            # a negative full lift: the relief opens as the poppet is pressed into its seat
            relief = 0.25 * math.pi * p.relief_diameter**2
            b.add_restriction(PathSpec(
                f"{self.name}.relief", node_of["out"], self.vent, LAW_NOZZLE, 0.0, 0.0, 0.5,
                0.0, p.discharge_coefficient * relief, ctx.b_laminar, [], one_way=True,
                driver=self.body, full_lift=-p.relief_travel,
            ))
