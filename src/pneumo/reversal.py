"""Continuous cycling: the seed's reversal of the valve at each stroke end.

The solver integrates until a piston flagged for reversal reaches an end stop
and hands back its state; here the valves that reverse on that piston get a
switch at that instant, the circuit's openings are rebuilt with it, and the
integration goes on from the same state.  The pieces are joined afterwards.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from pneumo.circuit.assembly import assemble
from pneumo.circuit.network import (
    CF_REVERSE,
    CF_STROKE,
    CI_STATE,
    Network,
    scheduled_openings,
)
from pneumo.components.base import Schedule, Switch
from pneumo.io.scenario import Scenario
from pneumo.solvers.base import RawSolution, Solver
from pneumo.solvers.kernel import EVL_CYL, segment_of

Piece = tuple[Network, RawSolution]


def run_with_reversals(scenario: Scenario, net: Network, solver: Solver, rtol: float,
                       max_step: float, max_steps: int
                       ) -> tuple[list[Piece], dict[str, Schedule]]:
    """Integrate ``net``, reversing valves at the stroke ends; the pieces and final schedules."""
    schedules = dict(scenario.schedule)
    left = {name: s.reverse.count for name, s in schedules.items() if s.reverse is not None}
    # a piston that bounces back onto the stop it just reversed at is not reversed again
    last_end: dict[str, bool] = {}
    pieces: list[Piece] = []
    while True:
        raw = solver.solve(net, rtol, max_step, max_steps)
        pieces.append((net, raw))
        if not raw.at_end_stop:
            return pieces, schedules
        c = int(raw.events[-1, EVL_CYL])
        cylinder = net.cyl_names[c]
        t_stop = float(raw.t[-1])
        extended = raw.y[-1, int(net.cyl_i[c, CI_STATE])] > 0.5 * net.cyl_f[c, CF_STROKE]
        for name, schedule in schedules.items():
            rev = schedule.reverse
            if rev is None or rev.cylinder != cylinder or left[name] == 0:
                continue
            if last_end.get(name) == extended:
                continue
            last_end[name] = extended
            position = rev.at_extended if extended else rev.at_retracted
            switches = sorted([*schedule.switch, Switch(t=t_stop, position=position)],
                              key=lambda s: s.t)
            schedules[name] = schedule.model_copy(update={"switch": switches})
            count = left[name]
            left[name] = None if count is None else count - 1
        rebuilt = assemble(dataclasses.replace(scenario, schedule=schedules))
        cyl_f = rebuilt.cyl_f.copy()
        more = any(schedules[n].reverse.cylinder == cylinder and left[n] != 0  # type: ignore[union-attr]
                   for n in left)
        if not more:
            cyl_f[c, CF_REVERSE] = 0.0
        net = continued(rebuilt, t_stop, raw.y[-1], raw.mode[-1], cyl_f)


def continued(net: Network, t0: float, y0: np.ndarray, mode0: np.ndarray,
              cyl_f: np.ndarray) -> Network:
    """``net`` starting at ``t0`` from state ``y0`` and modes ``mode0``."""
    s = segment_of(t0, net.seg_t, 0)
    seg_t = np.concatenate(([t0], net.seg_t[s + 1:]))
    seg_open = net.seg_open[s:].copy()
    seg_open[0, :, 0] = scheduled_openings(net.seg_t, net.seg_open, t0)
    return dataclasses.replace(net, seg_t=seg_t, seg_open=np.ascontiguousarray(seg_open),
                               y0=y0.copy(), mode0=mode0.copy(), cyl_f=cyl_f)


def joined(pieces: list[Piece], signals: list[tuple[np.ndarray, ...]]
           ) -> tuple[RawSolution, tuple[np.ndarray, ...]]:
    """One solution and one set of signals from consecutive pieces.

    Each piece after the first starts with the state its predecessor ended on;
    that duplicate record is dropped.
    """
    if len(pieces) == 1:
        return pieces[0][1], signals[0]
    raws = [raw for _, raw in pieces]

    def cat(arrays: list[np.ndarray]) -> np.ndarray:
        return np.ascontiguousarray(np.concatenate([arrays[0]] + [a[1:] for a in arrays[1:]]))

    stats: dict[str, int] = {}
    for raw in raws:
        for key, value in raw.stats.items():
            stats[key] = stats.get(key, 0) + value
    raw = RawSolution(
        t=cat([r.t for r in raws]), y=cat([r.y for r in raws]),
        mode=cat([r.mode for r in raws]),
        events=np.concatenate([r.events for r in raws]).reshape(-1, 6), stats=stats,
    )
    merged = tuple(cat([sig[i] for sig in signals]) for i in range(len(signals[0])))
    return raw, merged
