"""A hybrid integrator: Rosenbrock RODAS4 with state events and time segments.

RODAS4 (Hairer and Wanner, Solving ODEs II, 2nd ed., sec. IV.7; coefficients of
their ``rodas.f``, METH = 1) is a stiffly accurate, L-stable linearly implicit
method of order 4 with an embedded order-3 estimate.  The chamber equations
are mildly stiff (the laminar region of a valve path against a small dead
volume gives eigenvalues of several thousand 1/s), which limits explicit
methods to sub-millisecond steps; RODAS4 is not limited that way.

The integrator knows states, modes and events only.  It never steps across a
segment boundary (where valve openings may jump), it locates state events on
the cubic Hermite interpolant of each step, re-integrates to the event time
and applies the event map.  The whole loop runs in compiled code.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from pneumo._jit import allocating, jitable
from pneumo.circuit.layout import NOZZLE, PATH, POPPET
from pneumo.solvers.jacobian import jacobian
from pneumo.solvers.kernel import (
    BF,
    BI,
    EV_STOP,
    EVL_CYL,
    EVL_KIND,
    EVL_LOST,
    EVL_NEW,
    EVL_OLD,
    EVL_T,
    Inputs,
    PlantArrays,
    Work,
    apply_event,
    evaluate,
    event_values,
    rest_mode,
    segment_of,
)

PI_DRIVER, PI_BLOCK = PATH.i.driver, PATH.i.block
QI_STATE, QF_LIFT_MAX, ZF_FULL_LIFT = POPPET.i.state, POPPET.f.lift_max, NOZZLE.f.full_lift

# RODAS4 coefficients (Hairer and Wanner, rodas.f, METH = 1)
GAMMA = 0.25
C2, C3, C4 = 0.386, 0.21, 0.63
D1, D2, D3, D4 = 0.25, -0.1043, 0.1035, -0.3620000000000023e-01
A21 = 0.1544000000000000e01
A31, A32 = 0.9466785280815826e00, 0.2557011698983284e00
A41, A42, A43 = 0.3314825187068521e01, 0.2896124015972201e01, 0.9986419139977817e00
A51, A52 = 0.1221224509226641e01, 0.6019134481288629e01
A53, A54 = 0.1253708332932087e02, -0.6878860361058950e00
C21 = -0.5668800000000000e01
C31, C32 = -0.2430093356833875e01, -0.2063599157091915e00
C41, C42, C43 = -0.1073529058151375e00, -0.9594562251023355e01, -0.2047028614809616e02
C51, C52 = 0.7496443313967647e01, -0.1024680431464352e02
C53, C54 = -0.3399990352819905e02, 0.1170890893206160e02
C61, C62, C63 = 0.8083246795921522e01, -0.7981132988064893e01, -0.3152159432874371e02
C64, C65 = 0.1631930543123136e02, -0.6058818238834054e01

Arr = np.ndarray

# status codes returned by integrate()
OK = 0
MAX_STEPS = 1
STEP_UNDERFLOW = 2
CHATTERING = 3
#: not a failure: a piston flagged CF_REVERSE reached an end stop; the caller switches
#: its valve and integrates on from the returned state
AT_END_STOP = 4

# entries of the statistics array
ST_ACCEPTED, ST_REJECTED, ST_RHS, ST_JACOBIANS = 0, 1, 2, 3

#: internal: the record buffers may not hold the next step's records; grow them and go on
BUFFER_FULL = 5

# the loop state _run_span keeps between calls: floats, then ints
SPAN_T, SPAN_H, SPAN_T_LAST_EVENT = 0, 1, 2
SPAN_SEG, SPAN_NONAUTONOMOUS, SPAN_EVENTS_HERE, SPAN_STEPS, SPAN_N_OUT, SPAN_N_EV = range(6)

#: more events than this at one instant stop the run as chattering
MAX_EVENTS_AT_ONE_TIME = 50

#: what each failing status means, for the messages of the integrator's callers
FAILURES = {
    MAX_STEPS: "the maximum number of steps was reached",
    STEP_UNDERFLOW: "the step size fell below 1e-14 s (a volume may have emptied or the "
    "equations are inconsistent)",
    CHATTERING: f"more than {MAX_EVENTS_AT_ONE_TIME} stick/slip events at one instant "
    "(chattering friction)",
}


@jitable
def _lu_factor(A: np.ndarray, piv: np.ndarray, n: int) -> bool:
    """LU decomposition of the leading n x n block with partial pivoting, in place.

    Returns False if the block is singular.
    """
    for k in range(n):
        imax = k
        amax = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > amax:
                amax = abs(A[i, k])
                imax = i
        piv[k] = imax
        if amax == 0.0:
            return False
        if imax != k:
            for j in range(n):
                tmp = A[k, j]
                A[k, j] = A[imax, j]
                A[imax, j] = tmp
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            A[i, k] *= inv
            lik = A[i, k]
            if lik != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= lik * A[k, j]
    return True


@jitable
def _lu_solve(LU: np.ndarray, piv: np.ndarray, b: np.ndarray, n: int) -> None:
    """Solve ``LU x = b`` for the leading n entries of ``b``, in place."""
    for k in range(n):
        pk = piv[k]
        if pk != k:
            tmp = b[k]
            b[k] = b[pk]
            b[pk] = tmp
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= LU[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= LU[i, j] * b[j]
        b[i] = acc / LU[i, i]


@jitable
def _stage_solve(E: np.ndarray, piv: np.ndarray, J: np.ndarray, b: np.ndarray, n_dyn: int,
                 fac: float) -> None:
    """Solve ``(fac I - J) k = b`` in place of ``b``.

    Nothing depends on the bookkeeping states (the columns of J past ``n_dyn``
    are zero), so only the dynamic block is factored; the bookkeeping rows
    follow by substitution.
    """
    _lu_solve(E, piv, b, n_dyn)
    for i in range(n_dyn, b.size):
        acc = b[i]
        for j in range(n_dyn):
            acc += J[i, j] * b[j]
        b[i] = acc / fac


@allocating
def grow_rows(a: np.ndarray, rows: int) -> np.ndarray:
    """Copy of the first rows of the 2-D array ``a``, or of all of it with room for ``rows``."""
    out = np.empty((rows, a.shape[1]), dtype=a.dtype)
    for i in range(min(rows, a.shape[0])):
        for j in range(a.shape[1]):
            out[i, j] = a[i, j]
    return out


@jitable
def _copy(dst: np.ndarray, src: np.ndarray) -> None:
    """``dst[:] = src`` for 1-D arrays (explicit: numba compiles slice assignment slowly)."""
    for i in range(src.size):
        dst[i] = src[i]


#: the integrator's work arrays, one bundle: derivatives at the step's start and end,
#: scratch, the state after a step and at an event, the Jacobian and its factored
#: iteration matrix, the stages, the event functions and the counters
StepWork = namedtuple("StepWork", ["f0", "f1", "ftmp", "fx", "ytmp", "ynew", "ystar", "J",
                                   "E", "piv", "K", "g_old", "g_new", "g_try", "stats"])


@allocating
def new_step_work(n: int, n_bodies: int) -> StepWork:
    """Work arrays of the integrator for ``n`` states and ``n_bodies`` pistons."""
    return StepWork(np.empty(n), np.empty(n), np.empty(n), np.zeros(n), np.empty(n),
                    np.empty(n), np.empty(n), np.zeros((n, n)), np.empty((n, n)),
                    np.empty(n, dtype=np.int64), np.empty((6, n)), np.empty(2 * n_bodies),
                    np.empty(2 * n_bodies), np.empty(2 * n_bodies), np.zeros(4, dtype=np.int64))


@allocating
def integrate(y0: Arr, mode0: Arr, t0: float, t_end: float, h0: float, fresh: int, land: int,
              rtol: float, atol: Arr, h_max: float, max_steps: int, n_dyn: int,
              P: PlantArrays, u: Inputs
              ) -> tuple[int, float, float, Arr, Arr, Arr, Arr, Arr]:
    """Integrate from ``t0`` towards ``t_end``; returns status, time reached, next step and
    the records.

    ``mode0`` is every body's hybrid mode at ``t0`` (0 at rest).  With ``fresh`` a
    piston at rest whose driving force already exceeds static friction starts sliding
    at once.  The first step is ``h0``, or a small one when ``h0`` is 0.  With ``land``
    the last step is cut to end on ``t_end``; without it the integration stops before
    a step that would cross ``t_end`` (unless an event inside that step comes first),
    so that a caller stepping in short intervals takes the very steps of one long run.
    The inputs ``u`` hold the valve openings of the segments from ``t0`` on and the
    external forces.

    Returns
    -------
    status : int
        ``OK`` or the reason the integration stopped.
    t_reached : float
        Time the integration reached [s].
    h_next : float
        Step size the controller proposes next [s].
    t_out, y_out, mode_out : ndarray
        Time [s], state and modes at every accepted step and on both sides of every event.
    events : ndarray
        One row per event (see the ``EVL_*`` columns).
    stats : ndarray
        ``[accepted steps, rejected steps, rhs evaluations, jacobians]``.
    """
    n = y0.size
    n_cyl = P.piston_i.shape[0]
    w = Work(np.empty(P.node_i.shape[0]), np.empty(P.node_i.shape[0]),
             np.empty(P.node_i.shape[0]), np.empty(P.path_i.shape[0]), np.empty(n_cyl),
             np.empty(P.poppet_i.shape[0]))
    s = new_step_work(n, n_cyl)
    cap = 64
    t_out = np.empty((cap, 1))
    y_out = np.empty((cap, n))
    mode_out = np.empty((cap, n_cyl), dtype=np.int64)
    events = np.empty((64, 6))
    y = np.empty(n)
    _copy(y, y0)
    mode = np.empty(n_cyl, dtype=np.int64)
    for c in range(n_cyl):
        mode[c] = mode0[c]
    # np.int64, not the literal 0: numba would compile the callees a second time for a literal
    zero: int = np.int64(0)  # type: ignore[assignment]
    status, t, h, t_out, y_out, mode_out, n_out, events, n_ev = integrate_into(
        y, mode, t0, t_end, h0, fresh, land, rtol, atol, h_max, max_steps, n_dyn, P, u, w, s,
        t_out, y_out, mode_out, zero, events, zero, 1)
    return (status, t, h, grow_rows(t_out, n_out), grow_rows(y_out, n_out),
            grow_rows(mode_out, n_out), grow_rows(events, n_ev), s.stats.copy())


@allocating
def integrate_into(y: Arr, mode: Arr, t0: float, t_end: float, h0: float, fresh: int,
                   land: int, rtol: float, atol: Arr, h_max: float, max_steps: int, n_dyn: int,
                   P: PlantArrays, u: Inputs, w: Work, s: StepWork, t_out: Arr, y_out: Arr,
                   mode_out: Arr, n_out: int, events: Arr, n_ev: int, record_start: int
                   ) -> tuple[int, float, float, Arr, Arr, Arr, int, Arr, int]:
    """:func:`integrate` into given work arrays and records: from the state ``y`` and the
    modes ``mode`` (both updated in place to where it stops), appending records after
    the first ``n_out`` rows and events after the first ``n_ev`` (the buffers grow when
    full and are returned with the new counts); the starting state is recorded only
    with ``record_start``.  The counters in ``s.stats`` add up over calls.

    Returns status, time reached, next step, the records, their count, the events and
    their count.
    """
    n_cyl = P.piston_i.shape[0]
    stats = s.stats
    t = t0
    seg = segment_of(t, u.seg_t, 0)
    evaluate(seg, t, y, mode, P, u, s.f0, w)
    stats[ST_RHS] += 1
    if fresh:
        # a piston at rest at t0 slides at once if the force already exceeds static friction
        changed = False
        for c in range(n_cyl):
            if mode[c] == 0:
                mode[c] = rest_mode(y, c, P, w.Fd)
                changed = changed or mode[c] != 0
        if changed:
            evaluate(seg, t, y, mode, P, u, s.f0, w)
            stats[ST_RHS] += 1
    event_values(y, mode, P, w.Fd, s.g_old)
    nonautonomous = _moving_valves(seg, u)
    if record_start:
        t_out, y_out, mode_out, n_out = _record(t_out, y_out, mode_out, n_out, t, y, mode)

    h = min(h0, h_max) if h0 > 0.0 else min(min(1e-5, h_max), t_end - t)
    # the stepping itself runs in a function without reference counting (see _run_span);
    # it hands back here only to have the record buffers grown
    span_f = np.empty(3)
    span_f[SPAN_T], span_f[SPAN_H], span_f[SPAN_T_LAST_EVENT] = t, h, -1.0
    span_i = np.zeros(6, dtype=np.int64)
    span_i[SPAN_SEG], span_i[SPAN_NONAUTONOMOUS] = seg, nonautonomous
    span_i[SPAN_N_OUT], span_i[SPAN_N_EV] = n_out, n_ev
    while True:
        status = _run_span(y, mode, t_end, land, rtol, atol, h_max, max_steps, n_dyn, P, u, w,
                           s, t_out, y_out, mode_out, events, span_f, span_i)
        if status != BUFFER_FULL:
            break
        t_out = grow_rows(t_out, 2 * t_out.shape[0])
        y_out = grow_rows(y_out, 2 * y_out.shape[0])
        mode_out = grow_rows(mode_out, 2 * mode_out.shape[0])
        events = grow_rows(events, 2 * events.shape[0])
    return (status, span_f[SPAN_T], span_f[SPAN_H], t_out, y_out, mode_out, span_i[SPAN_N_OUT],
            events, span_i[SPAN_N_EV])


@jitable
def _run_span(y: Arr, mode: Arr, t_end: float, land: int, rtol: float, atol: Arr,
              h_max: float, max_steps: int, n_dyn: int, P: PlantArrays, u: Inputs, w: Work,
              s: StepWork, t_out: Arr, y_out: Arr, mode_out: Arr, events: Arr, span_f: Arr,
              span_i: Arr) -> int:
    """The integration loop of :func:`integrate_into`, from the loop state in ``span_f`` and
    ``span_i`` (time, step, last event time; segment, moving valves, events at one
    instant, steps taken, records, events), which it leaves where it stops.

    It allocates nothing, so it is compiled without reference counting: counting the
    references of its many array arguments at every call it makes cost more than the
    arithmetic of a step.  It returns ``BUFFER_FULL`` before a step whose records might
    not fit; the caller grows the buffers and calls it again, which goes on exactly
    where it stopped.
    """
    stats = s.stats
    t, h, t_last_event = span_f[SPAN_T], span_f[SPAN_H], span_f[SPAN_T_LAST_EVENT]
    seg, nonautonomous = span_i[SPAN_SEG], span_i[SPAN_NONAUTONOMOUS] != 0
    events_here, n_steps = span_i[SPAN_EVENTS_HERE], span_i[SPAN_STEPS]
    n_out, n_ev = span_i[SPAN_N_OUT], span_i[SPAN_N_EV]
    status = OK
    while t < t_end:
        if n_out + 3 > t_out.shape[0] or n_ev + 1 > events.shape[0]:
            status = BUFFER_FULL
            break
        # move to the segment that contains t; openings may jump there (the event
        # functions do not: they depend on the state, whose pressures are continuous)
        new_seg = segment_of(t, u.seg_t, seg)
        if new_seg != seg:
            seg = new_seg
            nonautonomous = _moving_valves(seg, u)
            evaluate(seg, t, y, mode, P, u, s.f0, w)
            stats[ST_RHS] += 1
        t_seg_end = min(u.seg_t[seg + 1], t_end) if land else u.seg_t[seg + 1]
        if n_steps >= max_steps:
            status = MAX_STEPS
            break
        n_steps += 1
        _jacobian(seg, t, y, mode, rtol, atol, n_dyn, nonautonomous, P, u, w, s)
        h_wanted = h
        rejected_before = stats[ST_REJECTED]
        status, h, err, hit_end = _accepted_step(t, y, h, t_seg_end, rtol, atol, n_dyn, seg,
                                                 mode, P, u, w, s)
        if status != OK:
            break
        stats[ST_ACCEPTED] += 1
        t_new = t_seg_end if hit_end else t + h
        evaluate(seg, t_new, s.ynew, mode, P, u, s.f1, w)
        stats[ST_RHS] += 1
        event_values(s.ynew, mode, P, w.Fd, s.g_new)
        first, theta_first = _first_event(t, h, y, seg, mode, P, u, w, s)
        if not land and t_new > t_end and (first < 0 or t + theta_first * h > t_end):
            # the step crosses t_end with nothing to do before it: leave it to the next
            # call, which takes it again from here (the same step: it is deterministic)
            h = h_wanted
            break
        h_next = _next_step(h, err, stats[ST_REJECTED] != rejected_before)
        if hit_end and stats[ST_REJECTED] == rejected_before:
            # a step cut short to land on a segment boundary says nothing against the
            # step the controller wanted: do not let the cut shrink the next one
            h_next = max(h_next, h_wanted)
        if first >= 0:
            h_star = theta_first * h
            if h_star > 0.0:
                _rodas_step(t, y, h_star, n_dyn, seg, mode, P, u, w, s, s.ystar)
                stats[ST_RHS] += 5
            else:
                _copy(s.ystar, y)
            t_star = t + h_star
            evaluate(seg, t_star, s.ystar, mode, P, u, s.f1, w)
            stats[ST_RHS] += 1
            c = first // 2
            kind = first % 2
            old_mode = mode[c]
            # the state just before the event, in the old mode
            n_out = _put_record(t_out, y_out, mode_out, n_out, t_star, s.ystar, mode)
            lost = apply_event(c, kind, s.ystar, mode, P, w.Fd)
            hand_back = kind == EV_STOP and P.piston_f[c, BF.reverse] > 0.0
            events[n_ev, EVL_T] = t_star
            events[n_ev, EVL_CYL] = c
            events[n_ev, EVL_KIND] = kind
            events[n_ev, EVL_OLD] = old_mode
            events[n_ev, EVL_NEW] = mode[c]
            events[n_ev, EVL_LOST] = lost
            n_ev += 1
            if t_star <= t_last_event:
                events_here += 1
                if events_here > MAX_EVENTS_AT_ONE_TIME:
                    status = CHATTERING
                    t = t_star
                    _copy(y, s.ystar)
                    break
            else:
                events_here = 0
                t_last_event = t_star
            t = t_star
            _copy(y, s.ystar)
            evaluate(seg, t, y, mode, P, u, s.f0, w)
            stats[ST_RHS] += 1
            event_values(y, mode, P, w.Fd, s.g_old)
            h = min(max(max(h_star, h_next * 0.5), 1e-8), h_max)
            if hand_back:
                n_out = _put_record(t_out, y_out, mode_out, n_out, t, y, mode)
                status = AT_END_STOP
                break
        else:
            t = t_new
            _copy(y, s.ynew)
            _copy(s.f0, s.f1)
            _copy(s.g_old, s.g_new)
            h = min(h_next, h_max)
        n_out = _put_record(t_out, y_out, mode_out, n_out, t, y, mode)
    span_f[SPAN_T], span_f[SPAN_H], span_f[SPAN_T_LAST_EVENT] = t, h, t_last_event
    span_i[SPAN_SEG], span_i[SPAN_NONAUTONOMOUS] = seg, 1 if nonautonomous else 0
    span_i[SPAN_EVENTS_HERE], span_i[SPAN_STEPS] = events_here, n_steps
    span_i[SPAN_N_OUT], span_i[SPAN_N_EV] = n_out, n_ev
    return status


@jitable
def _put_record(t_out: Arr, y_out: Arr, mode_out: Arr, n_out: int, t: float, y: Arr,
                mode: Arr) -> int:
    """Write one record at row ``n_out`` (the caller made room); returns the new count."""
    t_out[n_out, 0] = t
    for i in range(y.size):
        y_out[n_out, i] = y[i]
    for c in range(mode.size):
        mode_out[n_out, c] = mode[c]
    return n_out + 1


@allocating
def integrate_flat(y0: Arr, mode0: Arr, t0: float, t_end: float, h0: float, fresh: int,
                   land: int, rtol: float, atol: Arr, h_max: float, max_steps: int, n_dyn: int,
                   gas: Arr, node_i: Arr, node_f: Arr, path_i: Arr, iso_f: Arr, nozzle_f: Arr,
                   pipe_f: Arr, linear_f: Arr, piston_i: Arr, piston_f: Arr, poppet_i: Arr,
                   poppet_f: Arr, spear_i: Arr, spear_f: Arr, spool_i: Arr, spool_f: Arr,
                   seg_t: Arr, seg_open: Arr,
                   force: Arr) -> tuple[int, float, float, Arr, Arr, Arr, Arr, Arr]:
    """:func:`integrate` with flat arguments: the compiled entry point."""
    P = PlantArrays(gas, node_i, node_f, path_i, iso_f, nozzle_f, pipe_f, linear_f, piston_i,
                    piston_f, poppet_i, poppet_f, spear_i, spear_f, spool_i, spool_f)
    return integrate(y0, mode0, t0, t_end, h0, fresh, land, rtol, atol, h_max, max_steps,
                     n_dyn, P, Inputs(seg_t, seg_open, force))


@allocating
def _record(t_out: np.ndarray, y_out: np.ndarray, mode_out: np.ndarray, n_out: int, t: float,
            y: np.ndarray, mode: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Append one record, growing the buffers when full."""
    if n_out + 1 > t_out.shape[0]:
        cap = 2 * t_out.shape[0]
        t_out = grow_rows(t_out, cap)
        y_out = grow_rows(y_out, cap)
        mode_out = grow_rows(mode_out, cap)
    t_out[n_out, 0] = t
    for i in range(y.size):
        y_out[n_out, i] = y[i]
    for c in range(mode.size):
        mode_out[n_out, c] = mode[c]
    return t_out, y_out, mode_out, n_out + 1


