"""Right-hand side, state events and event maps of an assembled circuit.

These functions know states, flows and modes, not components.  They are plain
Python for the reference solver and are compiled by numba for the fast one
(see :mod:`pneumo._jit`).

A cylinder's hybrid mode is 0 (at rest: stuck or against an end stop), +1
(sliding while extending) or -1 (sliding while retracting).  Each cylinder has
two event functions that trigger when they become positive:

* at rest: ``|F| - F_s`` (``F - F_s`` on the retracted stop, ``-F - F_s`` on
  the extended stop): the driving force breaks the piston away;
* sliding in direction s: ``-s v`` (the velocity passes through zero) and
  ``s x - x_stop`` (the piston reaches the end stop ahead of it).
"""

from __future__ import annotations

import numpy as np

from pneumo._jit import jitable
from pneumo.circuit.network import (
    CF_AANN,
    CF_ACAP,
    CF_AROD,
    CF_C_STOP,
    CF_F_SPRING,
    CF_FC,
    CF_FEXT,
    CF_FS,
    CF_FV,
    CF_K_LOAD,
    CF_K_SPRING,
    CF_K_STOP,
    CF_MASS,
    CF_P0,
    CF_S_LOAD,
    CF_STROKE,
    CF_VS,
    CHAMBER,
    CI_AUX,
    CI_KIND,
    CI_NODE_A,
    CI_NODE_B,
    CI_STATE,
    EF_AREA,
    EF_B,
    EF_BLAM,
    EF_C,
    EF_DIAM,
    EF_DPC,
    EF_G,
    EF_LEN,
    EF_LIFT,
    EF_M,
    EI_A,
    EI_B,
    EI_DRIVER,
    EI_LAW,
    EI_ONEWAY,
    G_K,
    G_R,
    G_RHO0,
    G_T0,
    ISOTHERMAL,
    NF_AREA,
    NF_HA,
    NF_P,
    NF_SIDE,
    NF_T,
    NF_TWALL,
    NF_V0,
    NI_AUX,
    NI_CYL,
    NI_KIND,
    NI_STATE,
    NI_THERMAL,
    POPPET,
    RESERVOIR,
    WALL,
)
from pneumo.physics.flow import LAW_LINEAR, LAW_PIPE, restriction_flow
from pneumo.physics.gas import (
    internal_energy_rate,
    pressure_from_energy,
    temperature_from_energy,
    wall_heat_flow,
)
from pneumo.physics.lines import linear_mass_flow, pipe_mass_flow
from pneumo.physics.mechanics import (
    breakaway_direction,
    driving_force,
    poppet_force,
    spring_force,
    stribeck_friction,
)

# event kinds
EV_PRIMARY = 0  # break-away from rest, or velocity through zero
EV_STOP = 1  # end stop reached

#: columns of the event log: time [s], cylinder, kind, mode before, mode after,
#: kinetic energy lost [J]
EVL_T, EVL_CYL, EVL_KIND, EVL_OLD, EVL_NEW, EVL_LOST = 0, 1, 2, 3, 4, 5


@jitable
def segment_of(t: float, seg_t: np.ndarray, start: int) -> int:
    """Index of the time segment that starts at or before ``t`` (right-continuous).

    The search starts at segment ``start`` (time only moves forward), so walking
    through a run costs one comparison per step, however many segments it has.
    """
    n = seg_t.size - 1
    s = start
    while s < n - 1 and t >= seg_t[s + 1]:
        s += 1
    return s


@jitable
def segment_opening(seg: int, e: int, t: float, seg_t: np.ndarray, seg_open: np.ndarray
                    ) -> float:
    """Opening of restriction ``e`` at ``t``, linear inside segment ``seg`` [-]."""
    t0 = seg_t[seg]
    t1 = seg_t[seg + 1]
    o0 = seg_open[seg, e, 0]
    if t1 <= t0:
        return o0
    return o0 + (seg_open[seg, e, 1] - o0) * (t - t0) / (t1 - t0)


