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
from pneumo.circuit.openings import OpeningTrack
from pneumo.components.actuators import Piston
from pneumo.components.base import Component, Schedule
from pneumo.components.proportional import ProportionalValve53
from pneumo.components.regulator import Regulator
from pneumo.components.valves import Valve
from pneumo.control.actuation import SpoolDriver, ValveDriver
from pneumo.control.config import ControlSettings, command_codes
from pneumo.control.interface import (
    I_DT,
    I_LIM_EXT,
    I_LIM_RET,
    I_PA,
    I_PB,
    I_PS,
    I_SP,
    I_T,
    I_X,
    N_INPUTS,
    N_OUTPUTS,
    O_A,
    O_B,
    O_DUTY,
    ControllerSpec,
)
from pneumo.control.noise import new_state
from pneumo.control.precision import is_single, single_precision
from pneumo.control.sensing import (
    held_value,
    measured_position,
    measured_pressure,
    period_starts,
)
from pneumo.solvers.base import RawSolution, Solver


@dataclasses.dataclass
class SampleLog:
    """What the controller saw and did at every sample instant."""

    t: np.ndarray
    inputs: np.ndarray
    outputs: np.ndarray
    switches: int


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
        self.drivers = self._drivers()
        self.supply_node = self._supply_node()
        self.disturbance = [(d.t, d.value) for d in settings.disturbance]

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

    def _drivers(self, where: Any = None) -> list[ValveDriver | SpoolDriver]:
        """Fresh drivers of the commanded valves, chamber A's first (``where`` is unused:
        the valves were checked with the scenario)."""
        s, comps = self.settings, self.components
        drivers: list[ValveDriver | SpoolDriver] = []
        for _, name in sorted(s.commanded().items()):
            valve = comps[name]
            if isinstance(valve, ProportionalValve53 | Regulator):
                edge = self.net.path_indices(name, ["command"])[0]
                drivers.append(SpoolDriver(valve, edge, self.net.openings[edge][0][1],
                                           s.actuation.switching_delay,
                                           centred=isinstance(valve, ProportionalValve53)))
                continue
            assert isinstance(valve, Valve)
            schedule = self.schedule.get(name)
            positions = command_codes(valve)
            assert positions is not None  # checked with the scenario
            initial = valve.schedule_names()[schedule.initial] if schedule else positions[-1]
            edges = self.net.path_indices(name, valve.paths)
            drivers.append(ValveDriver(valve, edges, positions, initial,
                                       s.actuation.switching_delay, s.actuation.min_on_time))
        return drivers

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

    # ------------------------------------------------------------------ running
    def run(self, solver: Solver, rtol: float, max_step: float, max_steps: int
            ) -> tuple[list[tuple[Inputs, RawSolution]], SampleLog]:
        """Integrate scan by scan; the pieces of the solution and the sample log.

        Between two samples the plant runs under the runtime inputs the commands
        produced: the opening track's ramps and the load force.
        """
        s, net = self.settings, self.net
        self.drivers = self._drivers()  # fresh valves for every run
        track = OpeningTrack(net.openings)
        for driver in self.drivers:
            driver.bind(track)
        scan = s.scan
        n = scan_count(net.t_end, scan)
        noise = new_state(s.seed)
        y = net.y0.copy()
        mode = net.initial_mode()
        dtype = np.float32 if s.precision == "single" else np.float64
        step = self.spec.step
        if s.precision == "single" and not is_single(step):
            step = single_precision(step)
        params = self.params.astype(dtype)
        state = np.zeros(len(self.spec.states), dtype=dtype)
        inputs = np.zeros(N_INPUTS, dtype=dtype)
        outputs = np.zeros(N_OUTPUTS, dtype=dtype)
        log_t = np.empty(n)
        log_in = np.empty((n, N_INPUTS))
        log_out = np.empty((n, N_OUTPUTS))
        history: list[np.ndarray] = []
        delay_x = round(s.sensors.position.delay / scan)
        delay_p = round(s.sensors.pressure.delay / scan)
        sp_t, sp_v = (np.array(column, dtype=float) for column in zip(*self.setpoints,
                                                                     strict=True))
        force = net.force.copy()
        pieces: list[tuple[Inputs, RawSolution]] = []
        period = s.actuation.pwm_period
        h_next = 0.0
        for k in range(n):
            t0 = k * scan
            t1 = net.t_end if k == n - 1 else (k + 1) * scan
            truth = self._measure(y)
            history.append(truth)
            x_true = history[max(0, k - delay_x)][0]
            p_true = history[max(0, k - delay_p)][1:]
            inputs[I_T] = t0
            inputs[I_DT] = scan
            position, pressure = s.sensors.position, s.sensors.pressure
            p0 = float(net.cyl_f[self.body, nw.CF_P0])
            inputs[I_X] = measured_position(x_true, position.resolution, position.noise, noise)
            inputs[I_PA], inputs[I_PB], inputs[I_PS] = (
                measured_pressure(v, p0, pressure.full_scale, pressure.bits, pressure.noise,
                                  noise) for v in p_true)
            inputs[I_SP] = held_value(sp_t, sp_v, t0)
            band = s.sensors.limits.band
            inputs[I_LIM_RET] = 1.0 if truth[0] <= band else 0.0
            inputs[I_LIM_EXT] = 1.0 if truth[0] >= self.stroke - band else 0.0
            step(params, state, inputs, outputs)
            if not self.spec.pwm or period_starts(t0, period, scan):
                self._apply(t0, outputs, period)
            log_t[k], log_in[k], log_out[k] = t0, inputs, outputs
            for t_dist, extra in self.disturbance:
                if t0 >= t_dist:
                    # a disturbance adds to the load's own force
                    force[self.body] = net.force[self.body] + extra
            track.forget_before(t0)
            u = Inputs(*track.segments(t0, t1), force.copy())
            # the step size goes on from scan to scan, as in one long run; a piston at
            # rest is checked for break-away only at the start
            raw = solver.solve(net, u, y, mode, t0, t1, rtol, min(max_step, scan), max_steps,
                               h0=h_next, fresh=k == 0)
            pieces.append((u, raw))
            y, mode, h_next = raw.y[-1].copy(), raw.mode[-1].copy(), raw.h_next
        switches = sum(d.switches for d in self.drivers)
        return pieces, SampleLog(log_t, log_in, log_out, switches)

    def _apply(self, t: float, outputs: np.ndarray, period: float) -> None:
        codes = [outputs[O_A], outputs[O_B]]
        for driver, code in zip(self.drivers, codes, strict=False):
            if isinstance(driver, SpoolDriver):
                driver.command(t, code)  # a continuous command; no PWM (refused at load)
                continue
            target = driver.codes.get(round(code))
            if not self.spec.pwm:
                driver.command(t, target)
                continue
            # PWM: the command for duty * period, then the closed centre for the rest
            res = self.settings.actuation.pwm_resolution
            on = round(min(1.0, max(0.0, outputs[O_DUTY])) * period / res) * res
            centre = driver.codes[0]
            if target is None or target == centre or on < max(res, driver.min_on):
                driver.command(t, centre, force=True)
                continue
            driver.command(t, target, force=True)
            if on < period:
                driver.command(t + on, centre, force=True)

    def _measure(self, y: np.ndarray) -> np.ndarray:
        """True position [m] and pressures of chamber A, chamber B and the supply [Pa]."""
        net = self.net
        c = self.body
        x = float(y[net.cyl_i[c, nw.CI_STATE]])
        out = [x]
        for node in (int(net.cyl_i[c, nw.CI_NODE_A]), int(net.cyl_i[c, nw.CI_NODE_B]),
                     self.supply_node):
            out.append(net.gas_state(node, y)[0] if node >= 0 else float(net.cyl_f[c, nw.CF_P0]))
        return np.array(out)



def scan_count(t_end: float, scan: float) -> int:
    """The number of scans of a run of ``t_end`` [s] at the period ``scan`` [s]."""
    return math.floor(t_end / scan + 1e-9)