@jitable
def _jacobian(seg: int, t: float, y: Arr, mode: Arr, rtol: float, atol: Arr, n_dyn: int,
              nonautonomous: bool, P: PlantArrays, u: Inputs, w: Work, s: StepWork) -> None:
    """The exact Jacobian over the dynamic states and df/dt, analytic
    (:func:`pneumo.solvers.jacobian.jacobian`; the stage array is its scratch), at every
    step: no evaluation of the right-hand side."""
    jacobian(seg, t, y, mode, P, u, w, s.J, s.fx, s.K, n_dyn)
    s.stats[ST_JACOBIANS] += 1


@jitable
def _next_step(h: float, err: float, after_rejection: bool) -> float:
    """The step to try after an accepted step ``h`` of error ``err``: ``h (0.9/err)^(1/4)``,
    at most 6-fold larger and 5-fold smaller, and no larger than ``h`` right after a
    rejection (as Hairer and Wanner's ``rodas.f``; growing again at once is what gets a
    step rejected twice).  It keeps no memory between steps (Gustafsson's predictive
    controller would), so that a run stepped in short calls takes the steps of one long
    run.
    """
    h_new = h * min(6.0, max(0.2, 0.9 * max(err, 1e-10) ** -0.25))
    if after_rejection:
        h_new = min(h_new, h)
    return h_new