@jitable
def _deposit(node: int, q_in: float, h_in: float, node_i: np.ndarray, dy: np.ndarray) -> None:
    """Add a mass and enthalpy inflow to a volume, or book it against a reservoir."""
    if node_i[node, NI_KIND] == RESERVOIR:
        aux = node_i[node, NI_AUX]
        dy[aux] -= q_in
        dy[aux + 1] -= h_in
    else:
        s = node_i[node, NI_STATE]
        dy[s] += q_in
        dy[s + 1] += h_in


@jitable
def edge_opening(seg: int, e: int, t: float, y: np.ndarray, edge_i: np.ndarray,
                 edge_f: np.ndarray, cyl_i: np.ndarray, seg_t: np.ndarray,
                 seg_open: np.ndarray) -> float:
    """Opening of restriction ``e`` [-]: its schedule, times its driving body's lift fraction."""
    opening = segment_opening(seg, e, t, seg_t, seg_open)
    body = edge_i[e, EI_DRIVER]
    if body >= 0:
        fraction = y[cyl_i[body, CI_STATE]] / edge_f[e, EF_LIFT]
        opening *= min(1.0, max(0.0, fraction))
    return opening


@jitable
def edge_flow(e: int, opening: float, pa: float, Ta: float, pb: float, Tb: float,
              gas: np.ndarray, edge_i: np.ndarray, edge_f: np.ndarray) -> tuple[float, float]:
    """Signed mass flow a to b of restriction ``e`` [kg/s] and the temperature it carries [K]."""
    if edge_i[e, EI_ONEWAY] == 1 and pa <= pb:
        return 0.0, Ta
    law = edge_i[e, EI_LAW]
    if law in (LAW_PIPE, LAW_LINEAR):
        up, T_up, down, sign = pa, Ta, pb, 1.0
        if pa < pb:
            up, T_up, down, sign = pb, Tb, pa, -1.0
        if law == LAW_PIPE:
            q = pipe_mass_flow(up, T_up, down, edge_f[e, EF_DIAM], edge_f[e, EF_LEN],
                               gas[G_K], gas[G_R])
        else:
            q = linear_mass_flow(up, down, edge_f[e, EF_G], edge_f[e, EF_DPC])
        return sign * opening * q, T_up
    return restriction_flow(
        law, pa, Ta, pb, Tb, opening * edge_f[e, EF_C], edge_f[e, EF_B], edge_f[e, EF_M],
        edge_f[e, EF_DPC], opening * edge_f[e, EF_AREA], gas[G_RHO0], gas[G_T0],
        edge_f[e, EF_BLAM], gas[G_K], gas[G_R],
    )


