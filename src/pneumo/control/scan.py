"""The closed loop compiled whole: sensors, controller step, actuators and plant, no
Python per scan.

Scan after scan, as the reference loop (:meth:`pneumo.control.loop.ControlledRun.run`)
does it: measure the true state (position, chamber and supply pressures), delay,
add noise and quantise it; call the controller's step (a numba-compiled function
passed in as a first-class function, so that one compiled loop runs every
controller); turn its commands into valve switches (solenoid delay, spool travel,
minimum on-time, PWM) on the opening track; integrate the plant to the next
sample instant with the same integrator; derive the signals of that piece.  The
two loops give the same commands at every scan and the same figures.
"""

from __future__ import annotations

from collections import namedtuple
from typing import Any

import numpy as np

from pneumo._jit import allocating, jitable
from pneumo.circuit.layout import Inputs, PlantArrays
from pneumo.circuit.state import gas_state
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
    O_DUTY,
    Step,
)
from pneumo.control.sensing import (
    held_value,
    measured_position,
    measured_pressure,
    period_starts,
    round_half_even,
)
from pneumo.control.track import drive, track_forget_before, track_ramp, track_segments
from pneumo.solvers.kernel import Work, signals_rows
from pneumo.solvers.rodas import AT_END_STOP, OK, grow_rows, integrate_into, new_step_work

#: float settings of a loop, by name (numba freezes the indices into literals)
LoopF = namedtuple("LoopF", [
    "t_end", "scan", "rtol", "h_max", "x_resolution", "x_noise", "p_full_scale",
    "p_noise", "limit_band", "stroke", "p0", "pwm_period", "pwm_resolution", "delay",
    "min_on", "h_next", "t_record"])
#: integer settings of a loop
LoopI = namedtuple("LoopI", [
    "scans", "max_steps", "n_dyn", "x_delay", "p_delay", "x_state", "node_a", "node_b",
    "node_supply", "body", "pwm", "drivers", "p_bits", "first_scan", "last_scan", "left"])
LF = LoopF(*range(len(LoopF._fields)))
LI = LoopI(*range(len(LoopI._fields)))

#: the actuators as arrays: every driver's path rows, path count, the opening of each
#: path in each position, the switching time into each position, the position each
#: command code (-1, 0, +1) selects (-1: none), the initial position, and whether the
#: driver is a proportional valve's (1: its one path is the command channel, which the
#: command steps to ``(u + 1)/2`` after the delay) or a proportional regulator's (2: the
#: command, clipped to 0..1, is the channel's opening)
Drivers = namedtuple("Drivers", ["edges", "n_paths", "pos_open", "pos_tau", "code_pos",
                                 "initial", "analog"])
#: what a run of scans hands on to the next (:func:`closed_loop` runs a slice of the scans
#: and returns to Python): the modes, the controller's state and outputs, every driver's
#: position, time of its last switch and last analogue level, and the true state at
#: every sample instant (the sensors' delays read back in it); with the state ``y``, the
#: noise generator and the opening track (updated in place) and ``LF.h_next``,
#: ``LF.t_record`` (the time of the last record), ``LI.left`` (written back)
Carry = namedtuple("Carry", ["mode", "state", "outputs", "pos", "since", "level",
                             "history"])

# statuses beyond the integrator's (``rodas.OK`` ... ``rodas.AT_END_STOP``)
#: the run used its whole ``simulation.max_steps``
BUDGET = 10
#: more valve switches were planned ahead than a breakpoint row holds
TRACK_FULL = 11