@jitable
def _moving_valves(seg: int, u: Inputs) -> bool:
    """True when some opening changes inside segment ``seg`` (the equations depend on t)."""
    for e in range(u.seg_open.shape[1]):  # noqa: SIM110 - numba compiles no generator in any()
        if u.seg_open[seg, e, 0] != u.seg_open[seg, e, 1]:
            return True
    return False


@jitable
def _accepted_step(t: float, y: Arr, h: float, t_seg_end: float, rtol: float, atol: Arr,
                   n_dyn: int, seg: int, mode: Arr, P: PlantArrays, u: Inputs, w: Work,
                   s: StepWork) -> tuple[int, float, float, bool]:
    """Shorten the step until its error estimate passes; returns status, h, error, end hit.

    The accepted state is in ``s.ynew``.
    """
    while True:
        hit_end = False
        if t + h >= t_seg_end:
            h = t_seg_end - t
            hit_end = True
        ok = _rodas_step(t, y, h, n_dyn, seg, mode, P, u, w, s, s.ynew)
        s.stats[ST_RHS] += 5
        err = 0.0
        if ok:
            for i in range(n_dyn):
                sk = atol[i] + rtol * max(abs(y[i]), abs(s.ynew[i]))
                r = s.K[5, i] / sk
                err += r * r
            # nothing dynamic (every volume merged into a source): nothing to estimate
            err = math.sqrt(err / n_dyn) if n_dyn > 0 else 0.0
            if not err <= 1e300:
                ok = False
        if ok and err <= 1.0:
            return OK, h, err, hit_end
        s.stats[ST_REJECTED] += 1
        if ok:
            # a poppet that crossed one of its kinks (its seat, its lift limit, where a
            # path it drives opens fully) fails the step for the kink, not for its size:
            # the retry ends on the kink, and the next step starts from it
            theta = _kink_fraction(y, s.ynew, P)
            h *= theta if theta < 1.0 else max(0.2, 0.9 * err ** -0.25)
        else:
            h *= 0.25
        if h < 1e-14 * max(1.0, abs(t)):
            return STEP_UNDERFLOW, h, err, hit_end


