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
)
from pneumo.control.sensing import (
    held_value,
    measured_position,
    measured_pressure,
    period_starts,
    round_half_even,
)
from pneumo.control.track import drive, track_forget_before, track_segments
from pneumo.solvers.rodas import AT_END_STOP, OK, integrate
from pneumo.solvers.kernel import signals_pass

#: float settings of a loop, by name (numba freezes the indices into literals)
LoopF = namedtuple("LoopF", [
    "t_end", "scan", "rtol", "h_max", "x_resolution", "x_noise", "p_full_scale",
    "p_noise", "limit_band", "stroke", "p0", "pwm_period", "pwm_resolution", "delay",
    "min_on"])
#: integer settings of a loop
LoopI = namedtuple("LoopI", [
    "scans", "max_steps", "n_dyn", "x_delay", "p_delay", "x_state", "node_a", "node_b",
    "node_supply", "body", "pwm", "drivers", "p_bits"])
LF = LoopF(*range(len(LoopF._fields)))
LI = LoopI(*range(len(LoopI._fields)))

#: the actuators as arrays: every driver's path rows, path count, the opening of each
#: path in each position, the switching time into each position, the position each
#: command code (-1, 0, +1) selects (-1: none), and the initial position
Drivers = namedtuple("Drivers", ["edges", "n_paths", "pos_open", "pos_tau", "code_pos",
                                 "initial"])

# statuses beyond the integrator's (``rodas.OK`` ... ``rodas.AT_END_STOP``)
#: the run used its whole ``simulation.max_steps``
BUDGET = 10
#: more valve switches were planned ahead than a breakpoint row holds
TRACK_FULL = 11

#: columns of the command log: time [s], driver, position
CMD_T, CMD_DRIVER, CMD_POSITION = 0, 1, 2


@allocating
def _append(buf: np.ndarray, used: int, block: np.ndarray, skip: int) -> np.ndarray:
    """``block[skip:]`` written after the first ``used`` rows of ``buf`` (grown when full)."""
    rows = block.shape[0] - skip
    if used + rows > buf.shape[0]:
        grown = np.empty((max(2 * buf.shape[0], used + rows), buf.shape[1]), dtype=buf.dtype)
        for r in range(used):
            for c in range(buf.shape[1]):
                grown[r, c] = buf[r, c]
        buf = grown
    for r in range(rows):
        for c in range(buf.shape[1]):
            buf[used + r, c] = block[skip + r, c]
    return buf


@allocating
def _shrink(buf: np.ndarray, used: int) -> np.ndarray:
    """The first ``used`` rows of ``buf``, as a new array."""
    out = np.empty((used, buf.shape[1]), dtype=buf.dtype)
    for r in range(used):
        for c in range(buf.shape[1]):
            out[r, c] = buf[r, c]
    return out


