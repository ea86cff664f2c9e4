"""The plant stepped from outside: named inputs and outputs, ``step``, snapshots.

A :class:`Plant` holds the integration's state between calls.  ``step(dt, inputs)``
holds the inputs for ``dt`` (a zero-order hold, as a PLC's outputs) and returns the
outputs at its end.  It takes the very steps one long run would take: the
trajectory stops before a step that would cross the requested time and goes on
from there at the next call; the outputs come from a look-ahead that lands on the
requested time.  When the inputs change, the look-ahead becomes the trajectory
(the switch time is a boundary, as a schedule's switch is in a run).  Stepping a
scenario with its own schedule's commands therefore gives the figures of
:meth:`pneumo.Simulation.run`.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.layout import Inputs
from pneumo.circuit.openings import OpeningTrack
from pneumo.components.actuators import Piston
from pneumo.components.proportional import ProportionalValve53
from pneumo.components.regulator import Regulator
from pneumo.components.valves import Valve
from pneumo.errors import InputError
from pneumo.io.scenario import Scenario
from pneumo.plant.recording import record
from pneumo.plant.reversal import Reversals
from pneumo.results.result import Command, Result
from pneumo.solvers import get_solver
from pneumo.solvers.base import RawSolution, Solver
from pneumo.solvers.pieces import Piece, joined, joined_forces

#: a step shorter than this is refused: below it the time grid meets round-off [s]
MIN_STEP = 1e-9


@dataclass(frozen=True)
class Channel:
    """One input or output of the plant: name, unit and meaning."""

    name: str
    unit: str
    doc: str


@dataclass
class _Solenoids:
    """The solenoids of one valve and the position they hold it in."""

    valve: Valve[Any]
    energised: set[str]
    position: str


@dataclass
class _State:
    """Everything that changes while the plant runs (what a snapshot copies)."""

    t: float
    y: np.ndarray
    mode: np.ndarray
    h: float
    fresh: bool
    t_user: float
    track: OpeningTrack
    force: np.ndarray
    values: dict[str, float]
    solenoids: dict[str, _Solenoids]
    reversals: Reversals | None
    net: nw.Network
    pieces: list[Piece]
    ahead: Piece | None
    commands: list[Command]
    steps: int
    #: where the run last went on afresh (0, or the last end stop) [s]
    anchor: float = 0.0

    def copy(self) -> _State:
        return _State(
            self.t, self.y.copy(), self.mode.copy(), self.h, self.fresh, self.t_user,
            self.track.copy(), self.force.copy(), dict(self.values),
            {n: _Solenoids(s.valve, set(s.energised), s.position)
             for n, s in self.solenoids.items()},
            self.reversals.copy() if self.reversals is not None else None, self.net,
            list(self.pieces), self.ahead, list(self.commands), self.steps, self.anchor)


class Snapshot:
    """A plant's state at one instant, for :meth:`Plant.restore`."""

    def __init__(self, state: _State):
        self._state = state.copy()

    @property
    def t(self) -> float:
        """Time of the snapshot [s]."""
        return self._state.t_user