#: columns of the command log: time [s], driver, position
CMD_T, CMD_DRIVER, CMD_POSITION = 0, 1, 2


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
                sp_t: np.ndarray, sp_v: np.ndarray, dist_t: np.ndarray,
                dist_v: np.ndarray, force0: np.ndarray, D: Drivers, bp_t: np.ndarray,
                bp_v: np.ndarray, bp_n: np.ndarray, C: Carry) -> tuple[Any, ...]:
    """Run the scans ``ci[LI.first_scan]`` to ``ci[LI.last_scan] - 1`` of the closed loop of
    ``ci[LI.scans]`` scans from the state ``y`` and the carry ``C`` (all updated in place
    to where it stops); see the module.

    Returns the status, the time and state it stopped at, the records of these scans
    (times, states, modes, events), the nine derived signals, the load force on every
    piston at every record, the sample log (times, inputs, outputs), the command log
    and the integrator's counters.
    """
    n = y.size
    n_cyl = P.piston_i.shape[0]
    scans = ci[LI.scans]
    k_first, k_last = ci[LI.first_scan], ci[LI.last_scan]
    scan = cf[LF.scan]
    mode, state, outputs, history = C.mode, C.state, C.outputs, C.history
    pos, since, level = C.pos, C.since, C.level
    inputs = np.zeros(N_INPUTS)
    log_t = np.empty(k_last - k_first)
    log_in = np.empty((k_last - k_first, N_INPUTS))
    log_out = np.empty((k_last - k_first, N_OUTPUTS))
    # a disturbance sets the force from the load's own at every scan from its time on
    force = force0.copy()
    n_drv = ci[LI.drivers]
    cap = 2 * (k_last - k_first) + 16
    T = np.empty((cap, 1))
    Y = np.empty((cap, n))
    M = np.empty((cap, n_cyl), dtype=np.int64)
    EV = np.empty((16, 6))
    FL = np.empty((cap, n_cyl))
    S = _new_signals(cap, P)
    n_nodes, n_paths = P.node_i.shape[0], P.path_i.shape[0]
    w = Work(np.empty(n_nodes), np.empty(n_nodes), np.empty(n_nodes), np.empty(n_paths),
             np.empty(n_cyl), np.empty(P.poppet_i.shape[0]))
    w_sig = Work(np.empty(n_nodes), np.empty(n_nodes), np.empty(n_nodes), np.empty(n_paths),
                 np.empty(n_cyl), np.empty(P.poppet_i.shape[0]))
    dy = np.empty(n)
    sw = new_step_work(n, n_cyl)
    CMD = np.empty((64, 3))
    n_cmd = 0
    # np.int64, not literals: the integrator's callees are compiled for int64 counts
    n_rec: int = np.int64(0)  # type: ignore[assignment]
    n_ev: int = np.int64(0)  # type: ignore[assignment]
    if k_first > 0:
        # the last record of the slice before, again: a record's signals depend on the one
        # before it (the segment a record on a boundary belongs to); the caller drops it
        T[0, 0] = cf[LF.t_record]
        for i in range(n):
            Y[0, i] = y[i]
        for c in range(n_cyl):
            M[0, c] = mode[c]
        n_rec += 1
    left = ci[LI.left]
    h_next = cf[LF.h_next]
    status = OK
    t_stop = 0.0
    p_last = np.empty(3)
    pwm = ci[LI.pwm] != 0
    for k in range(k_first, k_last):
        t0 = k * scan
        t1 = cf[LF.t_end] if k == scans - 1 else (k + 1) * scan
        # the true state at the sample instant: the pressures as the kernel computes them
        x_true = y[ci[LI.x_state]]
        _measure_pressures(y, P, ci, cf[LF.p0], p_last)
        history[k, 0] = x_true
        history[k, 1] = p_last[0]
        history[k, 2] = p_last[1]
        history[k, 3] = p_last[2]
        kx = max(0, k - ci[LI.x_delay])
        kp = max(0, k - ci[LI.p_delay])
        inputs[I_T] = t0
        inputs[I_DT] = scan
        inputs[I_X] = measured_position(history[kx, 0], cf[LF.x_resolution], cf[LF.x_noise],
                                        noise)
        inputs[I_PA] = measured_pressure(history[kp, 1], cf[LF.p0], cf[LF.p_full_scale],
                                         ci[LI.p_bits], cf[LF.p_noise], noise)
        inputs[I_PB] = measured_pressure(history[kp, 2], cf[LF.p0], cf[LF.p_full_scale],
                                         ci[LI.p_bits], cf[LF.p_noise], noise)
        inputs[I_PS] = measured_pressure(history[kp, 3], cf[LF.p0], cf[LF.p_full_scale],
                                         ci[LI.p_bits], cf[LF.p_noise], noise)
        inputs[I_SP] = held_value(sp_t, sp_v, t0)
        band = cf[LF.limit_band]
        inputs[I_LIM_RET] = 1.0 if x_true <= band else 0.0
        inputs[I_LIM_EXT] = 1.0 if x_true >= cf[LF.stroke] - band else 0.0
        step(params, state, inputs, outputs)
        if not pwm or period_starts(t0, cf[LF.pwm_period], scan):
            for d in range(n_drv):
                if D.analog[d] != 0:
                    # a continuous command (no PWM for a proportional valve: refused at load):
                    # a valve's -1..1 about its centre, a regulator's 0..1
                    if D.analog[d] == 1:
                        target_level = 0.5 * (min(1.0, max(-1.0, outputs[d])) + 1.0)
                    else:
                        target_level = min(1.0, max(0.0, outputs[d]))
                    if target_level != level[d]:
                        level[d] = target_level
                        if not track_ramp(bp_t, bp_v, bp_n, D.edges[d, 0], t0 + cf[LF.delay],
                                          0.0, target_level):
                            status = TRACK_FULL
                    continue
                code = round_half_even(outputs[d])
                target = D.code_pos[d, int(code) + 1] if -1.0 <= code <= 1.0 else -1
                if not pwm:
                    ok, CMD, n_cmd = _switch(d, t0, target, False, pos, since, cf, D, bp_t,
                                             bp_v, bp_n, CMD, n_cmd)
                    if not ok:
                        status = TRACK_FULL
                    continue
                # PWM: the command for duty * period, then the closed centre for the rest
                res = cf[LF.pwm_resolution]
                duty = min(1.0, max(0.0, outputs[O_DUTY]))
                on = round_half_even(duty * cf[LF.pwm_period] / res) * res
                centre = D.code_pos[d, 1]
                if target < 0 or target == centre or on < max(res, cf[LF.min_on]):
                    ok, CMD, n_cmd = _switch(d, t0, centre, True, pos, since, cf, D, bp_t,
                                             bp_v, bp_n, CMD, n_cmd)
                else:
                    ok, CMD, n_cmd = _switch(d, t0, target, True, pos, since, cf, D, bp_t,
                                             bp_v, bp_n, CMD, n_cmd)
                    if ok and on < cf[LF.pwm_period]:
                        ok, CMD, n_cmd = _switch(d, t0 + on, centre, True, pos, since, cf, D,
                                                 bp_t, bp_v, bp_n, CMD, n_cmd)
                if not ok:
                    status = TRACK_FULL
            if status != OK:
                t_stop = t0
                break
        log_t[k - k_first] = t0
        for j in range(N_INPUTS):
            log_in[k - k_first, j] = inputs[j]
        for j in range(N_OUTPUTS):
            log_out[k - k_first, j] = outputs[j]
        for j in range(dist_t.size):
            if t0 >= dist_t[j]:
                # a disturbance adds to the load's own force
                force[ci[LI.body]] = force0[ci[LI.body]] + dist_v[j]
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
            grow_rows(FL, kept), log_t, log_in, log_out, grow_rows(CMD, n_cmd), sw.stats.copy())