@jitable
def evaluate(
    seg: int,
    t: float,
    y: np.ndarray,
    mode: np.ndarray,
    gas: np.ndarray,
    node_i: np.ndarray,
    node_f: np.ndarray,
    edge_i: np.ndarray,
    edge_f: np.ndarray,
    cyl_i: np.ndarray,
    cyl_f: np.ndarray,
    seg_t: np.ndarray,
    seg_open: np.ndarray,
    dy: np.ndarray,
    p: np.ndarray,
    T: np.ndarray,
    V: np.ndarray,
    q: np.ndarray,
    Fd: np.ndarray,
) -> bool:
    """Fill ``dy`` with the state derivatives and the work arrays with the signals.

    ``p``, ``T``, ``V`` get every node's pressure [Pa], temperature [K] and volume
    [m^3]; ``q`` every restriction's mass flow from its side a to side b [kg/s];
    ``Fd`` every cylinder's driving force except friction [N].  Openings are
    interpolated linearly inside segment ``seg``.  Returns False when a volume's
    mass, energy or volume is not positive (the caller must shorten its step).
    """
    R = gas[G_R]
    k = gas[G_K]
    cv = R / (k - 1.0)
    cp = cv + R
    for i in range(dy.size):
        dy[i] = 0.0
    ok = True
    # gas state of every node
    for i in range(node_i.shape[0]):
        kind = node_i[i, NI_KIND]
        if kind == RESERVOIR:
            p[i] = node_f[i, NF_P]
            T[i] = node_f[i, NF_T]
            V[i] = 0.0
            continue
        if kind == CHAMBER:
            c = node_i[i, NI_CYL]
            x = y[cyl_i[c, CI_STATE]]
            if node_f[i, NF_SIDE] > 0.0:
                V[i] = node_f[i, NF_V0] + node_f[i, NF_AREA] * x
            else:
                V[i] = node_f[i, NF_V0] + node_f[i, NF_AREA] * (cyl_f[c, CF_STROKE] - x)
        else:
            V[i] = node_f[i, NF_V0]
        s = node_i[i, NI_STATE]
        m = y[s]
        U = y[s + 1]
        if m <= 0.0 or U <= 0.0 or V[i] <= 0.0:
            ok = False
            p[i] = 1.0
            T[i] = 1.0
            continue
        if node_i[i, NI_THERMAL] == ISOTHERMAL:
            # the wall holds the gas at its temperature: p = m R T / V exactly
            T[i] = node_f[i, NF_TWALL]
            p[i] = m * R * T[i] / V[i]
        else:
            p[i] = pressure_from_energy(U, V[i], k)
            T[i] = temperature_from_energy(U, m, cv)
    # flows through restrictions, accumulated into mass and enthalpy rates
    for e in range(edge_i.shape[0]):
        opening = edge_opening(seg, e, t, y, edge_i, edge_f, cyl_i, seg_t, seg_open)
        if opening <= 0.0:
            q[e] = 0.0
            continue
        a = edge_i[e, EI_A]
        b = edge_i[e, EI_B]
        qe, Te = edge_flow(e, opening, p[a], T[a], p[b], T[b], gas, edge_i, edge_f)
        q[e] = qe
        h = cp * Te * qe
        _deposit(a, -qe, -h, node_i, dy)
        _deposit(b, qe, h, node_i, dy)
    # mechanics: driving force and motion of every moving body
    for c in range(cyl_i.shape[0]):
        na = cyl_i[c, CI_NODE_A]
        nb = cyl_i[c, CI_NODE_B]
        sx = cyl_i[c, CI_STATE]
        aux = cyl_i[c, CI_AUX]
        p0 = cyl_f[c, CF_P0]
        if cyl_i[c, CI_KIND] == POPPET:
            w = y[sx + 1]
            Fd[c] = poppet_force(p[na], p0, cyl_f[c, CF_ACAP], cyl_f[c, CF_F_SPRING],
                                 cyl_f[c, CF_K_SPRING], y[sx], w, cyl_f[c, CF_STROKE],
                                 cyl_f[c, CF_K_STOP], cyl_f[c, CF_C_STOP])
            F_damp = cyl_f[c, CF_FV] * w
            dy[sx] = w
            dy[sx + 1] = (Fd[c] - F_damp) / cyl_f[c, CF_MASS]
            dy[aux] = F_damp * w
            dy[aux + 1] = 0.0
            continue
        # a single-acting cylinder's rod side breathes to the ambient
        pB = p[nb] if nb >= 0 else p0
        F_load = cyl_f[c, CF_FEXT] + spring_force(
            y[sx], cyl_f[c, CF_K_SPRING], cyl_f[c, CF_F_SPRING], cyl_f[c, CF_K_LOAD],
            cyl_f[c, CF_S_LOAD])
        Fd[c] = driving_force(p[na], pB, p0, cyl_f[c, CF_ACAP], cyl_f[c, CF_AANN],
                              cyl_f[c, CF_AROD], F_load)
        if mode[c] != 0:
            v = y[sx + 1]
            F_fr = stribeck_friction(v, float(mode[c]), cyl_f[c, CF_FC], cyl_f[c, CF_FS],
                                     cyl_f[c, CF_VS], cyl_f[c, CF_FV])
            dy[sx] = v
            dy[sx + 1] = (Fd[c] - F_fr) / cyl_f[c, CF_MASS]
            dy[aux] = F_fr * v
            # work against the load, the springs and the atmosphere on the rod
            # (and on the annulus of a single-acting cylinder)
            F_atm = p0 * cyl_f[c, CF_AROD]
            if nb < 0:
                F_atm += p0 * cyl_f[c, CF_AANN]
            dy[aux + 1] = (F_load + F_atm) * v
    # energy balance of every volume (needs dV/dt from the mechanics)
    for i in range(node_i.shape[0]):
        kind = node_i[i, NI_KIND]
        if kind == RESERVOIR:
            continue
        dVdt = 0.0
        if kind == CHAMBER:
            c = node_i[i, NI_CYL]
            if mode[c] != 0:
                dVdt = node_f[i, NF_SIDE] * node_f[i, NF_AREA] * y[cyl_i[c, CI_STATE] + 1]
        s = node_i[i, NI_STATE]
        aux = node_i[i, NI_AUX]
        h_net = dy[s + 1]
        thermal = node_i[i, NI_THERMAL]
        if thermal == ISOTHERMAL:
            # the wall holds the gas at its temperature: U follows the mass
            dU = cv * node_f[i, NF_TWALL] * dy[s]
            q_dot = dU - h_net + p[i] * dVdt
        else:
            q_dot = 0.0
            if thermal == WALL:
                q_dot = wall_heat_flow(node_f[i, NF_HA], node_f[i, NF_TWALL], T[i])
            dU = internal_energy_rate(h_net, p[i], dVdt, q_dot)
        dy[s + 1] = dU
        dy[aux] = q_dot
        dy[aux + 1] = p[i] * dVdt
    return ok