class Plant:
    """A scenario's plant as a system with inputs, stepped from outside.

    Parameters
    ----------
    scenario : Scenario
        The validated scenario.
    network : Network
        Its assembled plant.
    follow_schedule : bool
        Drive the valves from the scenario's schedules (and their stroke-end
        reversal) as :meth:`Simulation.run` does; the inputs then override them from
        the moment they are given.  Without it the valves hold their initial
        positions until commanded.
    solver : str, optional
        ``fast`` (default) or ``reference``.
    """

    def __init__(self, scenario: Scenario, network: nw.Network, follow_schedule: bool = True,
                 solver: str | None = None):
        self.scenario = scenario
        self.net = network
        settings = scenario.simulation
        self.solver: Solver = get_solver(solver or settings.solver)
        self.rtol = settings.rtol
        self.max_step = settings.max_step or settings.t_end / 100.0
        self.max_steps = settings.max_steps
        self.follow_schedule = follow_schedule
        comps = scenario.components
        self.valves = {n: c for n, c in comps.items() if isinstance(c, Valve)}
        self._edge = {name: e for e, name in enumerate(self.net.edge_names)}
        self._pistons = {n: c.index for n, c in comps.items() if isinstance(c, Piston)}
        #: the proportional regulators, commanded by a voltage
        self._commanded = [n for n, c in comps.items()
                           if isinstance(c, Regulator) and c.takes_commands()]
        self.inputs: dict[str, Channel] = self._input_channels()
        self.outputs: dict[str, Channel] = self._output_channels()
        self._cached: tuple[tuple[Any, ...], Inputs] | None = None
        self._state = self._initial()

    # ------------------------------------------------------------------ channels
    def _input_channels(self) -> dict[str, Channel]:
        channels: dict[str, Channel] = {}
        for name, valve in self.valves.items():
            for sol, position in valve.solenoids().items():
                channels[f"{name}.{sol}"] = Channel(
                    f"{name}.{sol}", "-", f"solenoid of {name}: 1 energised (selects "
                    f"{position}), 0 off")
            proportional = isinstance(valve, ProportionalValve53)
            for path in valve.paths:
                channels[f"{name}.{path}.opening"] = Channel(
                    f"{name}.{path}.opening", "-", f"opening of path {path} of {name}, 0 "
                    "closed to 1 open " + ("(a gate on it, 1 by default: the spool's opening "
                                           "is multiplied by it)" if proportional else
                                           "(a proportional command; overrides the "
                                           "solenoids until they change)"))
            if isinstance(valve, ProportionalValve53):
                channels[f"{name}.command"] = Channel(
                    f"{name}.command", "-", f"spool command of {name}, -1 (fully P-B) to 1 "
                    "(fully P-A), 0 centred: the 0-10 V input as U/5 V - 1")
        for name in self._commanded:
            channels[f"{name}.voltage"] = Channel(
                f"{name}.voltage", "V", f"command of the proportional regulator {name}, 0 V "
                "(ambient) to 10 V (its p_set)")
        for name in self._pistons:
            channels[f"{name}.F_load"] = Channel(
                f"{name}.F_load", "N", f"external load force on {name}'s rod, against "
                "extension")
        return channels

    def _output_channels(self) -> dict[str, Channel]:
        channels: dict[str, Channel] = {}
        for name in self.net.poppet_names:
            channels[f"{name}.lift"] = Channel(f"{name}.lift", "m", "poppet lift")
        for c in range(self.net.spool_i.shape[0]):
            sx = int(self.net.spool_i[c, nw.OI_STATE])
            if sx >= 0:
                name = self.net.state_names[sx]
                channels[name] = Channel(name, "-", "proportional valve spool position, -1 "
                                         "to 1")
        for name in self.net.cyl_names:
            channels[f"{name}.x"] = Channel(f"{name}.x", "m", "piston position")
            channels[f"{name}.v"] = Channel(f"{name}.v", "m/s", "piston velocity")
        for i, name in enumerate(self.net.node_names):
            if int(self.net.node_i[i, nw.NI_KIND]) == nw.RESERVOIR:
                continue
            channels[f"{name}.p"] = Channel(f"{name}.p", "Pa", "absolute pressure")
            channels[f"{name}.T"] = Channel(f"{name}.T", "K", "gas temperature")
        return channels

    # ------------------------------------------------------------------ state
    def _initial(self) -> _State:
        net = self.net
        schedules = self.scenario.schedule
        track = OpeningTrack(net.openings)
        solenoids: dict[str, _Solenoids] = {}
        for name, valve in self.valves.items():
            schedule = schedules.get(name)
            position = (valve.position_named(schedule.initial) if schedule is not None
                        else next(iter(valve.positions)))
            on = {sol for sol, pos in valve.solenoids().items() if pos == position}
            solenoids[name] = _Solenoids(valve, on, position)
            if not self.follow_schedule:
                for path in valve.paths:
                    e = self._edge[f"{name}.{path}"]
                    track.set(e, [(0.0, 1.0 if path in valve.positions[position] else 0.0)])
        values = {key: float(on) for name, s in solenoids.items()
                  for key, on in ((f"{name}.{sol}", sol in s.energised)
                                  for sol in s.valve.solenoids())}
        for name, valve in self.valves.items():
            if isinstance(valve, ProportionalValve53):
                e = self._edge[f"{name}.command"]
                if not self.follow_schedule:
                    track.set(e, [(0.0, net.openings[e][0][1])])
                values[f"{name}.command"] = 2.0 * net.openings[e][0][1] - 1.0
        for name in self._commanded:
            e = self._edge[f"{name}.command"]
            values[f"{name}.voltage"] = 10.0 * net.openings[e][0][1]
        for name, c in self._pistons.items():
            values[f"{name}.F_load"] = float(net.force[c])
        reversals = (Reversals(net, schedules, self.valves)
                     if self.follow_schedule and any(s.reverse for s in schedules.values())
                     else None)
        # the commands the inputs give (a schedule's own are in the schedule)
        commands = ([] if self.follow_schedule
                    else [Command(0.0, n, s.position) for n, s in solenoids.items()])
        return _State(0.0, net.y0.copy(), net.initial_mode(), 0.0, True, 0.0, track,
                      net.force.copy(), values, solenoids, reversals, net, [], None,
                      commands, 0)

    def reset(self) -> None:
        """Back to the scenario's initial state at t = 0."""
        self._cached = None
        self._state = self._initial()

    def snapshot(self) -> Snapshot:
        """The state now, to come back to with :meth:`restore`."""
        return Snapshot(self._state)

    def restore(self, snap: Snapshot) -> None:
        """Go back to a snapshot: time, state, inputs and the record so far."""
        self._cached = None
        self._state = snap._state.copy()

    @property
    def t(self) -> float:
        """Time the plant has been advanced to [s]."""
        return self._state.t_user

    def held(self) -> dict[str, float]:
        """The values the solenoid and load-force inputs hold now (openings once given)."""
        return dict(self._state.values)

    def discard_record(self) -> None:
        """Forget the trajectory recorded so far and the steps counted against
        ``simulation.max_steps``: a plant served for hours keeps neither growing.

        :meth:`result` then records from here on only.
        """
        st = self._state
        st.pieces.clear()
        st.commands.clear()
        st.steps = 0

    # ------------------------------------------------------------------ stepping
    def step(self, dt: float, inputs: Mapping[str, float] | None = None) -> dict[str, float]:
        """Hold ``inputs`` (the others keep their values) for ``dt`` [s]; the outputs then."""
        if not (math.isfinite(dt) and dt >= MIN_STEP):
            raise InputError("dt", dt, f"a step of at least {MIN_STEP:g} s")
        return self.advance_to(self._state.t_user + dt, inputs)

    def advance_to(self, t: float, inputs: Mapping[str, float] | None = None
                   ) -> dict[str, float]:
        """Hold ``inputs`` from now to ``t`` [s]; the outputs at ``t``."""
        st = self._state
        if not (math.isfinite(t) and t >= st.t_user):
            raise InputError("t", t, f"a time at or after the plant's time {st.t_user:g} s")
        if inputs:
            self._apply(inputs)
        if t > st.t_user:
            self._advance(float(t))
        return self.read()

    def read(self) -> dict[str, float]:
        """The outputs at the plant's time."""
        st = self._state
        y = st.ahead[1].y[-1] if st.ahead is not None else st.y
        return self._outputs(y)

    def _apply(self, inputs: Mapping[str, float]) -> None:
        st = self._state
        changed: dict[str, float] = {}
        for key, raw in inputs.items():
            if key not in self.inputs:
                close = sorted(self.inputs)
                raise InputError(f"inputs.{key}", raw, "an input of this plant: "
                                 + ", ".join(close))
            try:
                value = float(raw)
            except (TypeError, ValueError):
                raise InputError(f"inputs.{key}", raw, "a number") from None
            if not math.isfinite(value):
                raise InputError(f"inputs.{key}", raw, "a finite number")
            if key.endswith(".opening") and not 0.0 <= value <= 1.0:
                raise InputError(f"inputs.{key}", raw, "an opening from 0 to 1")
            if key.endswith(".command") and not -1.0 <= value <= 1.0:
                raise InputError(f"inputs.{key}", raw, "a spool command from -1 to 1")
            if key.endswith(".voltage") and not 0.0 <= value <= 10.0:
                raise InputError(f"inputs.{key}", raw, "a command from 0 to 10 V")
            if value != st.values.get(key):
                changed[key] = value
        if not changed:
            return
        self._adopt_ahead()
        t = float(st.t_user)
        touched: list[str] = []
        for key, value in changed.items():
            st.values[key] = value
            name, _, rest = key.partition(".")
            if rest == "F_load":
                st.force[self._pistons[name]] = value
            elif rest == "voltage":
                st.track.ramp(self._edge[f"{name}.command"], t, 0.0, value / 10.0)
            elif rest == "command":
                # the command channel carries u as the opening (u + 1)/2; the spool's
                # dynamics smooth the jump
                st.track.ramp(self._edge[key], t, 0.0, 0.5 * (value + 1.0))
            elif rest.endswith(".opening"):
                e = self._edge[f"{name}.{rest.removesuffix('.opening')}"]
                st.track.ramp(e, t, 0.0, value)
            else:
                sol = st.solenoids[name]
                if value >= 0.5:
                    sol.energised.add(rest)
                else:
                    sol.energised.discard(rest)
                if name not in touched:
                    touched.append(name)
        # a valve moves once for all its solenoids given together
        for name in touched:
            sol = st.solenoids[name]
            position = sol.valve.position_of(sol.energised, sol.position)
            if position != sol.position:
                sol.position = position
                st.track.switch(self.net.path_indices(name, sol.valve.paths), sol.valve,
                                position, t)
                st.commands.append(Command(t, name, position))

    def _adopt_ahead(self) -> None:
        """Make the look-ahead to the plant's time the trajectory (inputs change there)."""
        st = self._state
        if st.ahead is None:
            return
        u, raw = st.ahead
        st.pieces.append((u, raw))
        st.t, st.y, st.mode = float(raw.t[-1]), raw.y[-1].copy(), raw.mode[-1].copy()
        st.h, st.fresh = raw.h_next, False
        st.ahead = None
        st.track.forget_before(st.t)

    def _inputs(self, t0: float, T: float = 0.0) -> Inputs:
        """The kernel's inputs from ``t0`` on (reaching past ``T`` [s]), kept until the
        track or the forces change or ``T`` nears their end."""
        st = self._state
        key = (t0, st.track.version, st.force.tobytes())
        if (self._cached is None or self._cached[0] != key
                or self._cached[1].seg_t[-1] < 2.0 * T + 1.0):
            # the segments reach well past any time asked for: a step that crosses the
            # requested time must see the openings beyond it
            t_far = 2.0 * max(self.net.t_end, st.t_user, t0, T) + 1.0
            # a run cuts its last step at the scenario's end: so does the plant
            self._cached = (key, Inputs(*st.track.segments(t0, t_far, (self.net.t_end,)),
                                        st.force.copy()))
        return self._cached[1]

    def _solve(self, T: float, land: bool) -> RawSolution:
        st = self._state
        budget = self.max_steps - st.steps
        if budget <= 0:
            from pneumo.errors import SolverError

            raise SolverError("the maximum number of steps was reached", st.t, {})
        # the segment around st.t starts where the openings last changed or the run
        # last went on afresh, as in one long run: the interpolated openings are then
        # the run's to the last bit
        u = self._inputs(max(st.anchor, st.track.last_change(st.t)), T)
        # a fresh start takes the first step a run takes, whatever T is
        h0 = min(1e-5, self.max_step, self.net.t_end - st.t) if st.fresh else st.h
        raw = self.solver.solve(st.net, u, st.y, st.mode, st.t, T, self.rtol, self.max_step,
                                budget, h0=max(h0, 0.0), fresh=st.fresh, land=land)
        st.steps += raw.stats.get("accepted", 0) + raw.stats.get("rejected", 0)
        self._last_inputs = u
        return raw

    def _advance(self, T: float) -> None:
        st = self._state
        st.ahead = None
        while True:
            raw = self._solve(T, land=False)
            self._commit(raw)
            if raw.at_end_stop:
                self._reverse(raw)
                continue
            ahead = self._solve(T, land=True)
            if ahead.at_end_stop:
                # an end stop inside the last, cut step: the trajectory goes through it
                self._commit(ahead)
                self._reverse(ahead)
                continue
            st.ahead = (self._last_inputs, ahead)
            st.t_user = T
            return

    def _commit(self, raw: RawSolution) -> None:
        st = self._state
        if raw.t.size > 1 or raw.events.size:
            st.pieces.append((self._last_inputs, raw))
        st.t, st.y, st.mode = float(raw.t[-1]), raw.y[-1].copy(), raw.mode[-1].copy()
        st.h, st.fresh = raw.h_next, False

    def _reverse(self, raw: RawSolution) -> None:
        st = self._state
        if st.reversals is None:
            # a plant that does not follow its schedule: the flag only stops the run
            cyl_f = st.net.cyl_f.copy()
            cyl_f[:, nw.CF_REVERSE] = 0.0
            st.net = dataclasses.replace(st.net, cyl_f=cyl_f)
        else:
            before = {n: len(s.switch) for n, s in st.reversals.schedules.items()}
            st.net = st.reversals.at_end_stop(raw, st.track)
            for name, s in st.reversals.schedules.items():
                if len(s.switch) > before.get(name, 0):
                    st.solenoids[name].position = self.valves[name].position_named(
                        s.switch[-1].position)
        # a run goes on afresh after a reversal
        st.fresh, st.h, st.anchor = True, 0.0, st.t

    def _outputs(self, y: np.ndarray) -> dict[str, float]:
        net = self.net
        out: dict[str, float] = {}
        for c, name in enumerate(net.poppet_names):
            out[f"{name}.lift"] = float(y[int(net.poppet_i[c, nw.QI_STATE])])
        for c in range(net.spool_i.shape[0]):
            sx = int(net.spool_i[c, nw.OI_STATE])
            if sx >= 0:
                out[net.state_names[sx]] = float(y[sx])
        for c, name in enumerate(net.cyl_names):
            sx = int(net.cyl_i[c, nw.CI_STATE])
            out[f"{name}.x"] = float(y[sx])
            out[f"{name}.v"] = float(y[sx + 1])
        for i, name in enumerate(net.node_names):
            if int(net.node_i[i, nw.NI_KIND]) != nw.RESERVOIR:
                out[f"{name}.p"], out[f"{name}.T"] = net.gas_state(i, y)
        return out

    # ------------------------------------------------------------------ result
    def result(self) -> Result:
        """Everything recorded from t = 0 to the plant's time, as :meth:`Simulation.run`
        returns it."""
        started = time.perf_counter()
        st = self._state
        pieces = [*st.pieces, *([st.ahead] if st.ahead is not None else [])]
        if not pieces:
            u = self._inputs(0.0)
            y0 = self.net.y0
            pieces = [(u, RawSolution(t=np.zeros(1), y=y0[None, :].copy(),
                                      mode=self.net.initial_mode()[None, :],
                                      events=np.zeros((0, 6))))]
        raw, signals = joined([(raw, self.solver.signals(self.net, u, raw))
                               for u, raw in pieces])
        forces = joined_forces(pieces)
        if not self.follow_schedule:
            schedules = {}
        else:
            schedules = (st.reversals.schedules if st.reversals is not None
                         else self.scenario.schedule)
        result = record(self.scenario, self.net, raw, signals, schedules,
                        self.solver.name, time.perf_counter() - started, F_load=forces)
        result.commands = sorted([*result.commands, *st.commands], key=lambda c: c.t)
        return result