#: a kink closer to the step's start than this fraction of it is left to the error control
KINK_MIN_FRACTION = 0.01


@jitable
def _kink_fraction(y: Arr, ynew: Arr, P: PlantArrays) -> float:
    """Fraction of the step from ``y`` to ``ynew`` at which a poppet's lift first crosses a
    kink of the equations, by linear interpolation: its seat (lift 0, where the contact
    force starts and the paths it drives open), its lift limit, or the lift at which a
    path it drives opens fully; 1 when none is crossed."""
    theta = 1.0
    for e in range(P.path_i.shape[0]):
        c = P.path_i[e, PI_DRIVER]
        if c < 0:
            continue
        sx = P.poppet_i[c, QI_STATE]
        y0 = y[sx]
        y1 = ynew[sx]
        for kink in (0.0, P.poppet_f[c, QF_LIFT_MAX],
                     P.nozzle_f[P.path_i[e, PI_BLOCK], ZF_FULL_LIFT]):
            if (y0 - kink) * (y1 - kink) < 0.0:
                fraction = (y0 - kink) / (y0 - y1)
                if KINK_MIN_FRACTION < fraction < theta:
                    theta = fraction
    return theta


@jitable
def _first_event(t: float, h: float, y: Arr, seg: int, mode: Arr, P: PlantArrays, u: Inputs,
                 w: Work, s: StepWork) -> tuple[int, float]:
    """Index of the earliest state event inside the step from ``y`` to ``s.ynew`` (-1 if
    none) and its step fraction."""
    first = -1
    theta_first = 2.0
    for idx in range(s.g_new.size):
        if s.g_new[idx] > 0.0:
            theta = _locate(idx, s.g_old[idx], s.g_new[idx], t, h, y, seg, mode, P, u, w, s)
            if theta < theta_first:
                theta_first = theta
                first = idx
    return first, theta_first