#: a piston within this fraction of the stroke from an end stop rests on it (0.4 nm for 0.4 m);
#: it absorbs round-off of the linear solves, nothing physical
STOP_TOLERANCE = 1e-9


@jitable
def on_stop(x: float, L: float) -> int:
    """-1 on the retracted stop, +1 on the extended stop, 0 in between."""
    if x <= STOP_TOLERANCE * L:
        return -1
    if x >= L * (1.0 - STOP_TOLERANCE):
        return 1
    return 0


@jitable
def event_values(
    y: np.ndarray, mode: np.ndarray, cyl_i: np.ndarray, cyl_f: np.ndarray, Fd: np.ndarray,
    g: np.ndarray,
) -> None:
    """Fill ``g`` (two per cylinder) with the event functions.

    An event fires when one of them turns positive.
    """
    for c in range(cyl_i.shape[0]):
        if cyl_i[c, CI_KIND] == POPPET:
            g[2 * c] = -1.0
            g[2 * c + 1] = -1.0
            continue
        sx = cyl_i[c, CI_STATE]
        x = y[sx]
        L = cyl_f[c, CF_STROKE]
        Fs = cyl_f[c, CF_FS]
        if mode[c] == 0:
            stop = on_stop(x, L)
            if stop < 0:
                g[2 * c] = Fd[c] - Fs
            elif stop > 0:
                g[2 * c] = -Fd[c] - Fs
            else:
                g[2 * c] = abs(Fd[c]) - Fs
            g[2 * c + 1] = -1.0
        else:
            s = float(mode[c])
            g[2 * c] = -s * y[sx + 1]
            g[2 * c + 1] = x - L if mode[c] > 0 else -x


@jitable
def rest_mode(y: np.ndarray, c: int, cyl_i: np.ndarray, cyl_f: np.ndarray, Fd: np.ndarray) -> int:
    """Mode a cylinder at rest takes: the break-away direction, or 0 if it sticks.

    A poppet has no stick state: it always moves (mode 1).
    """
    if cyl_i[c, CI_KIND] == POPPET:
        return 1
    stop = on_stop(y[cyl_i[c, CI_STATE]], cyl_f[c, CF_STROKE])
    return breakaway_direction(Fd[c], cyl_f[c, CF_FS], stop < 0, stop > 0)


@jitable
def apply_event(
    c: int, kind: int, y: np.ndarray, mode: np.ndarray, cyl_i: np.ndarray, cyl_f: np.ndarray,
    Fd: np.ndarray,
) -> float:
    """Apply the event map of cylinder ``c`` in place; returns the kinetic energy lost [J].

    * break-away: slide in the direction of the driving force (away from a stop);
    * velocity through zero: stop, then slide the other way if the force exceeds
      static friction, else stick;
    * end stop (perfectly inelastic): position at the stop, velocity zero, at rest
      unless the force pulls the piston off the stop at once.
    """
    sx = cyl_i[c, CI_STATE]
    L = cyl_f[c, CF_STROKE]
    M = cyl_f[c, CF_MASS]
    lost = 0.0
    if kind == EV_STOP:
        v = y[sx + 1]
        lost = 0.5 * M * v * v
        y[sx] = L if mode[c] > 0 else 0.0
        y[sx + 1] = 0.0
        mode[c] = rest_mode(y, c, cyl_i, cyl_f, Fd)
        return lost
    if mode[c] == 0:
        # at the event the force sits at the threshold, so the strict test of
        # rest_mode may say "stick": the event itself says "slide", away from a stop
        new = rest_mode(y, c, cyl_i, cyl_f, Fd)
        if new == 0:
            stop = on_stop(y[sx], L)
            new = -stop if stop != 0 else (1 if Fd[c] > 0.0 else -1)
        mode[c] = new
        return lost
    v = y[sx + 1]
    lost = 0.5 * M * v * v
    y[sx + 1] = 0.0
    new = rest_mode(y, c, cyl_i, cyl_f, Fd)
    # continuing in the old direction from zero speed would stop again at once
    mode[c] = 0 if new == mode[c] else new
    return lost


