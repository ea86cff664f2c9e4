"""The 5/3 proportional directional valve: a spool set by a command, metering four paths.

A command ``u`` from -1 to 1 (the 0 to 10 V of an analogue input: ``u = U/5 V - 1``, 5 V
the centre) sets the spool position ``s`` through a second-order response (natural
frequency and damping ratio from the datasheet).  The four paths P-A, B-RB (opened by
``s > 0``) and P-B, A-RA (opened by ``s < 0``) are ISO 6358 restrictions with their
``C`` and ``b`` at full opening; their openings follow ``s`` through the linear
characteristic of :func:`pneumo.physics.spool.spool_opening` (overlap or underlap and a
centre leakage).  The spool's position and velocity are states of the plant; the
command is a runtime input, carried as the input opening ``o = (u + 1)/2 = U/10 V`` of
the valve's command channel (a path named ``command`` that passes no gas).
"""

from __future__ import annotations

import math
import re
from typing import Annotated, ClassVar

from pydantic import Field, model_validator

from pneumo.components.base import (
    Breakpoints,
    Builder,
    PathSpec,
    PortKind,
    ScenarioContext,
    Schedule,
    opening_at,
)
from pneumo.components.valves import Valve, ValveParams, add_flow_path
from pneumo.errors import InputError
from pneumo.params.quantities import _converter
from pneumo.physics.flow import LAW_LINEAR

Frequency = Annotated[float, _converter("frequency", 1e4, "100 Hz"), Field(gt=0)]
DampingRatio = Annotated[float, _converter("ratio"), Field(gt=0, le=10)]
Overlap = Annotated[float, _converter("ratio"), Field(ge=-0.5, le=0.5)]
Leakage = Annotated[float, _converter("ratio"), Field(ge=0, lt=1)]

#: the metering paths and the side of the spool travel that opens each
SIDES: dict[str, int] = {"P_A": 1, "B_RB": 1, "P_B": -1, "A_RA": -1}

_ALLOWED_COMMAND = ('a command from -1 to 1 as text, e.g. "0.5", or a voltage from 0 to '
                    '10 V, e.g. "7.5 V" (5 V is the centre)')
VOLTS = re.compile(r"^\s*([-+0-9.eE]+)\s*V\s*$")


def parse_command(text: str) -> float:
    """The command [-] a schedule's text gives: ``"0.5"`` (-1 to 1) or ``"7.5 V"`` (0 to
    10 V, ``u = U/5 V - 1``); ValueError for anything else."""
    volts = VOLTS.match(text)
    try:
        value = float(volts.group(1) if volts else text)
    except ValueError:
        raise ValueError(text) from None
    if volts:
        if not 0.0 <= value <= 10.0:
            raise ValueError(text)
        return value / 5.0 - 1.0
    if not (math.isfinite(value) and -1.0 <= value <= 1.0):
        raise ValueError(text)
    return value


class ProportionalValveParams(ValveParams):
    """A 5/3 proportional valve: ``flow`` (with per-path ``paths``) at full opening, the
    spool's ``natural_frequency`` [Hz] and ``damping_ratio`` [-], its ``overlap`` [-]
    (fraction of the travel, negative for underlap) and ``leakage`` [-] (opening of a
    closed path); ``switching_time`` [s] ramps the command between scheduled values."""

    natural_frequency: Frequency
    damping_ratio: DampingRatio = 0.7
    overlap: Overlap = 0.0
    leakage: Leakage = 0.0

    @model_validator(mode="after")
    def _leakage_not_leak(self) -> ProportionalValveParams:
        if self.leak is not None:
            raise ValueError("a proportional valve's leakage is 'leakage', the opening of a "
                             "closed path (a fraction of its flow, e.g. 0.005); 'leak' is the "
                             "parallel leakage path of an on/off valve")
        return self


