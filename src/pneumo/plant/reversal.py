"""Scheduled runs and continuous cycling: the seed's reversal of the valve at each stroke end.

The solver integrates under the schedules' openings until a piston flagged for
reversal reaches an end stop and hands back its state; the valves that reverse on
that piston get a switch at that instant on the opening track (their paths ramp
to the new position), and the integration goes on from the same state under the
track's openings.  Nothing is assembled again: a reversal costs the same however
many came before.  The pieces are joined afterwards.
"""

from __future__ import annotations

import dataclasses

from pneumo.circuit.layout import Inputs
from pneumo.circuit.network import CF_REVERSE, CF_STROKE, CI_STATE, Network
from pneumo.circuit.openings import OpeningTrack
from pneumo.components.base import Schedule, Switch
from pneumo.components.valves import Valve
from pneumo.solvers.base import RawSolution, Solver
from pneumo.solvers.kernel import EVL_CYL
from pneumo.solvers.pieces import Piece

#: a stretch of a run: the inputs it was integrated under and its solution


def solve_scheduled(solver: Solver, net: Network, rtol: float, max_step: float,
                    max_steps: int = 2_000_000) -> RawSolution:
    """Integrate ``net`` from its initial state under its schedules' openings to its end
    (or to the first end stop flagged for reversal)."""
    u = Inputs(*net.scheduled_segments(0.0, net.t_end), net.force)
    return solver.solve(net, u, net.y0, net.initial_mode(), 0.0, net.t_end, rtol, max_step,
                        max_steps)


class Reversals:
    """The seed's reversal at the stroke ends, as a driver of the opening track.

    Parameters
    ----------
    net : Network
        The plant.
    schedules : dict
        Every valve's schedule; those with a ``reverse`` table reverse.
    valves : dict
        The valve components, by name.
    """

    def __init__(self, net: Network, schedules: dict[str, Schedule], valves: dict[str, Valve]):
        self.net = net
        self.valves = valves
        self.schedules = dict(schedules)
        self.left = {name: s.reverse.count for name, s in schedules.items()
                     if s.reverse is not None}
        # a piston that bounces back onto the stop it just reversed at is not reversed again
        self.last_end: dict[str, bool] = {}

    def copy(self) -> Reversals:
        """An independent copy (for a snapshot)."""
        other = Reversals(self.net, {}, self.valves)
        other.schedules = dict(self.schedules)
        other.left = dict(self.left)
        other.last_end = dict(self.last_end)
        return other

    def at_end_stop(self, raw: RawSolution, track: OpeningTrack) -> Network:
        """Switch the valves that reverse on the piston ``raw`` ended on; returns the plant
        to go on with (its reversal flag cleared when no reversal is left)."""
        net = self.net
        c = int(raw.events[-1, EVL_CYL])
        cylinder = net.cyl_names[c]
        t = float(raw.t[-1])
        extended = raw.y[-1, int(net.cyl_i[c, CI_STATE])] > 0.5 * net.cyl_f[c, CF_STROKE]
        for name, schedule in self.schedules.items():
            rev = schedule.reverse
            if rev is None or rev.cylinder != cylinder or self.left[name] == 0:
                continue
            if self.last_end.get(name) == extended:
                continue
            self.last_end[name] = extended
            position = rev.at_extended if extended else rev.at_retracted
            valve = self.valves[name]
            track.switch(net.path_indices(name, valve.paths), valve,
                         valve.schedule_names()[position], t)
            switches = sorted([*schedule.switch, Switch(t=t, position=position)],
                              key=lambda s: s.t)
            self.schedules[name] = schedule.model_copy(update={"switch": switches})
            count = self.left[name]
            self.left[name] = None if count is None else count - 1
        more = any(self.schedules[n].reverse.cylinder == cylinder  # type: ignore[union-attr]
                   and self.left[n] != 0 for n in self.left)
        if not more:
            cyl_f = net.cyl_f.copy()
            cyl_f[c, CF_REVERSE] = 0.0
            self.net = dataclasses.replace(net, cyl_f=cyl_f)
        track.forget_before(t)
        return self.net


def run_with_reversals(net: Network, schedules: dict[str, Schedule], valves: dict[str, Valve],
                       solver: Solver, rtol: float, max_step: float, max_steps: int
                       ) -> tuple[list[Piece], dict[str, Schedule]]:
    """Integrate ``net`` under its schedules, reversing valves at the stroke ends; the
    pieces and the schedules with the reversals' switches."""
    track = OpeningTrack(net.openings)
    reversals = Reversals(net, schedules, valves)
    pieces: list[Piece] = []
    u = Inputs(*net.scheduled_segments(0.0, net.t_end), net.force)
    y, mode, t = net.y0, net.initial_mode(), 0.0
    while True:
        raw = solver.solve(net, u, y, mode, t, net.t_end, rtol, max_step, max_steps)
        pieces.append((u, raw))
        if not raw.at_end_stop:
            return pieces, reversals.schedules
        net = reversals.at_end_stop(raw, track)
        t = float(raw.t[-1])
        u = Inputs(*track.segments(t, net.t_end), net.force)
        y, mode = raw.y[-1], raw.mode[-1]