@jitable
def _hold_resting(y: np.ndarray, ynew: np.ndarray, mode: np.ndarray, P: PlantArrays) -> None:
    """A piston at rest does not move: undo the round-off the linear solves leave in x and v."""
    for c in range(P.piston_i.shape[0]):
        if mode[c] == 0:
            sx = P.piston_i[c, BI.state]
            ynew[sx] = y[sx]
            ynew[sx + 1] = 0.0


@jitable
def _rodas_step(t: float, y: Arr, h: float, n_dyn: int, seg: int, mode: Arr, P: PlantArrays,
                u: Inputs, w: Work, s: StepWork, ynew: Arr) -> bool:
    """One RODAS4 step of size ``h`` from ``(t, y)`` into ``ynew``; ``s.K[5]`` holds the
    error estimate."""
    n = y.size
    J, E, piv, K, ytmp, ftmp, f0, fx = s.J, s.E, s.piv, s.K, s.ytmp, s.ftmp, s.f0, s.fx
    fac = 1.0 / (h * GAMMA)
    for i in range(n_dyn):
        for j in range(n_dyn):
            E[i, j] = -J[i, j]
        E[i, i] += fac
    if not _lu_factor(E, piv, n_dyn):
        return False
    hc21, hc31, hc32 = C21 / h, C31 / h, C32 / h
    hc41, hc42, hc43 = C41 / h, C42 / h, C43 / h
    hc51, hc52, hc53, hc54 = C51 / h, C52 / h, C53 / h, C54 / h
    hc61, hc62, hc63, hc64, hc65 = C61 / h, C62 / h, C63 / h, C64 / h, C65 / h
    ok = True
    for i in range(n):
        K[0, i] = f0[i] + h * D1 * fx[i]
    _stage_solve(E, piv, J, K[0], n_dyn, fac)
    for i in range(n):
        ytmp[i] = y[i] + A21 * K[0, i]
    ok &= evaluate(seg, t + C2 * h, ytmp, mode, P, u, ftmp, w)
    for i in range(n):
        K[1, i] = ftmp[i] + hc21 * K[0, i] + h * D2 * fx[i]
    _stage_solve(E, piv, J, K[1], n_dyn, fac)
    for i in range(n):
        ytmp[i] = y[i] + A31 * K[0, i] + A32 * K[1, i]
    ok &= evaluate(seg, t + C3 * h, ytmp, mode, P, u, ftmp, w)
    for i in range(n):
        K[2, i] = ftmp[i] + hc31 * K[0, i] + hc32 * K[1, i] + h * D3 * fx[i]
    _stage_solve(E, piv, J, K[2], n_dyn, fac)
    for i in range(n):
        ytmp[i] = y[i] + A41 * K[0, i] + A42 * K[1, i] + A43 * K[2, i]
    ok &= evaluate(seg, t + C4 * h, ytmp, mode, P, u, ftmp, w)
    for i in range(n):
        K[3, i] = ftmp[i] + hc41 * K[0, i] + hc42 * K[1, i] + hc43 * K[2, i] + h * D4 * fx[i]
    _stage_solve(E, piv, J, K[3], n_dyn, fac)
    for i in range(n):
        ytmp[i] = y[i] + A51 * K[0, i] + A52 * K[1, i] + A53 * K[2, i] + A54 * K[3, i]
    ok &= evaluate(seg, t + h, ytmp, mode, P, u, ftmp, w)
    for i in range(n):
        K[4, i] = (ftmp[i] + hc51 * K[0, i] + hc52 * K[1, i] + hc53 * K[2, i]
                   + hc54 * K[3, i])
    _stage_solve(E, piv, J, K[4], n_dyn, fac)
    for i in range(n):
        ytmp[i] += K[4, i]
    ok &= evaluate(seg, t + h, ytmp, mode, P, u, ftmp, w)
    for i in range(n):
        K[5, i] = (ftmp[i] + hc61 * K[0, i] + hc62 * K[1, i] + hc63 * K[2, i]
                   + hc64 * K[3, i] + hc65 * K[4, i])
    _stage_solve(E, piv, J, K[5], n_dyn, fac)
    for i in range(n):
        ynew[i] = ytmp[i] + K[5, i]
    _hold_resting(y, ynew, mode, P)
    return ok


