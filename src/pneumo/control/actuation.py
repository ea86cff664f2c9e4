"""From controller commands to valve openings: solenoid delay, spool travel, minimum
on-time and PWM, as ramps on the plant's opening track; a proportional valve's spool
command as a step of its command channel."""

from __future__ import annotations

from typing import Any

import numpy as np

from pneumo.circuit.openings import OpeningTrack
from pneumo.components.base import Component
from pneumo.components.valves import Valve


class ValveDriver:
    """One solenoid valve under control: it moves its paths' openings on the plant's
    opening track as commanded."""

    def __init__(self, valve: Valve[Any], edges: list[int], codes: dict[int, str],
                 initial: str, delay: float, min_on: float):
        self.valve = valve
        self.edges = edges
        self.paths = list(valve.paths)
        self.delay = delay
        self.min_on = min_on
        self.position = initial
        self.initial = initial
        self.since = -np.inf
        self.switches = 0
        self.log: list[tuple[float, str]] = []
        #: the position each command code (+1, 0, -1) selects
        self.codes = codes
        self.track: OpeningTrack | None = None

    def _open(self, path: str, position: str) -> float:
        return 1.0 if path in self.valve.positions[position] else 0.0

    def bind(self, track: OpeningTrack) -> None:
        """Drive ``track`` from now on, starting in the initial position."""
        self.track = track
        for e, path in zip(self.edges, self.paths, strict=True):
            track.set(e, [(0.0, self._open(path, self.initial))])

    def command(self, t: float, position: str | None, force: bool = False) -> None:
        """Tell the valve at ``t`` to go to ``position``; the spool starts after the delay."""
        if position is None or position == self.position:
            return
        if not force and t - self.since < self.min_on:
            return
        assert self.track is not None, "bind the driver to an opening track first"
        self.position = position
        self.since = t
        self.switches += 1
        self.log.append((t, position))
        self.track.switch(self.edges, self.valve, position, t + self.delay)


class SpoolDriver:
    """A proportional valve or pressure regulator under control: each command sets the
    component's command channel (its analogue 0 to 10 V input).

    A valve's command ``u`` [-] (clipped to -1 to 1: the input as ``U/5 V - 1``) steps
    the channel to the input opening ``(u + 1)/2``; a regulator's (``centred`` False,
    clipped to 0 to 1: ``U/10 V``) to ``u``; after the ``delay`` [s] of the analogue
    output.  The spool, or the regulator's set point, follows through its own
    second-order response (the plant's states).  A switching controller's +1, 0, -1
    open a valve's spool fully to either side or centre it.
    """

    def __init__(self, valve: Component[Any], edge: int, initial: float, delay: float,
                 centred: bool = True):
        self.valve = valve
        #: whether a command of 0 is the middle of the input (a valve's centre)
        self.centred = centred
        self.edges = [edge]
        #: the command channel, a path from P to P that passes no gas
        self.paths = ["command"]
        self.delay = delay
        self.initial = initial
        #: the input opening last commanded (None before the first command)
        self.level: float | None = None
        self.switches = 0
        self.log: list[tuple[float, str]] = []
        self.track: OpeningTrack | None = None

    def bind(self, track: OpeningTrack) -> None:
        """Drive ``track`` from now on, starting at the initial command."""
        self.track = track
        self.level = None
        track.set(self.edges[0], [(0.0, self.initial)])

    def command(self, t: float, u: float) -> None:
        """Set the spool command ``u`` [-] at ``t`` [s]; it reaches the valve after the delay."""
        if self.centred:
            level = 0.5 * (min(1.0, max(-1.0, float(u))) + 1.0)
        else:
            level = min(1.0, max(0.0, float(u)))
        if level == self.level:
            return
        assert self.track is not None, "bind the driver to an opening track first"
        self.level = level
        self.track.ramp(self.edges[0], t + self.delay, 0.0, level)