@jitable
def signals_pass(
    t_out: np.ndarray,
    y_out: np.ndarray,
    mode_out: np.ndarray,
    gas: np.ndarray,
    node_i: np.ndarray,
    node_f: np.ndarray,
    edge_i: np.ndarray,
    edge_f: np.ndarray,
    cyl_i: np.ndarray,
    cyl_f: np.ndarray,
    seg_t: np.ndarray,
    seg_open: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Derived signals at every recorded row.

    Returns node pressures [Pa], temperatures [K], volumes [m^3], restriction flows
    [kg/s], cylinder driving forces [N], cylinder accelerations [m/s^2] and
    restriction openings [-], one row per record.
    """
    rows = t_out.size
    n_nodes = node_i.shape[0]
    n_edges = edge_i.shape[0]
    n_cyl = cyl_i.shape[0]
    P = np.empty((rows, n_nodes))
    TT = np.empty((rows, n_nodes))
    VV = np.empty((rows, n_nodes))
    Q = np.empty((rows, n_edges))
    F = np.empty((rows, n_cyl))
    A = np.empty((rows, n_cyl))
    OPEN = np.empty((rows, n_edges))
    dy = np.empty(y_out.shape[1])
    p = np.empty(n_nodes)
    T = np.empty(n_nodes)
    V = np.empty(n_nodes)
    q = np.empty(n_edges)
    Fd = np.empty(n_cyl)
    seg = 0
    for r in range(rows):
        # a record at a segment boundary belongs to the segment it ends
        seg = segment_of(t_out[r], seg_t, seg)
        if seg > 0 and t_out[r] <= seg_t[seg] and r > 0 and t_out[r - 1] < t_out[r]:
            seg -= 1
        evaluate(seg, t_out[r], y_out[r], mode_out[r], gas, node_i, node_f, edge_i, edge_f,
                 cyl_i, cyl_f, seg_t, seg_open, dy, p, T, V, q, Fd)
        P[r] = p
        TT[r] = T
        VV[r] = V
        Q[r] = q
        F[r] = Fd
        for e in range(n_edges):
            OPEN[r, e] = edge_opening(seg, e, t_out[r], y_out[r], edge_i, edge_f, cyl_i,
                                      seg_t, seg_open)
        for c in range(n_cyl):
            A[r, c] = dy[cyl_i[c, CI_STATE] + 1]
    return P, TT, VV, Q, F, A, OPEN


def friction_and_stop(
    x: np.ndarray, mode: np.ndarray, F: np.ndarray, a: np.ndarray, mass: float, stroke: float
) -> tuple[np.ndarray, np.ndarray]:
    """Split the force not accelerating the piston into friction and end-stop reaction [N].

    Sliding, it is all friction.  At rest in mid-stroke static friction holds the
    whole driving force.  At rest on a stop, a force pushing into the stop is the
    stop's; one pulling away (at most the static friction) is held by friction.
    Arrays over the records of one cylinder.
    """
    held = F - mass * a
    lower = (mode == 0) & (x <= STOP_TOLERANCE * stroke) & (F < 0.0)
    upper = (mode == 0) & (x >= stroke * (1.0 - STOP_TOLERANCE)) & (F > 0.0)
    on_a_stop = lower | upper
    return np.where(on_a_stop, 0.0, held), np.where(on_a_stop, held, 0.0)