@jitable
def _hermite(theta: float, h: float, y0: Arr, f0: Arr, y1: Arr, f1: Arr, out: Arr) -> None:
    """Cubic Hermite interpolant of one step at ``theta`` in [0, 1]."""
    t2 = theta * theta
    t3 = t2 * theta
    h00 = 2.0 * t3 - 3.0 * t2 + 1.0
    h10 = t3 - 2.0 * t2 + theta
    h01 = -2.0 * t3 + 3.0 * t2
    h11 = t3 - t2
    for i in range(y0.size):
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i]


@jitable
def _locate(idx: int, g_lo: float, g_hi: float, t: float, h: float, y0: Arr, seg: int,
            mode: Arr, P: PlantArrays, u: Inputs, w: Work, s: StepWork) -> float:
    """Fraction of the step from ``y0`` to ``s.ynew`` where event function ``idx`` first
    turns positive (Illinois)."""
    if g_lo > 0.0:
        return 0.0
    a, b = 0.0, 1.0
    ga, gb = g_lo, g_hi
    side = 0
    for _ in range(80):
        if (b - a) * h <= 1e-13 * max(1.0, abs(t)) or b - a <= 1e-12:
            break
        theta = a - ga * (b - a) / (gb - ga)
        if not (a < theta < b):
            theta = 0.5 * (a + b)
        _hermite(theta, h, y0, s.f0, s.ynew, s.f1, s.ytmp)
        evaluate(seg, t + theta * h, s.ytmp, mode, P, u, s.ftmp, w)
        s.stats[ST_RHS] += 1
        event_values(s.ytmp, mode, P, w.Fd, s.g_try)
        gt = s.g_try[idx]
        if gt > 0.0:
            b, gb = theta, gt
            if side == 1:
                ga *= 0.5
            side = 1
        else:
            a, ga = theta, gt
            if side == -1:
                gb *= 0.5
            side = -1
    return b
