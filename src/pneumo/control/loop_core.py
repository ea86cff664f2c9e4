"""The sampled loop's core, written once: sensing, actuation and the scan's bookkeeping.

Every loop that samples the plant runs these functions: the compiled closed loop
(:mod:`pneumo.control.scan`) compiles them, the Python reference loop
(:meth:`pneumo.control.loop.ControlledRun.run`) runs them as they are (as the
reference solver runs the kernel uncompiled), and the served plant read through the
loop's sensors (:mod:`pneumo.commissioning.sensed`) steps with them.  They are plain
functions over arrays in the subset numba compiles, so the loops cannot drift apart.

The arrays are sized by the scenario, not by one controller's interface:

- a sensor table (:data:`SENSOR_I`, :data:`SENSOR_F`), one row per sensor: every
  position transmitter, pressure sensor and limit switch the loop reads, each with
  its delay in scans and its model (resolution, noise, ADC); the true values of the
  last scans in a ring (``history``, as deep as the longest delay);
- a driver table (:class:`Drivers`), one row per commanded valve or regulator, each
  with the output slot that commands it;
- a controller's inputs are filled from the readings, the time, the scan and the
  set-point by a source per input slot (:func:`controller_inputs`).

A loop's commands come back as data: every switch and every analogue command is a
row of the command log (:data:`LOG_T` ...), in the order given.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from pneumo._jit import jitable
from pneumo.circuit.layout import PlantArrays
from pneumo.circuit.state import gas_state
from pneumo.control.sensing import (
    held_value,
    measured_position,
    measured_pressure,
    period_starts,
    round_half_even,
)
from pneumo.control.track import drive, track_ramp

# ---------------------------------------------------------------------------- sensors
#: what a sensor measures: a piston's position [m], a node's absolute pressure [Pa], a
#: limit switch closed at or below / at or above a position [m] (read undelayed)
POSITION, PRESSURE, AT_OR_BELOW, AT_OR_ABOVE = 0, 1, 2, 3
#: integer columns of the sensor table: kind, source (the position's state index or the
#: pressure's node; -1: ambient), delay [scans], ADC bits
SensorI = namedtuple("SensorI", ["kind", "source", "delay", "bits"])
#: float columns: resolution [m], noise's standard deviation [m or Pa], ADC full scale
#: [Pa gauge], ambient pressure (the gauge's zero) [Pa], switching threshold [m]
SensorF = namedtuple("SensorF", ["resolution", "noise", "full_scale", "p0", "threshold"])
SENSOR_I = SensorI(*range(len(SensorI._fields)))
SENSOR_F = SensorF(*range(len(SensorF._fields)))

#: sources of a controller input other than a sensor's reading (a sensor's row is >= 0)
FROM_TIME, FROM_SCAN, FROM_SETPOINT = -1, -2, -3

# ---------------------------------------------------------------------------- drivers
#: what a driver moves: a switching valve's paths, a proportional valve's spool command
#: (-1..1 about its centre, as ``(u + 1)/2`` of the command channel) or a regulator's
#: set-pressure command (0..1)
SWITCHING, SPOOL, REGULATOR = 0, 1, 2

#: the commanded valves as arrays: every driver's path rows (-1 beyond its count), path
#: count, the opening of each path in each position, the switching time into each
#: position [s], the position each command code (-1, 0, +1) selects (-1: none), the
#: initial position, its kind (:data:`SWITCHING` ...) and the output slot commanding it
Drivers = namedtuple("Drivers", ["edges", "n_paths", "pos_open", "pos_tau", "code_pos",
                                 "initial", "kind", "slot"])
#: what the drivers did so far: each one's position, the time of its last switch [s],
#: its last analogue command (-1: none yet), the command log and its length (one int)
DriverState = namedtuple("DriverState", ["pos", "since", "level", "log", "n_log"])
#: columns of the command log: time [s], driver, position (-1: an analogue command),
#: the analogue command's opening of the command channel [-] (0 for a switch)
LOG_T, LOG_DRIVER, LOG_POSITION, LOG_LEVEL = 0, 1, 2, 3
LOG_COLUMNS = 4

#: the actuation settings: solenoid (or analogue output) delay [s], minimum on-time [s],
#: PWM on (1) or off (0), its period [s] and resolution [s], the duty's output slot
Actuation = namedtuple("Actuation", ["delay", "min_on", "pwm", "pwm_period",
                                     "pwm_resolution", "duty_slot"])


@jitable
def true_values(y: np.ndarray, P: PlantArrays, sensor_i: np.ndarray, sensor_f: np.ndarray,
                out: np.ndarray) -> None:
    """What every sensor would read without delay, noise or resolution: positions [m] and
    absolute pressures as the kernel computes them [Pa] (ambient for no node)."""
    for j in range(sensor_i.shape[0]):
        source = sensor_i[j, SENSOR_I.source]
        if sensor_i[j, SENSOR_I.kind] == PRESSURE:
            out[j] = gas_state(source, y, P)[0] if source >= 0 else sensor_f[j, SENSOR_F.p0]
        else:
            out[j] = y[source]


@jitable
def sense(k: int, y: np.ndarray, P: PlantArrays, sensor_i: np.ndarray,
          sensor_f: np.ndarray, history: np.ndarray, noise: np.ndarray,
          readings: np.ndarray) -> None:
    """The readings of scan ``k`` in state ``y``: each sensor's true value of ``delay``
    scans ago (the first scan's before that), with noise drawn in the table's order,
    then its resolution or ADC; a limit switch from the true position now.

    ``history`` is the ring of true values, one row a scan, as deep as the longest delay
    plus one; row ``k`` of it is written here.
    """
    depth = history.shape[0]
    now = k % depth
    true_values(y, P, sensor_i, sensor_f, history[now])
    for j in range(sensor_i.shape[0]):
        kind = sensor_i[j, SENSOR_I.kind]
        if kind == AT_OR_BELOW:
            readings[j] = 1.0 if history[now, j] <= sensor_f[j, SENSOR_F.threshold] else 0.0
            continue
        if kind == AT_OR_ABOVE:
            readings[j] = 1.0 if history[now, j] >= sensor_f[j, SENSOR_F.threshold] else 0.0
            continue
        back = history[max(0, k - sensor_i[j, SENSOR_I.delay]) % depth, j]
        if kind == POSITION:
            readings[j] = measured_position(back, sensor_f[j, SENSOR_F.resolution],
                                            sensor_f[j, SENSOR_F.noise], noise)
        else:
            readings[j] = measured_pressure(back, sensor_f[j, SENSOR_F.p0],
                                            sensor_f[j, SENSOR_F.full_scale],
                                            sensor_i[j, SENSOR_I.bits],
                                            sensor_f[j, SENSOR_F.noise], noise)


@jitable
def controller_inputs(t: float, scan: float, sp_t: np.ndarray, sp_v: np.ndarray,
                      readings: np.ndarray, source: np.ndarray, inputs: np.ndarray) -> None:
    """A controller's inputs at the sample instant ``t`` [s]: each slot from its source
    (a sensor's reading, the time, the scan [s] or the set-point held from ``sp_t``)."""
    for j in range(source.size):
        s = source[j]
        if s >= 0:
            inputs[j] = readings[s]
        elif s == FROM_TIME:
            inputs[j] = t
        elif s == FROM_SCAN:
            inputs[j] = scan
        else:
            inputs[j] = held_value(sp_t, sp_v, t)


@jitable
def _log(st: DriverState, t: float, d: int, position: int, level: float) -> None:
    """A command in the log (counted beyond its room, which the caller sizes)."""
    n = st.n_log[0]
    if n < st.log.shape[0]:
        st.log[n, LOG_T] = t
        st.log[n, LOG_DRIVER] = d
        st.log[n, LOG_POSITION] = position
        st.log[n, LOG_LEVEL] = level
    st.n_log[0] = n + 1


@jitable
def switch_valve(d: int, t: float, target: int, force: bool, D: Drivers, st: DriverState,
                 A: Actuation, bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray) -> bool:
    """Tell switching driver ``d`` at ``t`` [s] to go to position ``target`` (-1: none):
    its spool starts after the solenoid delay, unless it is there or (without ``force``)
    its minimum on-time has not passed; a switch is logged.  False when a breakpoint row
    is full."""
    switched = drive(d, t, target, force, st.pos, st.since, A.delay, A.min_on, D.edges,
                     D.n_paths, D.pos_open, D.pos_tau, bp_t, bp_v, bp_n)
    if switched > 0:
        _log(st, t, d, st.pos[d], 0.0)
    return switched >= 0


@jitable
def set_level(d: int, t: float, u: float, D: Drivers, st: DriverState, A: Actuation,
              bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray) -> bool:
    """Give analogue driver ``d`` the command ``u`` [-] at ``t`` [s]: a proportional
    valve's -1..1 steps its command channel to ``(u + 1)/2``, a regulator's 0..1 to
    ``u``, after the output's delay; a change is logged.  False when a row is full."""
    centred = D.kind[d] == SPOOL
    level = 0.5 * (min(1.0, max(-1.0, u)) + 1.0) if centred else min(1.0, max(0.0, u))
    if level == st.level[d]:
        return True
    st.level[d] = level
    _log(st, t, d, -1, level)
    return track_ramp(bp_t, bp_v, bp_n, D.edges[d, 0], t + A.delay, 0.0, level)


@jitable
def actuate(t: float, scan: float, outputs: np.ndarray, D: Drivers, st: DriverState,
            A: Actuation, bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray) -> bool:
    """The controller's outputs at the sample instant ``t`` [s] to every driver, at the
    start of each PWM period (every scan without PWM).

    A switching valve goes to the position its command code (+1, 0, -1, rounded)
    selects; with PWM for ``duty * period`` (quantised to the PWM resolution, none
    shorter than it or than the minimum on-time), then back to its centre.  An analogue
    driver takes its command as it is (no PWM: refused at load).  False when a
    breakpoint row is full.
    """
    pwm = A.pwm != 0
    if pwm and not period_starts(t, A.pwm_period, scan):
        return True
    ok = True
    for d in range(D.kind.size):
        u = outputs[D.slot[d]]
        if D.kind[d] != SWITCHING:
            ok = set_level(d, t, float(u), D, st, A, bp_t, bp_v, bp_n) and ok
            continue
        code = round_half_even(u)
        target = D.code_pos[d, int(code) + 1] if -1.0 <= code <= 1.0 else -1
        if not pwm:
            ok = switch_valve(d, t, target, False, D, st, A, bp_t, bp_v, bp_n) and ok
            continue
        # PWM: the command for duty * period, then the closed centre for the rest
        res = A.pwm_resolution
        on = round_half_even(min(1.0, max(0.0, outputs[A.duty_slot])) * A.pwm_period
                             / res) * res
        centre = D.code_pos[d, 1]
        if target < 0 or target == centre or on < max(res, A.min_on):
            ok = switch_valve(d, t, centre, True, D, st, A, bp_t, bp_v, bp_n) and ok
            continue
        switched = switch_valve(d, t, target, True, D, st, A, bp_t, bp_v, bp_n)
        if switched and on < A.pwm_period:
            switched = switch_valve(d, t + on, centre, True, D, st, A, bp_t, bp_v, bp_n)
        ok = switched and ok
    return ok


@jitable
def disturbed_force(t: float, dist_t: np.ndarray, dist_v: np.ndarray, dist_body: np.ndarray,
                    force0: np.ndarray, force: np.ndarray) -> None:
    """The load force on each piston at ``t`` [s] [N]: its own, plus the last disturbance
    that has begun on it."""
    for j in range(dist_t.size):
        if t >= dist_t[j]:
            force[dist_body[j]] = force0[dist_body[j]] + dist_v[j]


def new_driver_state(D: Drivers, log_rows: int) -> DriverState:
    """The drivers at the start: in their initial positions, never switched, no analogue
    command given, room for ``log_rows`` commands."""
    n = D.kind.size
    return DriverState(D.initial.copy(), np.full(n, -np.inf), np.full(n, -1.0),
                       np.zeros((log_rows, LOG_COLUMNS)), np.zeros(1, dtype=np.int64))


def log_rows(scans: int, n_drivers: int) -> int:
    """Room for every command of ``scans`` scans: at most two per driver and scan (a PWM
    pulse's start and end)."""
    return 2 * scans * n_drivers + 1