@allocating
def _switch(d: int, t: float, target: int, force: bool, pos: np.ndarray, since: np.ndarray,
            cf: np.ndarray, D: Drivers, bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray,
            cmd: np.ndarray, n_cmd: int) -> tuple[bool, np.ndarray, int]:
    """:func:`pneumo.control.track.drive` with this loop's actuation settings, a switch
    logged in ``cmd``; False when a breakpoint row is full."""
    switched = drive(d, t, target, force, pos, since, cf[LF.delay], cf[LF.min_on], D.edges,
                     D.n_paths, D.pos_open, D.pos_tau, bp_t, bp_v, bp_n)
    if switched > 0:
        if n_cmd >= cmd.shape[0]:
            cmd = grow_rows(cmd, 2 * cmd.shape[0])
        cmd[n_cmd, CMD_T] = t
        cmd[n_cmd, CMD_DRIVER] = d
        cmd[n_cmd, CMD_POSITION] = pos[d]
        n_cmd += 1
    return switched >= 0, cmd, n_cmd


@jitable
def _measure_pressures(y: np.ndarray, P: PlantArrays, ci: np.ndarray, p0: float,
                       out: np.ndarray) -> None:
    """True pressures of chamber A, chamber B and the supply [Pa] (p0 for a missing node)."""
    for j in range(3):
        node = ci[LI.node_a + j]
        out[j] = gas_state(node, y, P)[0] if node >= 0 else p0


@allocating
def closed_loop_flat(step: Step, y: np.ndarray, atol: np.ndarray,
                     cf: np.ndarray, ci: np.ndarray, noise: np.ndarray, params: np.ndarray,
                     sp_t: np.ndarray, sp_v: np.ndarray, dist_t: np.ndarray,
                     dist_v: np.ndarray, force0: np.ndarray, edges: np.ndarray,
                     n_paths: np.ndarray, pos_open: np.ndarray, pos_tau: np.ndarray,
                     code_pos: np.ndarray, initial: np.ndarray, analog: np.ndarray,
                     bp_t: np.ndarray,
                     bp_v: np.ndarray, bp_n: np.ndarray, gas: np.ndarray, node_i: np.ndarray,
                     node_f: np.ndarray, path_i: np.ndarray, iso_f: np.ndarray,
                     nozzle_f: np.ndarray, pipe_f: np.ndarray, linear_f: np.ndarray,
                     piston_i: np.ndarray, piston_f: np.ndarray, poppet_i: np.ndarray,
                     poppet_f: np.ndarray, spear_i: np.ndarray, spear_f: np.ndarray,
                     spool_i: np.ndarray, spool_f: np.ndarray, mode: np.ndarray,
                     state: np.ndarray, outputs: np.ndarray, pos: np.ndarray,
                     since: np.ndarray, level: np.ndarray,
                     history: np.ndarray) -> tuple[Any, ...]:
    """:func:`closed_loop` with flat arguments: the compiled entry point."""
    P = PlantArrays(gas, node_i, node_f, path_i, iso_f, nozzle_f, pipe_f, linear_f, piston_i,
                    piston_f, poppet_i, poppet_f, spear_i, spear_f, spool_i, spool_f)
    D = Drivers(edges, n_paths, pos_open, pos_tau, code_pos, initial, analog)
    return closed_loop(step, P, y, atol, cf, ci, noise, params, sp_t, sp_v, dist_t, dist_v,
                       force0, D, bp_t, bp_v, bp_n,
                       Carry(mode, state, outputs, pos, since, level, history))