@allocating
def closed_loop(step, P: PlantArrays, y0: np.ndarray, atol: np.ndarray,  # type: ignore[no-untyped-def]
                cf: np.ndarray, ci: np.ndarray, noise: np.ndarray, params: np.ndarray,
                n_states: int, sp_t: np.ndarray, sp_v: np.ndarray, dist_t: np.ndarray,
                dist_v: np.ndarray, force0: np.ndarray, D: Drivers, bp_t: np.ndarray,
                bp_v: np.ndarray, bp_n: np.ndarray):
    """Run the closed loop of ``ci[LI.scans]`` scans; see the module.

    Returns the status, the time and state it stopped at, the joined records (times,
    states, modes, events), the nine derived signals, the load force on every piston
    at every record, the sample log (times, inputs, outputs), the command log and the
    integrator's counters.
    """
    n = y0.size
    n_cyl = P.piston_i.shape[0]
    scans = ci[LI.scans]
    scan = cf[LF.scan]
    y = y0.copy()
    mode = np.zeros(n_cyl, dtype=np.int64)
    state = np.zeros(n_states)
    inputs = np.zeros(N_INPUTS)
    outputs = np.zeros(N_OUTPUTS)
    log_t = np.empty(scans)
    log_in = np.empty((scans, N_INPUTS))
    log_out = np.empty((scans, N_OUTPUTS))
    history = np.empty((scans, 4))
    force = force0.copy()
    n_drv = ci[LI.drivers]
    pos = np.empty(n_drv, dtype=np.int64)
    since = np.empty(n_drv)
    for d in range(n_drv):
        pos[d] = D.initial[d]
        since[d] = -np.inf
    cap = 4 * scans + 16
    T = np.empty((cap, 1))
    Y = np.empty((cap, n))
    M = np.empty((cap, n_cyl), dtype=np.int64)
    EV = np.empty((16, 6))
    FL = np.empty((cap, n_cyl))
    S_P = np.empty((cap, P.node_i.shape[0]))
    S_T = np.empty((cap, P.node_i.shape[0]))
    S_V = np.empty((cap, P.node_i.shape[0]))
    S_Q = np.empty((cap, P.path_i.shape[0]))
    S_F = np.empty((cap, n_cyl))
    S_A = np.empty((cap, n_cyl))
    S_O = np.empty((cap, P.path_i.shape[0]))
    S_FP = np.empty((cap, P.poppet_i.shape[0]))
    S_AP = np.empty((cap, P.poppet_i.shape[0]))
    CMD = np.empty((64, 3))
    n_cmd = 0
    n_rec = 0
    n_ev = 0
    stats = np.zeros(4, dtype=np.int64)
    left = ci[LI.max_steps]
    h_next = 0.0
    status = OK
    t_stop = 0.0
    p_last = np.empty(3)
    for k in range(scans):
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
        pwm = ci[LI.pwm] != 0
        if not pwm or period_starts(t0, cf[LF.pwm_period], scan):
            for d in range(n_drv):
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
        log_t[k] = t0
        for j in range(N_INPUTS):
            log_in[k, j] = inputs[j]
        for j in range(N_OUTPUTS):
            log_out[k, j] = outputs[j]
        for j in range(dist_t.size):
            if t0 >= dist_t[j]:
                # a disturbance adds to the load's own force
                force[ci[LI.body]] = force0[ci[LI.body]] + dist_v[j]
        track_forget_before(bp_t, bp_v, bp_n, t0)
        seg_t, seg_open = track_segments(bp_t, bp_v, bp_n, t0, t1)
        u = Inputs(seg_t, seg_open, force.copy())
        if left <= 0:
            status = BUDGET
            t_stop = t0
            break
        limit = min(ci[LI.max_steps], left)
        status, t_reached, h_next, t_out, y_out, mode_out, events, st = integrate(
            y, mode, t0, t1, h_next, 1 if k == 0 else 0, 1, cf[LF.rtol], atol,
            min(cf[LF.h_max], scan), limit, ci[LI.n_dyn], P, u)
        for j in range(4):
            stats[j] += st[j]
        if status == AT_END_STOP:
            status = OK  # as the reference loop: the next scan goes on from there
        if status != OK:
            t_stop = t_reached
            for i in range(n):
                y[i] = y_out[y_out.shape[0] - 1, i]
            break
        rows = t_out.shape[0]
        left -= max(1, rows - 1)
        skip = 0 if k == 0 else 1
        PP, TT, VV, QQ, FF, AA, OO, FPP, APP = signals_pass(t_out[:, 0].copy(), y_out, mode_out,
                                                         P, u)
        T = _append(T, n_rec, t_out, skip)
        Y = _append(Y, n_rec, y_out, skip)
        M = _append(M, n_rec, mode_out, skip)
        S_P = _append(S_P, n_rec, PP, skip)
        S_T = _append(S_T, n_rec, TT, skip)
        S_V = _append(S_V, n_rec, VV, skip)
        S_Q = _append(S_Q, n_rec, QQ, skip)
        S_F = _append(S_F, n_rec, FF, skip)
        S_A = _append(S_A, n_rec, AA, skip)
        S_O = _append(S_O, n_rec, OO, skip)
        S_FP = _append(S_FP, n_rec, FPP, skip)
        S_AP = _append(S_AP, n_rec, APP, skip)
        FL = _append(FL, n_rec, _tiled(force, rows), skip)
        EV = _append(EV, n_ev, events, 0)
        n_ev += events.shape[0]
        n_rec += rows - skip
        last = rows - 1
        for i in range(n):
            y[i] = y_out[last, i]
        for c in range(n_cyl):
            mode[c] = mode_out[last, c]
        t_stop = t1
    return (status, t_stop, y.copy(), _shrink(T, n_rec)[:, 0].copy(), _shrink(Y, n_rec),
            _shrink(M, n_rec), _shrink(EV, n_ev), _shrink(S_P, n_rec), _shrink(S_T, n_rec),
            _shrink(S_V, n_rec), _shrink(S_Q, n_rec), _shrink(S_F, n_rec),
            _shrink(S_A, n_rec), _shrink(S_O, n_rec), _shrink(S_FP, n_rec),
            _shrink(S_AP, n_rec), _shrink(FL, n_rec), log_t, log_in, log_out,
            _shrink(CMD, n_cmd), stats)