class ProportionalValve53(Valve[ProportionalValveParams]):
    """5/3 proportional directional valve (closed centre when overlapped, e.g. Festo MPYE).

    Its schedule gives commands, not positions: ``initial = "0"`` or ``"5 V"``, and
    ``switch = [{t = 0.1, position = "0.6"}]``.  Its one position ``active`` has every
    metering path enabled; the spool does the metering.
    """

    type_name = "valve_5_3_proportional"
    params_model = ProportionalValveParams
    ports: ClassVar[dict[str, PortKind]] = {n: PortKind.GAS_PATH
                                            for n in ("P", "A", "B", "RA", "RB")}
    paths: ClassVar[dict[str, tuple[str, str]]] = {
        "P_A": ("P", "A"), "B_RB": ("B", "RB"), "P_B": ("P", "B"), "A_RA": ("A", "RA")}
    positions: ClassVar[dict[str, frozenset[str]]] = {"active": frozenset(SIDES)}

    def solenoids(self) -> dict[str, str]:
        """None: the command (``<name>.command``) moves the spool."""
        return {}

    def position_named(self, name: str) -> str:
        """Every command keeps the one position ``active``."""
        return "active"

    def position_of(self, energised: set[str], current: str) -> str:
        return "active"

    def command_breakpoints(self, schedule: Schedule | None, source: str = "") -> Breakpoints:
        """The command channel's input opening ``(u + 1)/2`` over time [-]: a step (or a
        ramp over ``switching_time``) at every switch; the centre without a schedule."""
        if schedule is None:
            return [(0.0, 0.5)]
        if schedule.reverse is not None:
            raise InputError(f"schedule.{self.name}.reverse", schedule.reverse.cylinder,
                             "no reversal for a proportional valve: schedule its commands",
                             source)

        def level(key: str, text: str) -> float:
            try:
                return 0.5 * (parse_command(text) + 1.0)
            except ValueError:
                raise InputError(f"schedule.{self.name}.{key}", text, _ALLOWED_COMMAND,
                                 source) from None

        times = [s.t for s in schedule.switch]
        if times != sorted(times):
            raise InputError(f"schedule.{self.name}.switch", times,
                             "switch times in increasing order", source)
        bp: Breakpoints = [(0.0, level("initial", schedule.initial))]
        ramp = self.params.switching_time
        for i, sw in enumerate(schedule.switch):
            target = level(f"switch[{i}].position", sw.position)
            current = opening_at(bp, sw.t, left=False)
            bp = [pt for pt in bp if pt[0] < sw.t] + [(sw.t, current), (sw.t + ramp, target)]
        return bp

    def openings(self, schedule: Schedule | None, source: str = "") -> dict[str, Breakpoints]:
        """Every metering path enabled throughout (the spool meters them)."""
        self.command_breakpoints(schedule, source)
        return {path: [(0.0, 1.0)] for path in self.paths}

    def build_paths(
        self, b: Builder, ctx: ScenarioContext, node_of: dict[str, int],
        schedule: Schedule | None,
    ) -> None:
        p = self.params
        # the command channel: a path from P to P that passes no gas; its input opening
        # is the command
        command = b.add_restriction(PathSpec(
            f"{self.name}.command", node_of["P"], node_of["P"], LAW_LINEAR, 0.0, 0.0, 0.5, 0.0, 0.0,
            ctx.b_laminar, self.command_breakpoints(schedule), gain=0.0))
        spool = b.add_spool(f"{self.name}.spool", command, 2.0 * math.pi * p.natural_frequency,
                            p.damping_ratio, p.overlap, p.leakage)
        for path, (port_a, port_b) in self.paths.items():
            key = (f"components.{self.name}.paths.{path}" if path in p.paths
                   else f"components.{self.name}.flow")
            add_flow_path(b, f"{self.name}.{path}", node_of[port_a], node_of[port_b],
                          self.path_flow(path), ctx, [(0.0, 1.0)], key=key, spool=spool,
                          spool_side=SIDES[path])
