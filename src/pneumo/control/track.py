"""The opening track and a valve's switch as arrays, for every sampled loop.

The same semantics as :class:`pneumo.circuit.openings.OpeningTrack` (the scheduled
runs' and the stepping API's object), in the subset numba compiles: every path's
opening breakpoints in fixed-size rows (``bp_t``, ``bp_v``, with ``bp_n`` points
each), every driver's state in small arrays (:mod:`pneumo.control.loop_core`).  A
ramp keeps the breakpoints before its start and appends its two.
"""

from __future__ import annotations

import numpy as np

from pneumo._jit import allocating, jitable


@jitable
def track_opening(bp_t: np.ndarray, bp_v: np.ndarray, n: int, t: float, left: bool) -> float:
    """Opening of one path's breakpoints at ``t`` [s] [-] (``left``: the limit from before)."""
    if t < bp_t[0] or (left and t == bp_t[0]):
        return bp_v[0]
    for k in range(n - 1):
        ta, tb = bp_t[k], bp_t[k + 1]
        inside = (ta < t <= tb) if left else (ta <= t < tb)
        if inside:
            oa, ob = bp_v[k], bp_v[k + 1]
            return oa if tb == ta else oa + (ob - oa) * (t - ta) / (tb - ta)
    return bp_v[n - 1]


@jitable
def track_ramp(bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray, e: int, start: float,
               duration: float, target: float) -> bool:
    """Ramp path ``e`` from its opening at ``start`` [s] to ``target`` [-] over ``duration``
    [s]; what was planned from ``start`` on is dropped.  False if the row is full."""
    n = bp_n[e]
    current = track_opening(bp_t[e], bp_v[e], n, start, False)
    kept = 0
    for k in range(n):
        if bp_t[e, k] < start:
            bp_t[e, kept] = bp_t[e, k]
            bp_v[e, kept] = bp_v[e, k]
            kept += 1
    if kept + 2 > bp_t.shape[1]:
        return False
    bp_t[e, kept] = start
    bp_v[e, kept] = current
    bp_t[e, kept + 1] = start + duration
    bp_v[e, kept + 1] = target
    bp_n[e] = kept + 2
    return True


@jitable
def track_forget_before(bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray, t: float
                        ) -> None:
    """Drop the breakpoints that no longer shape any opening from ``t`` [s] on."""
    for e in range(bp_n.size):
        drop = 0
        while bp_n[e] - drop > 1 and bp_t[e, drop + 1] <= t:
            drop += 1
        if drop:
            for k in range(bp_n[e] - drop):
                bp_t[e, k] = bp_t[e, k + drop]
                bp_v[e, k] = bp_v[e, k + drop]
            bp_n[e] -= drop


@allocating
def track_segments(bp_t: np.ndarray, bp_v: np.ndarray, bp_n: np.ndarray, t0: float,
                   t1: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's opening inputs over ``[t0, t1]``: segment times [s] and the openings
    at both ends of each segment [-] (as :func:`pneumo.circuit.network.segments`)."""
    total = 2
    for e in range(bp_n.size):
        total += bp_n[e]
    times = np.empty(total)
    times[0] = t0
    times[1] = t1
    m = 2
    for e in range(bp_n.size):
        for k in range(bp_n[e]):
            t = bp_t[e, k]
            if t0 < t < t1:
                times[m] = t
                m += 1
    ordered = np.sort(times[:m])
    unique = 1
    for k in range(1, m):
        if ordered[k] != ordered[unique - 1]:
            ordered[unique] = ordered[k]
            unique += 1
    seg_t = np.empty(unique)
    for k in range(unique):
        seg_t[k] = ordered[k]
    seg_open = np.empty((unique - 1, bp_n.size, 2))
    for s in range(unique - 1):
        for e in range(bp_n.size):
            seg_open[s, e, 0] = track_opening(bp_t[e], bp_v[e], bp_n[e], seg_t[s], False)
            seg_open[s, e, 1] = track_opening(bp_t[e], bp_v[e], bp_n[e], seg_t[s + 1], True)
    return seg_t, seg_open


@jitable
def drive(d: int, t: float, target: int, force: bool, pos: np.ndarray, since: np.ndarray,
          delay: float, min_on: float, edges: np.ndarray, n_paths: np.ndarray,
          pos_open: np.ndarray, pos_tau: np.ndarray, bp_t: np.ndarray, bp_v: np.ndarray,
          bp_n: np.ndarray) -> int:
    """Command driver ``d`` at ``t`` [s] into position ``target`` (-1: none): its paths
    ramp after the solenoid ``delay`` [s] over the position's switching time, unless the
    valve is there already or (without ``force``) was switched less than ``min_on`` [s]
    ago.  Returns 1 for a switch, 0 for none, -1 when a breakpoint row is full."""
    if target < 0 or target == pos[d]:
        return 0
    if not force and t - since[d] < min_on:
        return 0
    pos[d] = target
    since[d] = t
    start = t + delay
    for k in range(n_paths[d]):
        if not track_ramp(bp_t, bp_v, bp_n, edges[d, k], start, pos_tau[d, target],
                          pos_open[d, target, k]):
            return -1
    return 1