@allocating
def _tiled(force: np.ndarray, rows: int) -> np.ndarray:
    """``force`` repeated on ``rows`` rows."""
    out = np.empty((rows, force.size))
    for r in range(rows):
        for c in range(force.size):
            out[r, c] = force[c]
    return out


@allocating
def _switch(d: int, t: float, target: int, force: bool, pos: np.ndarray, since: np.ndarray,
            cf: np.ndarray, D: Drivers, bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray,
            cmd: np.ndarray, n_cmd: int) -> tuple[bool, np.ndarray, int]:
    """:func:`pneumo.control.track.drive` with this loop's actuation settings, a switch
    logged in ``cmd``; False when a breakpoint row is full."""
    switched = drive(d, t, target, force, pos, since, cf[LF.delay], cf[LF.min_on], D.edges,
                     D.n_paths, D.pos_open, D.pos_tau, bp_t, bp_v, bp_n)
    if switched > 0:
        row = np.empty((1, 3))
        row[0, CMD_T] = t
        row[0, CMD_DRIVER] = d
        row[0, CMD_POSITION] = pos[d]
        cmd = _append(cmd, n_cmd, row, 0)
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
def closed_loop_flat(step, y0: np.ndarray, atol: np.ndarray,  # type: ignore[no-untyped-def]
                     cf: np.ndarray, ci: np.ndarray, noise: np.ndarray, params: np.ndarray,
                     n_states: int, sp_t: np.ndarray, sp_v: np.ndarray, dist_t: np.ndarray,
                     dist_v: np.ndarray, force0: np.ndarray, edges: np.ndarray,
                     n_paths: np.ndarray, pos_open: np.ndarray, pos_tau: np.ndarray,
                     code_pos: np.ndarray, initial: np.ndarray, bp_t: np.ndarray,
                     bp_v: np.ndarray, bp_n: np.ndarray, gas: np.ndarray, node_i: np.ndarray,
                     node_f: np.ndarray, path_i: np.ndarray, iso_f: np.ndarray,
                     nozzle_f: np.ndarray, pipe_f: np.ndarray, linear_f: np.ndarray,
                     piston_i: np.ndarray, piston_f: np.ndarray, poppet_i: np.ndarray,
                     poppet_f: np.ndarray, spear_i: np.ndarray, spear_f: np.ndarray):
    """:func:`closed_loop` with flat arguments: the compiled entry point."""
    P = PlantArrays(gas, node_i, node_f, path_i, iso_f, nozzle_f, pipe_f, linear_f, piston_i,
                    piston_f, poppet_i, poppet_f, spear_i, spear_f)
    D = Drivers(edges, n_paths, pos_open, pos_tau, code_pos, initial)
    return closed_loop(step, P, y0, atol, cf, ci, noise, params, n_states, sp_t, sp_v, dist_t,
                       dist_v, force0, D, bp_t, bp_v, bp_n)
