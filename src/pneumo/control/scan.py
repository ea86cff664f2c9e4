"""The closed loop compiled whole: sensors, controller step, actuators and plant, no
Python per scan.

Scan after scan, as the reference loop (:meth:`pneumo.control.loop.ControlledRun.run`)
does it, with the same loop core (:mod:`pneumo.control.loop_core`): measure the true
state, delay, add noise and quantise it; call the controller's step (a numba-compiled
function passed in as a first-class function, so that one compiled loop runs every
controller); turn its commands into valve switches (solenoid delay, spool travel,
minimum on-time, PWM) on the opening track; integrate the plant to the next sample
instant with the same integrator; derive the signals of that piece.  The two loops
give the same commands at every scan and the same figures.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np

from pneumo._jit import allocating
from pneumo.circuit.layout import Inputs, PlantArrays
from pneumo.control.interface import Step
from pneumo.control.loop_core import (
    Actuation,
    Drivers,
    DriverState,
    actuate,
    controller_inputs,
    disturbed_force,
    sense,
)
from pneumo.control.track import track_forget_before, track_segments
from pneumo.solvers.kernel import new_work, signals_rows
from pneumo.solvers.rodas import AT_END_STOP, OK, grow_rows, integrate_into, new_step_work
from pneumo.solvers.signatures import PLANT_TYPES, STEP

#: float settings of a loop, by name (numba freezes the indices into literals)
LoopF = namedtuple("LoopF", ["t_end", "scan", "rtol", "h_max", "delay", "min_on",
                             "pwm_period", "pwm_resolution", "h_next", "t_record"])
#: integer settings of a loop: scans, the step budget, the plant's dynamic states, PWM
#: on (1) or off, the duty's output slot, the number of controller outputs
LoopI = namedtuple("LoopI", ["scans", "max_steps", "n_dyn", "pwm", "duty_slot", "outputs",
                             "first_scan", "last_scan", "left"])
#: a slice of the scans at a time: :func:`closed_loop` runs the scans
#: ``ci[LI.first_scan]`` to ``ci[LI.last_scan] - 1`` and returns to Python, so that a
#: signal is handled between slices.  What one slice hands on to the next: the state
#: ``y``, the modes, the controller's state and outputs, the driver state, the sensors'
#: ring of true values, the noise generator and the opening track (all updated in
#: place), and ``LF.h_next`` (the next step), ``LF.t_record`` (the time of the last
#: record) and ``LI.left`` (the steps left of the budget), written back
LF = LoopF(*range(len(LoopF._fields)))
LI = LoopI(*range(len(LoopI._fields)))

#: the compiled entry's arguments after the controller's step, in order, with their numba
#: types: the state (updated in place), the loop's settings, the controller's parameters,
#: the modes, the controller's state and outputs (updated in place),
#: the sensor table with its ring of true values, each controller input's source, the
#: set-point and the disturbances, the driver table (:class:`~pneumo.control.loop_core.
#: Drivers`), the opening track and the plant's tables
ARGUMENTS = (
    ("y", "float64[::1]"), ("atol", "float64[::1]"), ("cf", "float64[::1]"),
    ("ci", "int64[::1]"), ("noise", "uint64[::1]"), ("params", "float64[::1]"),
    ("mode", "int64[::1]"), ("state", "float64[::1]"), ("outputs", "float64[::1]"),
    ("sensor_i", "int64[:, ::1]"), ("sensor_f", "float64[:, ::1]"),
    ("history", "float64[:, ::1]"), ("sources", "int64[::1]"), ("sp_t", "float64[::1]"),
    ("sp_v", "float64[::1]"), ("dist_t", "float64[::1]"), ("dist_v", "float64[::1]"),
    ("dist_body", "int64[::1]"), ("force0", "float64[::1]"),
    ("edges", "int64[:, ::1]"), ("n_paths", "int64[::1]"), ("pos_open", "float64[:, :, ::1]"),
    ("pos_tau", "float64[:, ::1]"), ("code_pos", "int64[:, ::1]"), ("initial", "int64[::1]"),
    ("kind", "int64[::1]"), ("slot", "int64[::1]"), ("state_pos", "int64[::1]"),
    ("state_since", "float64[::1]"), ("state_level", "float64[::1]"),
    ("state_log", "float64[:, ::1]"), ("state_n_log", "int64[::1]"),
    ("bp_t", "float64[:, ::1]"), ("bp_v", "float64[:, ::1]"), ("bp_n", "int64[::1]"),
    *PLANT_TYPES,
)
_TABLE = "float64[:, ::1]"
#: the compiled entry's numba signature (the ahead-of-time build's and the JIT's)
SIGNATURE = (
    "Tuple((int64, float64, float64[::1], float64[::1], float64[:, ::1], int64[:, ::1], "
    + ", ".join([_TABLE] * 11) + ", float64[::1], float64[:, ::1], float64[:, ::1], "
    "float64[:, ::1], int64[::1]))"
    f"(FunctionType({STEP}), " + ", ".join(t for _, t in ARGUMENTS) + ")"
)

# statuses beyond the integrator's (``rodas.OK`` ... ``rodas.AT_END_STOP``)
#: the run used its whole ``simulation.max_steps``
BUDGET = 10
#: more valve switches were planned ahead than a breakpoint row holds
TRACK_FULL = 11


def flat_arguments(values: dict[str, Any]) -> tuple[Any, ...]:
    """The compiled entry's arguments after the step, in :data:`ARGUMENTS` order, from
    ``values`` by name (every name given, no other)."""
    names = [name for name, _ in ARGUMENTS]
    if set(values) != set(names):
        missing, extra = sorted(set(names) - set(values)), sorted(set(values) - set(names))
        raise TypeError(f"closed loop arguments: missing {missing}, unknown {extra}")
    return tuple(values[name] for name in names)


#: the derived signals of every record (see :func:`pneumo.solvers.kernel.signals_pass`)
Signals = namedtuple("Signals", ["p", "T", "V", "q", "F", "a", "opening", "F_poppet",
                                 "a_poppet"])


@allocating
def _new_signals(rows: int, P: PlantArrays) -> Signals:
    """Room for the signals of ``rows`` records."""
    n_nodes, n_paths = P.node_i.shape[0], P.path_i.shape[0]
    n_cyl, n_pop = P.piston_i.shape[0], P.poppet_i.shape[0]
    return Signals(np.empty((rows, n_nodes)), np.empty((rows, n_nodes)),
                   np.empty((rows, n_nodes)), np.empty((rows, n_paths)),
                   np.empty((rows, n_cyl)), np.empty((rows, n_cyl)),
                   np.empty((rows, n_paths)), np.empty((rows, n_pop)),
                   np.empty((rows, n_pop)))


@allocating
def _grown_signals(S: Signals, rows: int) -> Signals:
    """Every signal array with room for ``rows`` rows."""
    return Signals(grow_rows(S.p, rows), grow_rows(S.T, rows), grow_rows(S.V, rows),
                   grow_rows(S.q, rows), grow_rows(S.F, rows), grow_rows(S.a, rows),
                   grow_rows(S.opening, rows), grow_rows(S.F_poppet, rows),
                   grow_rows(S.a_poppet, rows))


@allocating
def closed_loop(step: Step, P: PlantArrays, y: np.ndarray, atol: np.ndarray,
                cf: np.ndarray, ci: np.ndarray, noise: np.ndarray, params: np.ndarray,
                mode: np.ndarray, state: np.ndarray, outputs: np.ndarray,
                sensor_i: np.ndarray, sensor_f: np.ndarray, history: np.ndarray,
                sources: np.ndarray, sp_t: np.ndarray, sp_v: np.ndarray,
                dist_t: np.ndarray, dist_v: np.ndarray, dist_body: np.ndarray,
                force0: np.ndarray, D: Drivers, st: DriverState, bp_t: np.ndarray,
                bp_v: np.ndarray, bp_n: np.ndarray) -> tuple[Any, ...]:
    """Run the scans ``ci[LI.first_scan]`` to ``ci[LI.last_scan] - 1`` of the closed loop
    of ``ci[LI.scans]`` scans, from the state ``y``, the modes, the controller's state and
    outputs and the driver state ``st`` (all updated in place to where it stops); see the
    module and :data:`LoopI`.

    Returns the status, the time and state it stopped at, the records of these scans
    (times, states, modes, events; after the first slice, row 0 is the last record of
    the slice before, whose signals are not computed: the caller drops it), the nine
    derived signals, the load force on every piston at every record, the sample log of
    these scans (times, inputs, outputs), the command log of the run so far (in ``st``,
    returned as its rows) and the integrator's counters of these scans.
    """
    n = y.size
    n_cyl = P.piston_i.shape[0]
    scans = ci[LI.scans]
    k_first, k_last = ci[LI.first_scan], ci[LI.last_scan]
    k_count = k_last - k_first
    scan = cf[LF.scan]
    A = Actuation(cf[LF.delay], cf[LF.min_on], ci[LI.pwm], cf[LF.pwm_period],
                  cf[LF.pwm_resolution], ci[LI.duty_slot])
    n_in, n_out = sources.size, ci[LI.outputs]
    inputs = np.zeros(n_in)
    readings = np.zeros(sensor_i.shape[0])
    log_t = np.empty(k_count)
    log_in = np.empty((k_count, n_in))
    log_out = np.empty((k_count, n_out))
    # the load force is a function of the time alone (see disturbed_force): no carry
    force = force0.copy()
    cap = 2 * k_count + 16
    T = np.empty((cap, 1))
    Y = np.empty((cap, n))
    M = np.empty((cap, n_cyl), dtype=np.int64)
    EV = np.empty((16, 6))
    FL = np.empty((cap, n_cyl))
    S = _new_signals(cap, P)
    w = new_work(P)
    w_sig = new_work(P)
    dy = np.empty(n)
    sw = new_step_work(n, n_cyl)
    # np.int64, not literals: the integrator's callees are compiled for int64 counts
    n_rec: int = np.int64(0)  # type: ignore[assignment]
    n_ev: int = np.int64(0)  # type: ignore[assignment]
    if k_first > 0:
        # the last record of the slice before, again: a record's signals depend on the
        # one before it (the segment a record on a boundary belongs to)
        T[0, 0] = cf[LF.t_record]
        for i in range(n):
            Y[0, i] = y[i]
        for c in range(n_cyl):
            M[0, c] = mode[c]
        n_rec += 1
    left = ci[LI.left]
    h_next = cf[LF.h_next]
    status = OK
    t_stop = k_first * scan
    for k in range(k_first, k_last):
        t0 = k * scan
        t1 = cf[LF.t_end] if k == scans - 1 else (k + 1) * scan
        sense(k, y, P, sensor_i, sensor_f, history, noise, readings)
        controller_inputs(t0, scan, sp_t, sp_v, readings, sources, inputs)
        step(params, state, inputs, outputs)
        if not actuate(t0, scan, outputs, D, st, A, bp_t, bp_v, bp_n):
            status = TRACK_FULL
            t_stop = t0
            break
        log_t[k - k_first] = t0
        for j in range(n_in):
            log_in[k - k_first, j] = inputs[j]
        for j in range(n_out):
            log_out[k - k_first, j] = outputs[j]
        disturbed_force(t0, dist_t, dist_v, dist_body, force0, force)
        track_forget_before(bp_t, bp_v, bp_n, t0)
        seg_t, seg_open = track_segments(bp_t, bp_v, bp_n, t0, t1)
        u = Inputs(seg_t, seg_open, force)  # used within this scan only: no copy
        if left <= 0:
            status = BUDGET
            t_stop = t0
            break
        limit = min(ci[LI.max_steps], left)
        first = n_rec
        status, t_reached, h_next, T, Y, M, n_rec, EV, n_ev = integrate_into(
            y, mode, t0, t1, h_next, 1 if k == 0 else 0, 1, cf[LF.rtol], atol,
            min(cf[LF.h_max], scan), limit, ci[LI.n_dyn], P, u, w, sw, T, Y, M, n_rec, EV,
            n_ev, 1 if k == 0 else 0)
        if status == AT_END_STOP:
            status = OK  # as the reference loop: the next scan goes on from there
        if status != OK:
            t_stop = t_reached
            break
        # the records after the piece's first, as the reference loop's budget counts them
        left -= max(1, n_rec - first - (1 if k == 0 else 0))
        if T.shape[0] > S.p.shape[0]:
            S = _grown_signals(S, T.shape[0])
            FL = grow_rows(FL, T.shape[0])
        signals_rows(T[:, 0], Y, M, first, n_rec, P, u, S.p, S.T, S.V, S.q, S.F, S.a,
                     S.opening, S.F_poppet, S.a_poppet, dy, w_sig)
        for r in range(first, n_rec):
            for c in range(n_cyl):
                FL[r, c] = force[c]
        t_stop = t1
    kept = n_rec
    ci[LI.left] = left
    cf[LF.h_next] = h_next
    if n_rec > 0:
        cf[LF.t_record] = T[n_rec - 1, 0]
    return (status, t_stop, y.copy(), grow_rows(T, kept)[:, 0].copy(), grow_rows(Y, kept),
            grow_rows(M, kept), grow_rows(EV, n_ev), grow_rows(S.p, kept), grow_rows(S.T, kept),
            grow_rows(S.V, kept), grow_rows(S.q, kept), grow_rows(S.F, kept), grow_rows(S.a, kept),
            grow_rows(S.opening, kept), grow_rows(S.F_poppet, kept), grow_rows(S.a_poppet, kept),
            grow_rows(FL, kept), log_t, log_in, log_out, grow_rows(st.log, st.n_log[0]),
            sw.stats.copy())


@allocating
def closed_loop_flat(step: Step, y: np.ndarray, atol: np.ndarray, cf: np.ndarray,
                     ci: np.ndarray, noise: np.ndarray, params: np.ndarray,
                     mode: np.ndarray, state: np.ndarray, outputs: np.ndarray,
                     sensor_i: np.ndarray, sensor_f: np.ndarray, history: np.ndarray,
                     sources: np.ndarray, sp_t: np.ndarray, sp_v: np.ndarray,
                     dist_t: np.ndarray, dist_v: np.ndarray, dist_body: np.ndarray,
                     force0: np.ndarray, edges: np.ndarray, n_paths: np.ndarray,
                     pos_open: np.ndarray, pos_tau: np.ndarray, code_pos: np.ndarray,
                     initial: np.ndarray, kind: np.ndarray, slot: np.ndarray,
                     state_pos: np.ndarray, state_since: np.ndarray, state_level: np.ndarray,
                     state_log: np.ndarray, state_n_log: np.ndarray, bp_t: np.ndarray,
                     bp_v: np.ndarray, bp_n: np.ndarray, gas: np.ndarray, node_i: np.ndarray,
                     node_f: np.ndarray, path_i: np.ndarray, iso_f: np.ndarray,
                     nozzle_f: np.ndarray, pipe_f: np.ndarray, linear_f: np.ndarray,
                     piston_i: np.ndarray, piston_f: np.ndarray, poppet_i: np.ndarray,
                     poppet_f: np.ndarray, spear_i: np.ndarray, spear_f: np.ndarray,
                     spool_i: np.ndarray, spool_f: np.ndarray) -> tuple[Any, ...]:
    """:func:`closed_loop` with flat arguments (:data:`ARGUMENTS`): the compiled entry."""
    P = PlantArrays(gas, node_i, node_f, path_i, iso_f, nozzle_f, pipe_f, linear_f, piston_i,
                    piston_f, poppet_i, poppet_f, spear_i, spear_f, spool_i, spool_f)
    D = Drivers(edges, n_paths, pos_open, pos_tau, code_pos, initial, kind, slot)
    st = DriverState(state_pos, state_since, state_level, state_log, state_n_log)
    return closed_loop(step, P, y, atol, cf, ci, noise, params, mode, state, outputs,
                       sensor_i, sensor_f, history, sources, sp_t, sp_v, dist_t, dist_v,
                       dist_body, force0, D, st, bp_t, bp_v, bp_n)
