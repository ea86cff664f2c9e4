"""The served plant as the ``[control]`` table's controller sees it: scan by scan.

``serve-plant --sensors control`` serves this in place of the 16-bit card of every
output.  :class:`SensedPlant` advances the plant one scan at a time as the simulated
closed loop does (:meth:`pneumo.control.loop.ControlledRun.run`): at each sample
instant ``t_k = k scan`` it measures with the loop core's sensing
(:func:`pneumo.control.loop_core.sense` over the run's sensor table: resolution, noise
from the scenario's seed drawn in the loop's order, ADC, delays in scans; limit
switches from the true position), applies the coils through the core's actuation
(:func:`pneumo.control.loop_core.switch_valve`: solenoid delay, minimum on-time) at
that instant, and integrates to the next instant with the loop's very solver calls.
A PLC that computes what the controller computes from the published counts then
commands what the simulated loop commands, scan by scan.

The counts published (:func:`build_sensed_map`) are the sensors' own: the position
as a signed 32-bit count of the resolution (two words, high first; ``x = resolution
* count``), each pressure as its ADC's count ``n`` (``p = p0 + step * n``, ``step =
full_scale / (2^bits - 1)``), exactly the doubles :func:`measured_position` and
:func:`measured_pressure` return.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.layout import Inputs
from pneumo.commissioning.regmap import (
    COIL,
    DISCRETE,
    HOLDING,
    INPUT,
    Register,
    RegisterMap,
    append_register,
    faults_register,
    force_register,
)
from pneumo.components.valves import Valve
from pneumo.control.loop import track_full_reason
from pneumo.control.loop_core import DriverState, new_driver_state, sense, switch_valve
from pneumo.control.noise import new_state
from pneumo.control.sensing import round_half_even
from pneumo.control.track import track_forget_before, track_segments
from pneumo.errors import InputError, SolverError
from pneumo.plant.stepping import Channel
from pneumo.solvers import get_solver
from pneumo.solvers.base import failure_state


@dataclass
class _ScanState:
    """What changes from scan to scan (what a snapshot copies)."""

    k: int
    y: np.ndarray
    mode: np.ndarray
    h: float
    track: tuple[np.ndarray, np.ndarray, np.ndarray]
    drivers: DriverState
    noise: np.ndarray
    history: np.ndarray
    readings: np.ndarray
    coils: dict[str, float]
    positions: dict[str, str]
    f_load: float
    counts: list[int]
    limits: list[int]


class SensedPlant:
    """A scenario's plant stepped one scan at a time, read through its ``[control]``
    sensors and driven through its actuation model.

    It offers what :class:`~pneumo.commissioning.runtime.PlantRuntime` uses of a
    :class:`~pneumo.plant.stepping.Plant` (``step``, ``read``, ``t``, ``held``,
    ``snapshot``, ``restore``, ``inputs``, ``outputs``), plus :meth:`encode`, the
    published counts.

    Parameters
    ----------
    sim : Simulation
        A loaded scenario with a ``[control]`` table (``pneumo.load``).
    """

    #: lockstep advances one scan per read of the input registers (not per request)
    scanned = True

    def __init__(self, sim: Any):
        control = sim.control
        if control is None:
            raise InputError("--sensors", "control", "a scenario with a [control] table "
                             "(or --sensors card)", sim.scenario.source)
        s = control.settings
        self.settings = s
        self.control = control
        self.net = sim.network
        self.scan = float(s.scan)
        self.body = control.body
        self.stroke = control.stroke
        self.supply_node = control.supply_node
        self.p0 = float(self.net.cyl_f[self.body, nw.CF_P0])
        self.cylinder = s.cylinder
        if not s.sensors.position.resolution > 0.0:
            raise InputError("control.sensors.position.resolution",
                             s.sensors.position.resolution, "a resolution > 0 for --sensors "
                             "control (the position is served as a count of it)",
                             sim.scenario.source)
        if s.sensors.pressure.bits > 16:
            raise InputError("control.sensors.pressure.bits", s.sensors.pressure.bits,
                             "16 bits or fewer for --sensors control (one register per "
                             "sensor)", sim.scenario.source)
        sim_settings = sim.scenario.simulation
        self.solver = get_solver(sim_settings.solver)
        self.rtol = sim_settings.rtol
        self.max_step = min(sim.check(), self.scan)
        self.max_steps = sim_settings.max_steps
        self.disturbance = [(d.t, d.value) for d in s.disturbance]
        self.valves: dict[str, Valve[Any]] = {}
        for driver in control.drivers:
            valve = sim.scenario.components[driver.name]
            assert isinstance(valve, Valve)
            self.valves[driver.name] = valve
        self.inputs = {f"{name}.{sol}": Channel(f"{name}.{sol}", "-", f"solenoid of {name}: "
                                                f"1 energised (selects {pos}), 0 off")
                       for name, valve in self.valves.items()
                       for sol, pos in valve.solenoids().items()}
        self.inputs[f"{self.cylinder}.F_load"] = Channel(
            f"{self.cylinder}.F_load", "N", f"external load force on {self.cylinder}'s rod, "
            "against extension (the [control] disturbances add to it)")
        #: the pressures read, as signal names: chamber A, chamber B, the supply
        self.pressure_names = self._pressure_names()
        self.outputs = {name: Channel(name, unit, doc) for name, unit, doc in self._signals()}
        self._state = self._initial()

    # ------------------------------------------------------------------ set-up
    def _pressure_names(self) -> list[str]:
        """The signal names of the three pressures read: chamber A, chamber B, supply."""
        node = self.net.node_names
        cyl = self.net.cyl_i[self.body]
        supply = f"{node[self.supply_node]}.p" if self.supply_node >= 0 else "supply.p"
        return [f"{node[int(cyl[nw.CI_NODE_A])]}.p", f"{node[int(cyl[nw.CI_NODE_B])]}.p",
                supply]

    def _signals(self) -> list[tuple[str, str, str]]:
        return [(f"{self.cylinder}.x", "m", "piston position as the position sensor reads "
                 "it (resolution, noise, delay)"),
                *((name, "Pa", "absolute pressure as its sensor reads it (ADC, noise, "
                   "delay)") for name in self.pressure_names)]

    def _initial(self) -> _ScanState:
        net, control = self.net, self.control
        coils: dict[str, float] = {}
        positions: dict[str, str] = {}
        for driver in control.drivers:
            valve = self.valves[driver.name]
            positions[driver.name] = str(driver.initial)
            for sol, pos in valve.solenoids().items():
                coils[f"{driver.name}.{sol}"] = float(pos == driver.initial)
        sensors = control.sensors
        n_sensors = sensors.i.shape[0]
        st = _ScanState(0, net.y0.copy(), net.initial_mode(), 0.0, control.track(),
                        new_driver_state(control.table, 0), new_state(self.settings.seed),
                        np.zeros((sensors.depth, n_sensors)), np.zeros(n_sensors), coils,
                        positions, float(net.force[self.body]), [], [])
        self._sample(st)
        return st

    # ------------------------------------------------------------------ the scan
    def _sample(self, st: _ScanState) -> None:
        """Measure at the sample instant: the counts and the limit switches."""
        sensors = self.control.sensors
        sense(st.k, st.y, self.net.plant_arrays(), sensors.i, sensors.f, st.history,
              st.noise, st.readings)
        pos, pre = self.settings.sensors.position, self.settings.sensors.pressure
        step = pre.full_scale / (2.0 ** pre.bits - 1.0)
        read = st.readings
        counts = [int(round_half_even(read[sensors.row("x")] / pos.resolution))]
        for name in ("pA", "pB", "p_supply"):
            counts.append(int(round_half_even((read[sensors.row(name)] - self.p0) / step)))
        st.counts = counts
        st.limits = [int(read[sensors.row("limit_retracted")]),
                     int(read[sensors.row("limit_extended")])]

    def _actuate(self, st: _ScanState, t: float) -> None:
        """Give every valve the position its coils select, at the sample instant ``t``;
        every scan, as the loop commands every scan (a minimum on-time may defer it)."""
        control = self.control
        act = control.actuation()
        for d, driver in enumerate(control.drivers):
            name, valve = driver.name, self.valves[driver.name]
            on = {sol for sol in valve.solenoids() if st.coils[f"{name}.{sol}"] >= 0.5}
            st.positions[name] = valve.position_of(on, st.positions[name])
            target = driver.positions.index(st.positions[name])
            if not switch_valve(d, t, target, False, control.table, st.drivers, act,
                                *st.track):
                u = Inputs(*track_segments(*st.track, t, t + self.scan), self.net.force)
                raise SolverError(track_full_reason(), t, failure_state(self.net, u, st.y))

    def step(self, dt: float, inputs: Mapping[str, float] | None = None) -> dict[str, float]:
        """Apply ``inputs`` at this sample instant and advance one scan (``dt`` must be
        the scan [s]); the readings at the next instant."""
        if not math.isclose(dt, self.scan, rel_tol=1e-9):
            raise InputError("--step", dt, f"the scenario's scan, {self.scan:g} s, with "
                             "--sensors control")
        st = self._state
        for key, value in (inputs or {}).items():
            if key not in self.inputs:
                raise InputError(f"inputs.{key}", value, "an input of this plant: "
                                 + ", ".join(self.inputs))
            if key.endswith(".F_load"):
                st.f_load = float(value)
            else:
                st.coils[key] = float(value)
        t0, t1 = st.k * self.scan, (st.k + 1) * self.scan
        self._actuate(st, t0)
        force = self.net.force.copy()
        force[self.body] = st.f_load
        for t_dist, extra in self.disturbance:
            if t0 >= t_dist:
                force[self.body] = st.f_load + extra
        track_forget_before(*st.track, t0)
        u = Inputs(*track_segments(*st.track, t0, t1), force)
        raw = self.solver.solve(self.net, u, st.y, st.mode, t0, t1, self.rtol, self.max_step,
                                self.max_steps, h0=st.h, fresh=st.k == 0)
        st.y, st.mode, st.h = raw.y[-1].copy(), raw.mode[-1].copy(), raw.h_next
        st.k += 1
        self._sample(st)
        return self.read()

    # ------------------------------------------------------------------ reading
    @property
    def t(self) -> float:
        """The sample instant the plant is at [s]."""
        return self._state.k * self.scan

    def read(self) -> dict[str, float]:
        """The readings at this sample instant in SI, as the controller computes them."""
        st = self._state
        pos, pre = self.settings.sensors.position, self.settings.sensors.pressure
        step = pre.full_scale / (2.0 ** pre.bits - 1.0)
        out = {f"{self.cylinder}.x": pos.resolution * st.counts[0]}
        for name, n in zip(self.pressure_names, st.counts[1:], strict=True):
            out[name] = self.p0 + step * n
        return out

    def encode(self, regmap: RegisterMap) -> tuple[list[int], list[int]]:
        """The words of the input registers and the bits of the discrete inputs now."""
        st = self._state
        n = st.counts[0] & 0xFFFFFFFF
        values = {f"{self.cylinder}.x.hi": n >> 16, f"{self.cylinder}.x.lo": n & 0xFFFF,
                  **{name: c for name, c in zip(self.pressure_names, st.counts[1:],
                                                strict=True)}}
        values[f"{self.cylinder}.limits"] = st.limits[0] | (st.limits[1] << 1)
        t_ms = round(self.t * 1e3)
        values["plant.t_ms.hi"], values["plant.t_ms.lo"] = (t_ms >> 16) & 0xFFFF, t_ms & 0xFFFF
        return [values[r.name] & 0xFFFF for r in regmap.by_table[INPUT]], list(st.limits)

    def held(self) -> dict[str, float]:
        """The coils and the load force as last given."""
        st = self._state
        return {**st.coils, f"{self.cylinder}.F_load": st.f_load}

    def snapshot(self) -> _ScanState:
        """The state now, for :meth:`restore`."""
        return copy.deepcopy(self._state)

    def restore(self, snap: _ScanState) -> None:
        """Back to a snapshot."""
        self._state = copy.deepcopy(snap)

    def discard_record(self) -> None:
        """Nothing to forget: no record is kept (the opening track forgets as it goes)."""


def build_sensed_map(plant: SensedPlant, title: str = "the plant") -> RegisterMap:
    """The register map of a :class:`SensedPlant`: what its controller reads and writes."""
    s = plant.settings
    pos, pre = s.sensors.position, s.sensors.pressure
    step = pre.full_scale / (2.0 ** pre.bits - 1.0)
    full = 2 ** pre.bits - 1
    cyl = plant.cylinder
    regs: list[Register] = []

    def add(table: str, name: str, unit: str, offset: float, scale: float, raw_min: int,
            raw_max: int, signed: bool, doc: str) -> None:
        append_register(regs, Register(table, 0, name, unit, offset, scale, raw_min,
                                       raw_max, signed, doc))

    for name, ch in plant.inputs.items():
        if ch.unit == "-":
            add(COIL, name, "-", 0.0, 1.0, 0, 1, False,
                f"{ch.doc}; the spool moves {s.actuation.switching_delay * 1e3:g} ms after "
                "the sample instant")
    band = s.sensors.limits.band
    add(DISCRETE, f"{cyl}.retracted", "-", 0.0, 1.0, 0, 1, False,
        f"limit switch: on within {band * 1e3:g} mm of the retracted stop (true position)")
    add(DISCRETE, f"{cyl}.extended", "-", 0.0, 1.0, 0, 1, False,
        f"limit switch: on within {band * 1e3:g} mm of the extended stop (true position)")
    add(INPUT, f"{cyl}.x.hi", "m", 0.0, 65536 * pos.resolution, -32768, 32767, True,
        f"position count, high word of a signed 32-bit count n = 65536 hi + lo: x = "
        f"{pos.resolution!r} m * n")
    add(INPUT, f"{cyl}.x.lo", "m", 0.0, pos.resolution, 0, 65535, False,
        "position count, low word")
    for name in plant.pressure_names:
        add(INPUT, name, "Pa", plant.p0, step, 0, full, False,
            f"{pre.bits}-bit ADC count n over 0 to {pre.full_scale / 1e5:g} bar gauge: p = "
            f"{plant.p0!r} Pa + {step!r} Pa * n (absolute)")
    add(INPUT, f"{cyl}.limits", "-", 0.0, 1.0, 0, 3, False,
        "the limit switches as bits of one word (1 retracted, 2 extended), to read with "
        "the sensors in one request")
    add(INPUT, "plant.t_ms.hi", "ms", 0.0, 65536.0, 0, 65535, False,
        "sample instant in ms, high word (t = 65536 hi + lo)")
    add(INPUT, "plant.t_ms.lo", "ms", 0.0, 1.0, 0, 65535, False, "sample instant in ms, low "
        "word")
    append_register(regs, faults_register())
    regs.append(force_register(plant.net, plant.body, f"{cyl}.F_load",
                               plant.inputs[f"{cyl}.F_load"].doc,
                               sum(1 for r in regs if r.table == HOLDING),
                               plant.p0 + pre.full_scale))
    return RegisterMap(regs, title)
