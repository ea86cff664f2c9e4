"""The commanded valves as data: one small record per driver and the tables the loop core
moves (:mod:`pneumo.control.loop_core`: solenoid delay, spool travel, minimum on-time,
PWM, analogue outputs).

A :class:`Driver` says what it drives (its ``kind``), on which rows of the path table
(its ``edges``, the channels), in which row of the driver table; nothing reads a
driver's type, and a loop's commands come back as rows of its command log, turned
into named commands by :func:`valve_commands`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pneumo.circuit.network import Breakpoints
from pneumo.components.base import Component, Schedule
from pneumo.components.proportional import ProportionalValve53
from pneumo.components.regulator import Regulator
from pneumo.components.valves import Valve
from pneumo.control.loop_core import (
    LOG_DRIVER,
    LOG_POSITION,
    LOG_T,
    REGULATOR,
    SPOOL,
    SWITCHING,
    Drivers,
)

#: a driver's kind by name, as the driver table has it
KINDS = {"switching": SWITCHING, "spool": SPOOL, "regulator": REGULATOR}


@dataclass(frozen=True)
class Driver:
    """One commanded valve or regulator.

    ``kind`` is ``"switching"`` (a solenoid valve: its ``paths`` open by position),
    ``"spool"`` (a proportional valve: its one path is the command channel, the
    command -1..1 about its centre) or ``"regulator"`` (a proportional pressure
    regulator's command channel, 0..1).  ``codes`` gives the position each command
    code (+1, 0, -1) selects and ``initial`` the position at the start (a switching
    valve's), or the channel's opening at the start (an analogue driver's).
    """

    kind: str
    name: str
    row: int
    edges: tuple[int, ...]
    paths: tuple[str, ...]
    positions: tuple[str, ...] = ()
    codes: Mapping[int, str] = field(default_factory=dict)
    initial: str | float = 0.0

    @property
    def analogue(self) -> bool:
        """Whether the driver takes a continuous command (no solenoids)."""
        return self.kind != "switching"


def drivers_of(components: Mapping[str, Component[Any]], schedule: Mapping[str, Schedule],
               commanded: Sequence[str], path_indices: Any,
               openings: Sequence[Breakpoints]) -> list[Driver]:
    """The drivers of the ``commanded`` valves (chamber A's first), in that order.

    ``path_indices(name, paths)`` gives a valve's rows of the path table and
    ``openings`` every path's scheduled breakpoints (a command channel's first is its
    opening at the start).
    """
    from pneumo.control.config import command_codes

    out: list[Driver] = []
    for row, name in enumerate(commanded):
        valve = components[name]
        if isinstance(valve, ProportionalValve53 | Regulator):
            edge = path_indices(name, ["command"])[0]
            kind = "spool" if isinstance(valve, ProportionalValve53) else "regulator"
            out.append(Driver(kind, name, row, (edge,), ("command",),
                              initial=float(openings[edge][0][1])))
            continue
        assert isinstance(valve, Valve)
        codes = command_codes(valve)
        assert codes is not None  # checked with the scenario
        plan = schedule.get(name)
        initial = valve.schedule_names()[plan.initial] if plan else codes[-1]
        out.append(Driver("switching", name, row, tuple(path_indices(name, valve.paths)),
                          tuple(valve.paths), tuple(valve.positions), dict(codes), initial))
    return out


def driver_table(drivers: Sequence[Driver], components: Mapping[str, Component[Any]],
                 slots: Sequence[int]) -> Drivers:
    """The drivers as the loop core takes them; driver ``d`` is commanded by output slot
    ``slots[d]``."""
    n_drv = len(drivers)
    most_paths = max(len(d.paths) for d in drivers)
    most_positions = max(max(len(d.positions), 1) for d in drivers)
    edges = np.full((n_drv, most_paths), -1, dtype=np.int64)
    n_paths = np.zeros(n_drv, dtype=np.int64)
    pos_open = np.zeros((n_drv, most_positions, most_paths))
    pos_tau = np.zeros((n_drv, most_positions))
    code_pos = np.full((n_drv, 3), -1, dtype=np.int64)
    initial = np.zeros(n_drv, dtype=np.int64)
    kind = np.array([KINDS[d.kind] for d in drivers], dtype=np.int64)
    for d, driver in enumerate(drivers):
        n_paths[d] = len(driver.paths)
        edges[d, :len(driver.edges)] = driver.edges
        if driver.analogue:
            continue
        valve = components[driver.name]
        assert isinstance(valve, Valve)
        for j, position in enumerate(driver.positions):
            pos_tau[d, j] = valve.switching_time_to(position)
            for k, path in enumerate(driver.paths):
                pos_open[d, j, k] = 1.0 if path in valve.positions[position] else 0.0
        for code, position in driver.codes.items():
            code_pos[d, code + 1] = driver.positions.index(position)
        initial[d] = driver.positions.index(str(driver.initial))
    return Drivers(edges, n_paths, pos_open, pos_tau, code_pos, initial, kind,
                   np.array(slots, dtype=np.int64))


def initial_openings(openings: Sequence[Breakpoints], drivers: Sequence[Driver],
                     table: Drivers) -> list[Breakpoints]:
    """Every path's breakpoints at the start: its schedule's (fully open for none), a
    driven path's its driver's initial position or command from t = 0."""
    bp: list[Breakpoints] = [list(b) if b else [(0.0, 1.0)] for b in openings]
    for d, driver in enumerate(drivers):
        for k, e in enumerate(driver.edges):
            value = (float(driver.initial) if driver.analogue
                     else float(table.pos_open[d, table.initial[d], k]))
            bp[e] = [(0.0, value)]
    return bp


def track_arrays(bp: Sequence[Breakpoints], room: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Breakpoints as the fixed-size rows of :mod:`pneumo.control.track`, with ``room``
    for the switches to come on every path."""
    width = max(len(b) for b in bp) + room
    bp_t = np.zeros((len(bp), width))
    bp_v = np.zeros((len(bp), width))
    bp_n = np.array([len(b) for b in bp], dtype=np.int64)
    for e, points in enumerate(bp):
        for k, (t, value) in enumerate(points):
            bp_t[e, k], bp_v[e, k] = t, value
    return bp_t, bp_v, bp_n


def valve_commands(drivers: Sequence[Driver], log: np.ndarray
                   ) -> list[tuple[float, str, str]]:
    """The switching valves' commands, as (time [s], valve, position): each one's initial
    position at 0 s, then its switches in the log's order (analogue commands are their
    command channel's signal, not commands)."""
    out = []
    for d, driver in enumerate(drivers):
        if driver.analogue:
            continue
        out.append((0.0, driver.name, str(driver.initial)))
        for row in log[log[:, LOG_DRIVER] == d]:
            position = int(row[LOG_POSITION])
            if position >= 0:
                out.append((float(row[LOG_T]), driver.name, driver.positions[position]))
    return out


def switch_count(log: np.ndarray) -> int:
    """How many valve switches the command log holds."""
    return int(np.count_nonzero(log[:, LOG_POSITION] >= 0)) if log.size else 0
