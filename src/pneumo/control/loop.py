"""The sampled loop: sensors, controller step and zero-order hold, scan after scan.

The plant is the simulator, unchanged: between two sample instants it is
integrated with the valve openings the commands produced; only at the sample
instants do the controller's inputs and outputs change.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pneumo.circuit import network as nw
from pneumo.circuit.layout import Inputs
from pneumo.circuit.network import Network
from pneumo.components.actuators import Piston
from pneumo.components.base import Component, Schedule
from pneumo.control.actuation import (
    Driver,
    driver_table,
    drivers_of,
    initial_openings,
    switch_count,
    track_arrays,
)
from pneumo.control.config import ControlSettings
from pneumo.control.interface import INPUT_NAMES, N_OUTPUTS, O_DUTY, ControllerSpec
from pneumo.control.loop_core import (
    AT_OR_ABOVE,
    AT_OR_BELOW,
    FROM_SCAN,
    FROM_SETPOINT,
    FROM_TIME,
    POSITION,
    PRESSURE,
    SENSOR_F,
    SENSOR_I,
    Actuation,
    actuate,
    controller_inputs,
    disturbed_force,
    log_rows,
    new_driver_state,
    sense,
)
from pneumo.control.noise import new_state
from pneumo.control.precision import is_single, single_precision
from pneumo.control.track import track_forget_before, track_segments
from pneumo.errors import SolverError
from pneumo.solvers.base import RawSolution, Solver, failure_state

#: room for breakpoints planned ahead on every path, beyond its schedule's own
TRACK_ROOM = 256


@dataclasses.dataclass
class SampleLog:
    """What the controller saw and did at every sample instant, and the commands given
    (rows of :data:`pneumo.control.loop_core.LOG_T` ...)."""

    t: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    switches: int
    commands: np.ndarray


@dataclasses.dataclass(frozen=True)
class Sensors:
    """The sensor table of a loop (:data:`pneumo.control.loop_core.SENSOR_I`, ``_F``), by
    name, and the depth of the ring of true values its delays need."""

    names: tuple[str, ...]
    i: np.ndarray
    f: np.ndarray

    @property
    def depth(self) -> int:
        """Rows of the ring of true values: the longest delay [scans] plus one."""
        return int(self.i[:, SENSOR_I.delay].max()) + 1

    def row(self, name: str) -> int:
        """The row of the sensor ``name``."""
        return self.names.index(name)


class ControlledRun:
    """A scenario's ``[control]`` table bound to its assembled network.

    ``settings`` come validated by the io layer with the scenario, every number in
    SI (gains, set-points, disturbances, times), the cylinder and valves named
    checked against the components: nothing is parsed here.
    """

    def __init__(self, components: dict[str, Component[Any]], schedule: dict[str, Schedule],
                 net: Network, settings: ControlSettings):
        self.components, self.schedule = components, schedule
        self.net, self.settings = net, settings
        self.spec: ControllerSpec = settings.spec
        cyl = components[settings.cylinder]
        assert isinstance(cyl, Piston)
        self.body = cyl.index
        self.stroke = float(net.cyl_f[self.body, nw.CF_STROKE])
        self.params = self._params()
        self.setpoints = self._setpoints()
        #: the commanded valves, chamber A's first: driver d is commanded by output d
        self.drivers: list[Driver] = drivers_of(
            components, schedule, [name for _, name in sorted(settings.commanded().items())],
            net.path_indices, net.openings)
        self.table = driver_table(self.drivers, components, list(range(len(self.drivers))))
        self.supply_node = self._supply_node()
        self.disturbance = [(d.t, d.value) for d in settings.disturbance]
        self.sensors = self._sensors()
        #: each controller input's source: a sensor's row, the time, the scan, the set-point
        self.sources = self._sources()

    # ------------------------------------------------------------------ set-up
    def _params(self) -> np.ndarray:
        """The parameter vector: the gains given, else the defaults, else the plant's."""
        spec, gains = self.spec, self.settings.gains
        f = self.net.cyl_f[self.body]
        node_a, node_b = (int(self.net.cyl_i[self.body, k]) for k in (nw.CI_NODE_A,
                                                                     nw.CI_NODE_B))
        plant = {"A_cap": f[nw.CF_ACAP], "A_ann": f[nw.CF_AANN], "A_rod": f[nw.CF_AROD],
                 "p0": f[nw.CF_P0], "stroke": f[nw.CF_STROKE],
                 # the chambers' dead volumes (a chamber open to the air has none)
                 "V_A0": self.net.node_f[node_a, nw.NF_V0] if node_a >= 0 else 0.0,
                 "V_B0": self.net.node_f[node_b, nw.NF_V0] if node_b >= 0 else 0.0}
        values = []
        for name in spec.params:
            value = gains.get(name, spec.defaults.get(name))
            values.append(float(plant[name] if value is None else value))
        return np.array(values)

    def _setpoints(self) -> list[tuple[float, float]]:
        if self.spec.setpoint == "none":
            return [(0.0, 0.0)]
        return [(sp.t, sp.value) for sp in self.settings.setpoint]

    def _supply_node(self) -> int:
        """The node at the first commanded valve's P port (a regulator's inlet): where the
        supply is measured."""
        driver = self.drivers[0]
        for k, path in enumerate(driver.paths):
            # the command channel of a proportional valve runs from P to P, a regulator's
            # from its inlet to its inlet
            if path.startswith("P_") or path == "command":
                return int(self.net.edge_i[driver.edges[k], nw.EI_A])
        return -1

    def _sensors(self) -> Sensors:
        """The controlled cylinder's sensors: its position, the pressures of chamber A,
        chamber B and the supply, its two limit switches (in the order noise is drawn)."""
        s, net, c = self.settings, self.net, self.body
        position, pressure, band = s.sensors.position, s.sensors.pressure, s.sensors.limits.band
        scan = s.scan
        p0 = float(net.cyl_f[c, nw.CF_P0])
        x_state = int(net.cyl_i[c, nw.CI_STATE])
        delay_x, delay_p = round(position.delay / scan), round(pressure.delay / scan)
        rows: list[tuple[str, tuple[int, ...], tuple[float, ...]]] = [
            ("x", (POSITION, x_state, delay_x, 0),
             (position.resolution, position.noise, 0.0, p0, 0.0))]
        for name, node in (("pA", int(net.cyl_i[c, nw.CI_NODE_A])),
                           ("pB", int(net.cyl_i[c, nw.CI_NODE_B])),
                           ("p_supply", self.supply_node)):
            rows.append((name, (PRESSURE, node, delay_p, pressure.bits),
                         (0.0, pressure.noise, pressure.full_scale, p0, 0.0)))
        rows.append(("limit_retracted", (AT_OR_BELOW, x_state, 0, 0), (0.0, 0.0, 0.0, p0, band)))
        rows.append(("limit_extended", (AT_OR_ABOVE, x_state, 0, 0),
                     (0.0, 0.0, 0.0, p0, self.stroke - band)))
        sensor_i = np.array([r[1] for r in rows], dtype=np.int64)
        sensor_f = np.array([r[2] for r in rows], dtype=float)
        assert sensor_i.shape[1] == len(SENSOR_I) and sensor_f.shape[1] == len(SENSOR_F)
        return Sensors(tuple(r[0] for r in rows), sensor_i, sensor_f)

    def _sources(self) -> np.ndarray:
        special = {"t": FROM_TIME, "dt": FROM_SCAN, "setpoint": FROM_SETPOINT}
        return np.array([special[name] if name in special else self.sensors.row(name)
                         for name in INPUT_NAMES], dtype=np.int64)

    # ------------------------------------------------------------------ the loop's data
    def actuation(self) -> Actuation:
        """The actuation settings as the loop core takes them."""
        a = self.settings.actuation
        return Actuation(float(a.switching_delay), float(a.min_on_time), int(self.spec.pwm),
                         float(a.pwm_period), float(a.pwm_resolution), O_DUTY)

    def track(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The opening track at the start, as rows with room for the switches to come."""
        return track_arrays(initial_openings(self.net.openings, self.drivers, self.table),
                            TRACK_ROOM)

    def setpoint_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        """The set-point's step times [s] and values."""
        sp_t, sp_v = (np.array(column, dtype=float) for column in zip(*self.setpoints,
                                                                     strict=True))
        return sp_t, sp_v

    def disturbance_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The disturbances' start times [s], added forces [N] and pistons."""
        dist = np.array(self.disturbance, dtype=float).reshape(-1, 2)
        return (np.ascontiguousarray(dist[:, 0]), np.ascontiguousarray(dist[:, 1]),
                np.full(dist.shape[0], self.body, dtype=np.int64))

    # ------------------------------------------------------------------ running
    def run(self, solver: Solver, rtol: float, max_step: float, max_steps: int
            ) -> tuple[list[tuple[Inputs, RawSolution]], SampleLog]:
        """Integrate scan by scan; the pieces of the solution and the sample log.

        The loop core (:mod:`pneumo.control.loop_core`) runs as plain Python, the plant
        through ``solver`` from one sample instant to the next under the runtime inputs
        the commands produced: the opening track's ramps and the load force.
        """
        s, net = self.settings, self.net
        scan = s.scan
        n = scan_count(net.t_end, scan)
        noise = new_state(s.seed)
        plant = net.plant_arrays()
        y = net.y0.copy()
        mode = net.initial_mode()
        dtype = np.float32 if s.precision == "single" else np.float64
        step = self.spec.step
        if s.precision == "single" and not is_single(step):
            step = single_precision(step)
        params = self.params.astype(dtype)
        state = np.zeros(len(self.spec.states), dtype=dtype)
        inputs = np.zeros(self.sources.size, dtype=dtype)
        outputs = np.zeros(N_OUTPUTS, dtype=dtype)
        sensors = self.sensors
        history = np.zeros((sensors.depth, sensors.i.shape[0]))
        readings = np.zeros(sensors.i.shape[0])
        log_t = np.empty(n)
        log_in = np.empty((n, inputs.size))
        log_out = np.empty((n, outputs.size))
        sp_t, sp_v = self.setpoint_arrays()
        dist_t, dist_v, dist_body = self.disturbance_arrays()
        bp_t, bp_v, bp_n = self.track()
        drivers = new_driver_state(self.table, log_rows(n, len(self.drivers)))
        act = self.actuation()
        force = net.force.copy()
        pieces: list[tuple[Inputs, RawSolution]] = []
        h_next = 0.0
        for k in range(n):
            t0 = k * scan
            t1 = net.t_end if k == n - 1 else (k + 1) * scan
            sense(k, y, plant, sensors.i, sensors.f, history, noise, readings)
            controller_inputs(t0, scan, sp_t, sp_v, readings, self.sources, inputs)
            step(params, state, inputs, outputs)
            if not actuate(t0, scan, outputs, self.table, drivers, act, bp_t, bp_v, bp_n):
                u = Inputs(*track_segments(bp_t, bp_v, bp_n, t0, t1), force)
                raise SolverError(track_full_reason(), t0, failure_state(net, u, y))
            log_t[k], log_in[k], log_out[k] = t0, inputs, outputs
            disturbed_force(t0, dist_t, dist_v, dist_body, net.force, force)
            track_forget_before(bp_t, bp_v, bp_n, t0)
            u = Inputs(*track_segments(bp_t, bp_v, bp_n, t0, t1), force.copy())
            # the step size goes on from scan to scan, as in one long run; a piston at
            # rest is checked for break-away only at the start
            raw = solver.solve(net, u, y, mode, t0, t1, rtol, min(max_step, scan), max_steps,
                               h0=h_next, fresh=k == 0)
            pieces.append((u, raw))
            y, mode, h_next = raw.y[-1].copy(), raw.mode[-1].copy(), raw.h_next
        commands = drivers.log[:int(drivers.n_log[0])].copy()
        return pieces, SampleLog(log_t, log_in, log_out, switch_count(commands), commands)


def track_full_reason() -> str:
    """Why a loop stopped when a path's breakpoint row was full."""
    return f"more than {TRACK_ROOM} valve switches planned ahead on one path"


def scan_count(t_end: float, scan: float) -> int:
    """The number of scans of a run of ``t_end`` [s] at the period ``scan`` [s]."""
    return math.floor(t_end / scan + 1e-9)
